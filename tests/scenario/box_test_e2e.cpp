// The box test end to end: a smoke run without a pad (three cycles: the servo bound, the force
// balance at the peak), tiny runs without and with a soft pad on the same bed (a pad of some
// 2,000 bonded spheres costs ~50 times the smoke bed's step, so the pad comparison runs on the
// tiny box), the results file read back with the HDF5 C API and with
// h5py, `boxdem summary`, and checkpoint + kill -9 + resume through the real binary.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#include <cmath>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <thread>

#include "solver/io/h5.hpp"
#include "solver/model/world.hpp"
#include "solver/run.hpp"
#include "solver/scenario/asperity.hpp"
#include "solver/scenario/sample_file.hpp"

namespace boxdem {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

fs::path scratch(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("boxdem_e2e_" + std::to_string(::getpid())) / name;
  fs::create_directories(p.parent_path());
  return p;
}

std::string run_capture(const std::string& cmd, int* status = nullptr) {
  std::string out;
  FILE* pipe = ::popen(cmd.c_str(), "r");
  if (!pipe) return out;
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, pipe)) > 0) out.append(buf, n);
  const int st = ::pclose(pipe);
  if (status) *status = st;
  return out;
}

// Starts `boxdem COMMAND SPEC -o OUT --checkpoint CK --quiet --threads 1` in a child process.
pid_t spawn(const char* command, const fs::path& spec, const fs::path& out, const fs::path& ck) {
  const std::string bin = BOXDEM_BINARY;
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::execl(bin.c_str(), bin.c_str(), command, spec.c_str(), "-o", out.c_str(), "--checkpoint",
            ck.c_str(), "--quiet", "--threads", "1", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  return pid;
}

// Reads `ck` every 2 ms and kills `pid` with SIGKILL once `ready` holds for its bytes.
// Checkpoints are renamed into place whole, so a read sees one complete checkpoint or none.
// Reaps the child; false if it ended first.
template <class Ready>
bool kill_when(pid_t pid, const fs::path& ck, Ready ready) {
  bool killed = false;
  for (int i = 0; i < 30000 && !killed; ++i) {
    std::ifstream in(ck, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (ready(bytes)) {
      ::kill(pid, SIGKILL);
      killed = true;
    }
    int wst = 0;
    if (!killed && ::waitpid(pid, &wst, WNOHANG) == pid) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  int wst = 0;
  ::waitpid(pid, &wst, 0);
  return killed;
}

// `boxdem run SPEC -o OUT --checkpoint CK --resume --quiet --threads 1`; returns its stdout.
std::string resume_run(const fs::path& spec, const fs::path& out, const fs::path& ck, int* status) {
  return run_capture(std::string(BOXDEM_BINARY) + " run " + spec.string() + " -o " + out.string() +
                         " --checkpoint " + ck.string() + " --resume --quiet --threads 1",
                     status);
}

// Drops what legitimately differs between two runs of the same spec (wall-clock time).
json comparable(json summary) {
  summary["run"].erase("wall_time_s");
  return summary;
}

// Each test prepares the bed of its preset once (ctest runs every test in its own process).
class BoxTestE2E : public ::testing::Test {
 protected:
  static fs::path bed(const std::string& preset, int seed = 5) {
    const fs::path file = scratch(preset + "_bed" + std::to_string(seed) + ".h5");
    if (!fs::exists(file)) {
      RunControl c;
      c.threads = 1;
      const RunResult r = prepare_sample({{"preset", preset}, {"seed", seed}}, file, c);
      EXPECT_EQ(r.outcome, RunOutcome::kCompleted);
    }
    return file;
  }

  static RunResult run(const std::string& preset, const std::string& pad, const fs::path& out,
                       int seed = 5) {
    const json spec = {{"preset", preset}, {"seed", seed}, {"pad", pad}};
    RunControl c;
    c.threads = 1;
    c.sample_file = bed(preset, seed);
    // Nothing can break without the breakage model, and the progress says so (-1, not 0).
    bool only_unbreakable = true;
    c.on_progress = [&](const RunProgress& p) {
      only_unbreakable &= p.broken_bonds == -1 && p.bond_utilisation < 0.0;
    };
    RunResult r = run_box_test(spec, out, c);
    EXPECT_TRUE(only_unbreakable);
    return r;
  }
};

// `some_stiffness_required`: that some cycle of the run shows the elastic rebound (a stiffness).
void check_common(const json& summary, const json& spec_load_range_kN, std::size_t n_cycles,
                  bool some_stiffness_required = true) {
  const auto& cycles = summary.at("cycles");
  ASSERT_EQ(cycles.size(), n_cycles);
  const double range_kN = spec_load_range_kN.get<double>();
  for (const auto& c : cycles) {
    // The servo bound: RMS tracking error below 2 % of F_max - F_min. The first loading of a
    // freshly trimmed reduced bed may give way under the sleeper (a smoke sleeper rests on one
    // to three stones): the force then stays below target while the ground yields, whatever the
    // servo does. That cycle is held to 5 % and must say so in a warning.
    const double rms_kN = c.at("tracking_rms_kN").get<double>();
    const bool first = c.at("cycle").get<int>() == 1;
    EXPECT_LT(rms_kN, (first ? 0.05 : 0.02) * range_kN) << c.dump();
    bool warned = false;
    for (const auto& w : summary.at("warnings"))
      warned =
          warned ||
          w.get<std::string>().rfind(
              "cycle " + std::to_string(c.at("cycle").get<int>()) + ": the servo missed", 0) == 0;
    EXPECT_EQ(warned, rms_kN > 0.02 * range_kN) << c.dump();
    // A cycle in which the sleeper kept sinking while unloading has no stiffness (null, with a
    // warning). A reduced bed can give way in any cycle (the smoke sleeper rests on a handful of
    // stones; the seed-5 smoke bed lost 4.5 mm in its third unloading), so what is required is
    // that the run says so and that some cycle of it shows the elastic rebound.
    if (c.at("stiffness_kN_per_mm").is_null()) {
      bool said = false;
      for (const auto& w : summary.at("warnings"))
        said = said ||
               w.get<std::string>().rfind(
                   "cycle " + std::to_string(c.at("cycle").get<int>()) + ": no trackbed stiffness",
                   0) == 0;
      EXPECT_TRUE(said) << c.dump();
    } else {
      EXPECT_GT(c.at("stiffness_kN_per_mm").get<double>(), 0.0) << c.dump();
    }
    EXPECT_GT(c.at("interface_contacts_max_load").get<int>(), 0);
    EXPECT_GE(c.at("interface_particles_max_load").get<int>(), 1);
    EXPECT_GT(c.at("max_contact_force_N").get<double>(),
              c.at("mean_contact_force_N").get<double>());
    EXPECT_GT(c.at("side_wall_force_kN").get<double>(), 0.0);
    EXPECT_FALSE(c.contains("max_bond_utilisation")) << "no bond can break without breakage";
  }
  bool some_stiffness = false;
  for (const auto& c : cycles)
    some_stiffness = some_stiffness || c.at("stiffness_kN_per_mm").is_number();
  if (some_stiffness_required) {
    EXPECT_TRUE(some_stiffness) << summary.at("cycles").dump();
  }
  // The settlement's zero is where the sleeper first carried the seating load (issue 31). The
  // sleeper was lowered onto the highest stone, so the seating can only sink it (to within the
  // stones' elastic rebound); the hold after it counts in cycle 1, and both are reported.
  const json& run = summary.at("run");
  EXPECT_GT(run.at("seating_settlement_mm").get<double>(), -0.01) << run.dump();
  EXPECT_TRUE(std::isfinite(run.at("seating_hold_settlement_mm").get<double>()));
  EXPECT_EQ(run.at("settlement_after_cycle_mm").at("1").get<double>(),
            cycles.front().at("permanent_settlement_mm").get<double>());
  EXPECT_GT(run.at("bed_porosity").get<double>(), 0.2);
  EXPECT_LT(run.at("bed_porosity").get<double>(), 0.6);
  // Settlement accumulates.
  EXPECT_GE(cycles.back().at("permanent_settlement_mm").get<double>(),
            cycles.front().at("permanent_settlement_mm").get<double>() - 0.05);
}

TEST_F(BoxTestE2E, TinyWithoutAndWithSoftPad) {
  const fs::path a = scratch("tiny_nopad.h5"), b = scratch("tiny_soft.h5");
  const RunResult none = run("tiny", "none", a);
  ASSERT_EQ(none.outcome, RunOutcome::kCompleted);
  const RunResult soft = run("tiny", "soft", b);
  ASSERT_EQ(soft.outcome, RunOutcome::kCompleted);
  // Tiny loads: the paper's bearing pressure on the reduced sleeper.
  const double scale = 0.3 * 0.3;
  check_common(none.summary, json(37.0 * scale), 1);
  check_common(soft.summary, json(37.0 * scale), 1);
  std::printf("no pad: %s\nsoft:   %s\n", none.summary.at("cycles").back().dump().c_str(),
              soft.summary.at("cycles").back().dump().c_str());

  // The pad reports its compression and the largest overlap of its contacts.
  EXPECT_GT(soft.summary.at("run").at("pad_spheres").get<int>(), 1000);
  EXPECT_GT(soft.summary.at("run").at("pad_peak_compression_mm").get<double>(), 0.05);
  // "Collapsed" is about the lattice's own overlap; the interface has its own warning.
  const json& run = soft.summary.at("run");
  const double any = run.at("pad_peak_overlap_ratio").get<double>();
  const double lattice = run.at("pad_peak_lattice_overlap_ratio").get<double>();
  EXPECT_GT(lattice, 0.0);
  // The exact scheme by default, as the pad was built; no pad, no scale.
  EXPECT_EQ(run.at("pad_rotational_inertia_scale"), json(1.0));
  EXPECT_TRUE(none.summary.at("run").at("pad_rotational_inertia_scale").is_null());
  EXPECT_EQ(run.at("timestep_safety"), json(0.5));  // the default step, recorded
  EXPECT_EQ(run.at("pad_lattice_collapsed").get<bool>(), lattice > 0.5);
  const auto warned_in = [](const json& summary, const std::string& prefix) {
    for (const auto& w : summary.at("warnings"))
      if (w.get<std::string>().rfind(prefix, 0) == 0) return true;
    return false;
  };
  const auto warned = [&](const std::string& prefix) { return warned_in(soft.summary, prefix); };
  EXPECT_EQ(warned("pad lattice:"), lattice > 0.5);
  EXPECT_EQ(warned("pad interface:"), any > 1.0 && any > lattice);
  // Without a pad the stones on the sleeper carry its whole load: the share is the wall's own
  // force sum over its bottom contacts, less the crib's friction on the side faces (0.1 % at
  // most in the runs measured). With one, the warning says when they carry much of it.
  for (const auto& c : none.summary.at("cycles")) {
    EXPECT_GE(c.at("sleeper_ballast_contacts_max_load").get<int>(), 1) << c.dump();
    EXPECT_NEAR(c.at("sleeper_ballast_load_fraction").get<double>(), 1.0, 0.01) << c.dump();
    EXPECT_EQ(c.at("sleeper_rim_contacts_max_load").get<int>(), 0) << c.dump();
  }
  EXPECT_FALSE(warned_in(none.summary, "pad bypassed:"));
  bool bypassed = false;
  for (const auto& c : soft.summary.at("cycles")) {
    const double share = c.at("sleeper_ballast_load_fraction").get<double>();
    EXPECT_GE(share, 0.0) << c.dump();
    EXPECT_EQ(share > 0.0, c.at("sleeper_ballast_contacts_max_load").get<int>() > 0) << c.dump();
    // The rim's part is part of it.
    EXPECT_LE(c.at("sleeper_rim_load_fraction").get<double>(), share + 1e-12) << c.dump();
    EXPECT_LE(c.at("sleeper_rim_contacts_max_load").get<int>(),
              c.at("sleeper_ballast_contacts_max_load").get<int>());
    bypassed = bypassed || share > 0.05;
  }
  EXPECT_EQ(warned("pad bypassed:"), bypassed);
  // A pad is softer: the trackbed stiffness drops (the paper's Fig. 11 finding, which at this
  // stiffness ratio holds for any bed).
  // Compared in the last cycle where both runs have one (a cycle may have none, see above).
  const json &cs = soft.summary.at("cycles"), &cn = none.summary.at("cycles");
  std::ptrdiff_t k = static_cast<std::ptrdiff_t>(std::min(cs.size(), cn.size())) - 1;
  while (k >= 0 && !(cs[k].at("stiffness_kN_per_mm").is_number() &&
                     cn[k].at("stiffness_kN_per_mm").is_number()))
    --k;
  ASSERT_GE(k, 0);
  EXPECT_LT(cs[k].at("stiffness_kN_per_mm").get<double>(),
            cn[k].at("stiffness_kN_per_mm").get<double>());

  // The pad job's results carry its pad on the 1-D bench (Fig. 8): a 12 x 12 patch of the soft
  // preset gives the C_stat the preset was calibrated to on 20 x 20 (0.092 N/mm^3), since the
  // interior modulus does not depend on the patch; the job without a pad has none.
  {
    const io::File f = io::File::open(b, io::File::Access::kReadOnly);
    ASSERT_TRUE(f.is_group("pad_datasheet"));
    const io::Group g = f.open_group("pad_datasheet");
    EXPECT_NEAR(g.attr_double("c_stat_N_per_mm3"), 0.092, 0.092 * 0.05);
    const std::vector<double> stress = g.read<double>("stress_Pa").data;
    ASSERT_GE(stress.size(), 10u);
    EXPECT_GE(stress.back(), 40e3 / 0.075);  // to the box test's peak pressure
    EXPECT_NEAR(
        json::parse(f.read_string("pad")).at("datasheet").at("c_stat_N_per_mm3").get<double>(),
        g.attr_double("c_stat_N_per_mm3"), 1e-15);
    EXPECT_FALSE(io::File::open(a, io::File::Access::kReadOnly).is_group("pad_datasheet"));
  }

  // Each snapshot records the sleeper's bottom (with a pad, the pad's), from which the break
  // zones are measured. Without a pad the stones that carry the load touch it; with one, the
  // pad's lowest spheres end there, less what the pad is compressed by or bulges.
  struct Gaps {
    double stone_top = -1.0, pad_bottom = 1e9;  // less the recorded bottom
  };
  const auto gaps_to_bottom = [](const fs::path& file) {
    const io::File f = io::File::open(file, io::File::Access::kReadOnly);
    const json box = json::parse(f.read_string("parameters/resolved_spec"))
                         .at("bed")
                         .at("preparation")
                         .at("box");
    const double x0 =
        0.5 * (box.at("length_x_m").get<double>() - box.at("sleeper_x_m").get<double>());
    const double y0 =
        0.5 * (box.at("width_y_m").get<double>() - box.at("sleeper_y_m").get<double>());
    const double x1 = x0 + box.at("sleeper_x_m").get<double>();
    const double y1 = y0 + box.at("sleeper_y_m").get<double>();
    const double bottom = f.open_group("particles/max_load").attr_double("sleeper_bottom_z_m");
    const auto x = f.read<double>("particles/max_load/pebble_position");
    const auto r = f.read<double>("particles/max_load/pebble_radius");
    const auto body = f.read<std::int64_t>("particles/max_load/pebble_body");
    const auto grp = f.read<std::int32_t>("particles/max_load/group");
    Gaps g;  // the highest stone top beneath the sleeper, the lowest pad sphere bottom
    for (std::size_t p = 0; p < r.data.size(); ++p) {
      const double z = x(p, 2);
      const std::int32_t group = grp.data[static_cast<std::size_t>(body.data[p])];
      if (group == 2) g.pad_bottom = std::min(g.pad_bottom, z - r.data[p] - bottom);
      if (group == 1 && x(p, 0) >= x0 && x(p, 0) <= x1 && x(p, 1) >= y0 && x(p, 1) <= y1 &&
          z < bottom)
        g.stone_top = std::max(g.stone_top, z + r.data[p] - bottom);
    }
    return g;
  };
  // A stone presses into the sleeper by its contact's overlap (micrometres at these loads).
  const double stone_gap = gaps_to_bottom(a).stone_top, pad_gap = gaps_to_bottom(b).pad_bottom;
  std::printf("sleeper bottom: highest stone top %+.3g m, lowest pad sphere bottom %+.3g m\n",
              stone_gap, pad_gap);
  EXPECT_NEAR(stone_gap, 0.0, 2e-4);
  // Within one pad sphere radius (1.65 mm).
  EXPECT_NEAR(pad_gap, 0.0, 1.65e-3);

  // The load under the base (issue 30 item 6): the map's cells add up to the force it says it
  // holds, which is the sleeper's load at that instant less what the crib stones carry by
  // friction on its side faces; without a pad the stones' Hertz contact area is a small share of
  // the base, with one the pad's columns spread the load.
  const auto base_map = [](const fs::path& file, const char* label) {
    const io::File f = io::File::open(file, io::File::Access::kReadOnly);
    const io::Group g = f.open_group(std::string("interface/") + label);
    const auto p = f.read<double>(std::string("interface/") + label + "/pressure");
    double sum = 0.0;
    for (double v : p.data) sum += v * g.attr_double("cell_x_m") * g.attr_double("cell_y_m");
    const double force =
        f.open_group(std::string("particles/") + label).attr_double("sleeper_force_N");
    return std::array<double, 4>{sum, g.attr_double("force_N"), force,
                                 g.attr_double("loaded_fraction")};
  };
  for (const fs::path& file : {a, b}) {
    const auto mx = base_map(file, "max_load");
    std::printf("%s: base map %.4g N (recorded %.4g), sleeper %.4g N, loaded fraction %.3g\n",
                file.filename().c_str(), mx[0], mx[1], mx[2], mx[3]);
    EXPECT_NEAR(mx[0], mx[1], 1e-9 * mx[1]);
    EXPECT_NEAR(mx[1], mx[2], 0.05 * mx[2]);
    EXPECT_GT(mx[3], 0.0);
    EXPECT_LE(mx[3], 1.0);
  }
  EXPECT_LT(base_map(a, "max_load")[3], 0.05);  // rigid stones touch at points
  EXPECT_GT(base_map(b, "max_load")[3], base_map(a, "max_load")[3]);
  const json& last_soft = soft.summary.at("cycles").back();
  EXPECT_EQ(last_soft.at("base_loaded_fraction_max_load").get<double>(),
            base_map(b, "max_load")[3]);

  // h5py reads the pad run too, and `boxdem summary` prints what the run returned.
  if (fs::exists("/usr/bin/python3")) {
    int st = 0;
    const std::string py = run_capture(
        "/usr/bin/python3 -c \"import h5py,json,sys; f=h5py.File(sys.argv[1],'r'); "
        "d=f['observables/sleeper_displacement']; assert d.attrs['unit'] in ('m', b'm'); "
        "s=json.loads(f['summary'][()]); print(len(s['cycles']), d.shape[0] > 100)\" " +
            b.string() + " 2>&1",
        &st);
    if (py.find("No module named") == std::string::npos) {
      EXPECT_EQ(st, 0) << py;
      EXPECT_EQ(py, "1 True\n");
    }
  }
  int st = 0;
  const std::string out = run_capture(std::string(BOXDEM_BINARY) + " summary " + b.string(), &st);
  ASSERT_EQ(st, 0) << out;
  EXPECT_EQ(comparable(json::parse(out)), comparable(soft.summary));
}

// Force balance at the quasi-static peaks of a run: sleeper force + weights = bottom + wall
// friction.
void check_force_balance(const fs::path& a, const json& summary) {
  const io::File f = io::File::open(a, io::File::Access::kReadOnly);
  const auto sleeper = f.read<double>("cycles/sleeper_force_at_peak");
  const auto bottom = f.read<double>("cycles/bottom_wall_force");  // minus the ballast weight
  const auto friction = f.read<double>("cycles/wall_friction_z");
  const double weight = 1e3 * summary["run"]["ballast_weight_kN"].get<double>();
  // Only where the peak was quasi-static: a cycle in which the bed gave way (no stiffness, see
  // check_common) has stones still moving at its peak, and inertia in the balance.
  std::size_t checked = 0;
  for (std::size_t k = 0; k < sleeper.data.size(); ++k) {
    if (!summary["cycles"][k]["stiffness_kN_per_mm"].is_number()) continue;
    ++checked;
    const double lhs = sleeper.data[k] + weight;
    const double rhs = bottom.data[k] + weight + friction.data[k];
    EXPECT_NEAR(lhs / rhs, 1.0, 0.02) << "cycle " << k + 1 << ": " << lhs << " vs " << rhs;
  }
  EXPECT_GE(checked, 1u);
  // Units are on every dataset we read.
  EXPECT_EQ(f.open_dataset("observables/sleeper_displacement").unit(), "m");
  EXPECT_EQ(f.open_dataset("cycles/stiffness").unit(), "N/m");
}

// The smoke sleeper rests on a handful of stones, and whether one of its three cycles is quasi-
// static (the sleeper rising as it unloads, so a stiffness) depends on one chaotic trajectory: a
// change at rounding level anywhere in the engine can give the seed-5 bed three cycles without
// one (it did, with a renormalised quaternion). The force balance needs such a cycle, so the next
// seeds' beds stand in, up to two, when a bed gives none; every run is held to the rest.
TEST_F(BoxTestE2E, SmokeWithoutPad) {
  int quasi_static_seed = 0;
  for (int seed = 5; seed <= 7 && quasi_static_seed == 0; ++seed) {
    const fs::path a = scratch("smoke_nopad_" + std::to_string(seed) + ".h5");
    const RunResult none = run("smoke", "none", a, seed);
    ASSERT_EQ(none.outcome, RunOutcome::kCompleted) << "seed " << seed;
    check_common(none.summary, json(37.0 * 0.45 * 0.45), 3, false);
    for (const auto& c : none.summary.at("cycles"))
      if (c.at("stiffness_kN_per_mm").is_number()) quasi_static_seed = seed;
    if (quasi_static_seed == 0) {
      std::printf("seed %d: no cycle with a stiffness, trying the next bed\n", seed);
      continue;
    }
    check_force_balance(a, none.summary);
  }
  EXPECT_NE(quasi_static_seed, 0) << "no smoke bed of seeds 5-7 gave a quasi-static cycle";
}

TEST(BoxTestCheckpoint, KillNineAndResumeIsBitIdentical) {
  const fs::path spec = scratch("tiny.json");
  { std::ofstream(spec) << json{{"preset", "tiny"}, {"seed", 3}, {"cycles", 2}}.dump(); }
  const std::string bin = BOXDEM_BINARY;
  const fs::path ref = scratch("tiny_ref.h5"), res = scratch("tiny_res.h5"),
                 ck = scratch("tiny.ckpt");
  int st = 0;
  const std::string ref_out = run_capture(
      bin + " run " + spec.string() + " -o " + ref.string() + " --quiet --threads 1", &st);
  ASSERT_EQ(st, 0) << ref_out;

  // The same run, killed with SIGKILL once a checkpoint exists. The preparation's checkpoints
  // come first (PrepareResume tests those); this waits for loading's.
  const pid_t pid = spawn("run", spec, res, ck);
  ASSERT_GE(pid, 0);
  ASSERT_TRUE(kill_when(pid, ck, [](const std::string& bytes) {
    return bytes.rfind("BXCK", 0) == 0;
  })) << "no checkpoint appeared before the run ended";
  EXPECT_FALSE(fs::exists(res));  // a killed run leaves no results file that looks complete

  const std::string resumed = resume_run(spec, res, ck, &st);
  ASSERT_EQ(st, 0) << resumed;
  EXPECT_EQ(comparable(json::parse(resumed)), comparable(json::parse(ref_out)));
}

// A run killed while it prepares its bed leaves a preparation checkpoint; a bed found beside it
// is an earlier run's (a run writes its bed only once its preparation ends). Resumed, the run
// goes on with its own preparation, replaces that bed, and gives an uninterrupted run's numbers.
TEST(BoxTestCheckpoint, ResumedPreparationReplacesAnEarlierRunsBed) {
  const std::string bin = BOXDEM_BINARY;
  const fs::path spec = scratch("stale.json"), other = scratch("stale_other.json");
  { std::ofstream(spec) << json{{"preset", "tiny"}, {"seed", 5}, {"cycles", 1}}.dump(); }
  { std::ofstream(other) << json{{"preset", "tiny"}, {"seed", 6}}.dump(); }
  const fs::path ref = scratch("stale_ref.h5"), res = scratch("stale_res.h5"),
                 ck = scratch("stale.ckpt"), old_bed = scratch("stale_old_bed.h5");
  int st = 0;
  const std::string ref_out = run_capture(
      bin + " run " + spec.string() + " -o " + ref.string() + " --quiet --threads 1", &st);
  ASSERT_EQ(st, 0) << ref_out;
  const std::string prep = run_capture(
      bin + " prepare " + other.string() + " -o " + old_bed.string() + " --quiet --threads 1 2>&1",
      &st);
  ASSERT_EQ(st, 0) << prep;

  const pid_t pid = spawn("run", spec, res, ck);
  ASSERT_GE(pid, 0);
  ASSERT_TRUE(kill_when(pid, ck, scenario::is_prepare_checkpoint))
      << "the run ended before a preparation checkpoint appeared";
  const fs::path bed = ck.string() + ".bed.h5";
  ASSERT_FALSE(fs::exists(bed));  // written only when the preparation ends
  fs::copy_file(old_bed, bed);

  const std::string resumed = resume_run(spec, res, ck, &st);
  ASSERT_EQ(st, 0) << resumed;
  EXPECT_EQ(comparable(json::parse(resumed)), comparable(json::parse(ref_out)));
  World w;
  EXPECT_EQ(scenario::load_bed(bed, w).settings.prepare.seed, 5u);  // the run's own bed now
}

// `boxdem prepare` killed with SIGKILL once a checkpoint from within a phase exists, then resumed,
// writes the sample an uninterrupted preparation writes: the same bodies, bit for bit (the
// statistics differ only in wall times).
TEST(BoxTestCheckpoint, PrepareKilledAndResumedWritesTheSameSample) {
  const fs::path spec = scratch("prep.json");
  // Phases longer than the CLI's checkpoint interval (0.25 s simulated), so that each writes one
  // within it.
  {
    std::ofstream(spec) << json{{"preset", "tiny"},
                                {"seed", 4},
                                {"preparation",
                                 {{"settle", {{"max_time_s", 0.3}}},
                                  {"compact", {{"max_time_s", 0.3}}},
                                  {"relax", {{"max_time_s", 0.1}}}}}}
                               .dump();
  }
  const std::string bin = BOXDEM_BINARY;
  const fs::path ref = scratch("prep_ref.h5"), res = scratch("prep_res.h5"),
                 ck = scratch("prep.ckpt");
  int st = 0;
  const std::string ref_out = run_capture(
      bin + " prepare " + spec.string() + " -o " + ref.string() + " --quiet --threads 1", &st);
  ASSERT_EQ(st, 0) << ref_out;
  EXPECT_FALSE(fs::exists(ref.string() + ".ckpt"));  // removed once the sample is written

  const pid_t pid = spawn("prepare", spec, res, ck);
  ASSERT_GE(pid, 0);
  // Killed once a checkpoint stands within the compaction (past its start).
  const bool killed = kill_when(pid, ck, [](const std::string& bytes) {
    if (!scenario::is_prepare_checkpoint(bytes)) return false;
    const scenario::PrepareCheckpointInfo at = scenario::describe_prepare_checkpoint(bytes);
    return at.phase == "compact" && at.phase_time_s > 0.0;
  });
  ASSERT_TRUE(killed) << "the preparation ended before a checkpoint within its compaction";
  EXPECT_FALSE(fs::exists(res));

  const std::string resumed =
      run_capture(bin + " prepare " + spec.string() + " -o " + res.string() + " --checkpoint " +
                      ck.string() + " --resume --quiet --threads 1 2>&1",
                  &st);
  ASSERT_EQ(st, 0) << resumed;
  EXPECT_NE(resumed.find("resuming from " + ck.string() + " (compact, "), std::string::npos)
      << resumed;
  EXPECT_FALSE(fs::exists(ck));
  World wa, wb;
  const scenario::LoadedBed a = scenario::load_bed(ref, wa);
  const scenario::LoadedBed b = scenario::load_bed(res, wb);
  ASSERT_EQ(wa.bodies().size(), wb.bodies().size());
  ASSERT_GT(wa.bodies().size(), 0u);
  for (std::size_t i = 0; i < wa.bodies().size(); ++i) {
    ASSERT_EQ(wa.bodies().x[i], wb.bodies().x[i]) << "body " << i;
    ASSERT_EQ(wa.bodies().v[i], wb.bodies().v[i]) << "body " << i;
    ASSERT_EQ(wa.bodies().q[i].coeffs(), wb.bodies().q[i].coeffs()) << "body " << i;
  }
  EXPECT_EQ(a.stats.particles_kept, b.stats.particles_kept);
  EXPECT_EQ(a.stats.porosity, b.stats.porosity);
  EXPECT_EQ(a.stats.segments, 1);
  EXPECT_EQ(b.stats.segments, 2);
  ASSERT_EQ(a.stats.phases.size(), b.stats.phases.size());
  for (std::size_t i = 0; i < a.stats.phases.size(); ++i)
    EXPECT_EQ(a.stats.phases[i].steps, b.stats.phases[i].steps) << a.stats.phases[i].name;

  // An existing checkpoint is not written over without --resume, and --resume does not take a
  // box test's checkpoint for a preparation's.
  const fs::path other = scratch("prep_other.h5"), box_ck = scratch("prep_other.ckpt");
  { std::ofstream(box_ck) << "BXCK not a preparation"; }
  const std::string base = bin + " prepare " + spec.string() + " -o " + other.string() +
                           " --checkpoint " + box_ck.string() + " --quiet --threads 1";
  std::string said = run_capture(base + " 2>&1", &st);
  EXPECT_EQ(WEXITSTATUS(st), 2) << said;
  EXPECT_NE(said.find("exists; continue it with --resume"), std::string::npos) << said;
  said = run_capture(base + " --resume 2>&1", &st);
  EXPECT_NE(st, 0) << said;
  EXPECT_NE(said.find("is not a preparation checkpoint"), std::string::npos) << said;
  EXPECT_FALSE(fs::exists(other));
  std::ifstream in(box_ck);
  std::string kept;
  std::getline(in, kept);
  EXPECT_EQ(kept, "BXCK not a preparation");
}

// `boxdem prepare` takes a job spec (here a breakage one), and `boxdem run` refuses a sample, or
// the bed a resumed run finds beside its results, that its spec does not describe: nothing is
// written then.
TEST(BoxTestSample, RunRefusesABedItsSpecDoesNotDescribe) {
  const std::string bin = BOXDEM_BINARY;
  const json brk = {{"preset", "tiny"}, {"seed", 7}, {"breakage", "asperity"}};
  const fs::path spec = scratch("brk.json"), bed = scratch("brk_bed.h5");
  { std::ofstream(spec) << brk.dump(); }
  int st = 0;
  const std::string prep = run_capture(
      bin + " prepare " + spec.string() + " -o " + bed.string() + " --quiet --threads 1 2>&1", &st);
  ASSERT_EQ(st, 0) << prep;
  {
    const io::File f = io::File::open(bed);
    EXPECT_EQ(f.attr_string("particle_model"), "asperity");
    EXPECT_EQ(json::parse(f.read_string("particle_settings")).at("asperity_radius_ratio"),
              scenario::AsperitySettings{}.asperity_radius_ratio);
  }
  const auto refused = [&](const json& other, const std::string& pointer, bool resume) {
    const fs::path s2 = scratch("other.json"), out = scratch("other.h5");
    { std::ofstream(s2) << other.dump(); }
    std::string cmd = bin + " run " + s2.string() + " -o " + out.string() + " --quiet";
    if (resume) {
      // A run keeps the bed it made beside its checkpoint (out.h5.ckpt by default).
      fs::copy_file(bed, out.string() + ".ckpt.bed.h5", fs::copy_options::overwrite_existing);
      cmd += " --resume";
    } else {
      cmd += " --sample " + bed.string();
    }
    const std::string msg = run_capture(cmd + " 2>&1", &st);
    EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 2) << msg;
    EXPECT_NE(msg.find("invalid spec: " + pointer + ": the sample "), std::string::npos) << msg;
    EXPECT_FALSE(fs::exists(out));
    EXPECT_TRUE(fs::exists(bed));  // the sample is read, never touched
  };
  json other = brk;
  other["asperity"] = {{"asperity_radius_ratio", 0.2}};
  refused(other, "/asperity/asperity_radius_ratio", false);
  other = brk;
  other["seed"] = 8;
  refused(other, "/seed", false);
  refused(other, "/seed", true);
  refused({{"preset", "tiny"}, {"seed", 7}}, "/breakage", false);
}

}  // namespace
}  // namespace boxdem
