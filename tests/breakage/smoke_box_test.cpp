// The breakage box test end to end through the run interface: one asperity bed (prepared once),
// loaded without (and, on request, with) the soft pad. The default is the tiny box without a pad:
// the asperities' stiff bonds make the time step about 0.5 us, so a smoke cycle is some 700 000
// steps, and with a pad's 2,000-5,000 bonded spheres a run takes most of an hour. The smoke box
// and the pad are opt-in: BOXDEM_BREAKAGE_PRESET=smoke, BOXDEM_BREAKAGE_PADS=none,soft. Each run
// reports broken asperities per cycle (never decreasing, equal to broken bonds: each asperity hangs
// by one bond and pad bonds do not break), and its results file holds one break record per broken
// asperity with its time, cycle, position, particle, zone and stresses at failure. The counts are
// printed for the note. BOXDEM_BREAKAGE_SMOKE_CYCLES sets the cycles (default 1).
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>

#include "solver/core/version.hpp"
#include "solver/io/h5.hpp"
#include "solver/run.hpp"
#include "solver/scenario/box_test.hpp"
#include "solver/spec/job_spec.hpp"

namespace boxdem {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

fs::path scratch(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("boxdem_breakage_smoke_" + std::to_string(::getpid()));
  fs::create_directories(p);
  return p / name;
}

int smoke_cycles() {
  const char* v = std::getenv("BOXDEM_BREAKAGE_SMOKE_CYCLES");
  return v ? std::max(1, std::atoi(v)) : 1;
}

std::string env_or(const char* name, const char* fallback) {
  const char* v = std::getenv(name);
  return v && *v ? v : fallback;
}

// The bond strength: Table 5's 5e8 Pa, except in the tiny box. Its 13 particles load their
// asperity bonds to about a tenth of that in a cycle (peak utilisation 0.109 measured; 0.012
// with the earlier r/R 0.25), so at Table 5's strength nothing breaks and the break records
// would go untested; there the bonds are weakened to 1e6 Pa, which tests the pipeline (events,
// zones, counts), not the physics.
// BOXDEM_BREAKAGE_STRENGTH_PA sets it.
double bond_strength_Pa() {
  const std::string fallback = env_or("BOXDEM_BREAKAGE_PRESET", "tiny") == "tiny" ? "1e6" : "5e8";
  return std::atof(env_or("BOXDEM_BREAKAGE_STRENGTH_PA", fallback.c_str()).c_str());
}

json base_spec() {
  return {{"preset", env_or("BOXDEM_BREAKAGE_PRESET", "tiny")},
          {"breakage", "asperity"},
          {"asperity",
           {{"bond_tensile_strength_Pa", bond_strength_Pa()},
            {"bond_shear_strength_Pa", bond_strength_Pa()}}},
          {"seed", 5},
          {"cycles", smoke_cycles()}};
}

class BreakageSmoke : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    bed_ = scratch("asperity_bed.h5");
    RunControl c;
    c.threads = 1;
    const RunResult r = prepare_sample(base_spec(), *bed_, c);
    ASSERT_EQ(r.outcome, RunOutcome::kCompleted);
    bed_stats_ = r.summary;
    std::printf("smoke asperity bed: %s\n", r.summary.dump().c_str());
  }
  static void TearDownTestSuite() { fs::remove_all(bed_->parent_path()); }
  static inline std::optional<fs::path> bed_;
  static inline json bed_stats_;
};

// Runs one variant and checks what every breakage run must report; returns the broken count.
std::uint64_t run_and_check(const fs::path& bed, const std::string& pad) {
  json spec = base_spec();
  spec["pad"] = pad;
  RunControl c;
  c.threads = 1;
  c.sample_file = bed;
  // The progress counts the breaks as they happen.
  std::vector<std::int64_t> broken_seen;
  c.progress_interval_s = 0.0;
  c.on_progress = [&](const RunProgress& p) {
    if (p.phase == "seating" || p.phase == "loading") broken_seen.push_back(p.broken_bonds);
  };
  const fs::path out = scratch("smoke_" + pad + ".h5");
  const RunResult r = run_box_test(spec, out, c);
  EXPECT_EQ(r.outcome, RunOutcome::kCompleted);
  EXPECT_FALSE(broken_seen.empty());
  EXPECT_TRUE(std::is_sorted(broken_seen.begin(), broken_seen.end()));
  EXPECT_GE(broken_seen.empty() ? 0 : broken_seen.front(), 0);
  const json& s = r.summary;
  EXPECT_EQ(s.at("run").at("breakage"), "asperity");
  const auto& cycles = s.at("cycles");
  EXPECT_EQ(cycles.size(), static_cast<std::size_t>(smoke_cycles()));
  std::uint64_t last = 0;
  for (const auto& cy : cycles) {
    const auto n = cy.at("broken_asperities").get<std::uint64_t>();
    EXPECT_EQ(n, cy.at("broken_bonds").get<std::uint64_t>());
    EXPECT_GE(n, last) << "broken asperities went down";
    // How close the bonds came: a bond that broke in the cycle had reached its strength, one
    // that did not stayed below it; every asperity bond is loaded by gravity at least.
    const double u = cy.at("max_bond_utilisation").get<double>();
    EXPECT_GT(u, 0.0);
    if (n > last) {
      EXPECT_GE(u, 1.0);
    } else {
      EXPECT_LE(u, 1.0);
    }
    EXPECT_LE(cy.at("bonds_over_half_strength").get<std::uint64_t>(),
              2 * s.at("run").at("ballast_particles").get<std::uint64_t>());
    if (u < 0.5) {
      EXPECT_EQ(cy.at("bonds_over_half_strength").get<std::uint64_t>(), 0u);
    }
    const std::string zone = cy.at("max_bond_utilisation_zone").get<std::string>();
    EXPECT_TRUE(zone == "interface" || zone == "beneath" || zone == "elsewhere") << zone;
    last = n;
  }
  const auto total = s.at("run").at("broken_bonds_total").get<std::uint64_t>();
  EXPECT_EQ(total, last);
  EXPECT_LE(broken_seen.empty() ? 0 : broken_seen.back(), static_cast<std::int64_t>(total));

  // The break records in the results file.
  const io::File f = io::File::open(out);
  const auto t = f.read<double>("breakage/time").data;
  const auto cycle = f.read<std::int64_t>("breakage/cycle").data;
  const auto particle = f.read<std::int64_t>("breakage/particle").data;
  const auto zone = f.read<std::int64_t>("breakage/zone").data;
  const auto sigma = f.read<double>("breakage/sigma").data;
  const auto tau = f.read<double>("breakage/tau").data;
  const auto position = f.read<double>("breakage/position").data;
  EXPECT_EQ(t.size(), total);
  EXPECT_EQ(position.size(), 3 * total);
  const auto particles = s.at("run").at("ballast_particles").get<std::int64_t>();
  int zones[3] = {0, 0, 0};
  for (std::size_t i = 0; i < t.size(); ++i) {
    EXPECT_GE(cycle[i], 0);
    EXPECT_LE(cycle[i], smoke_cycles());
    EXPECT_GE(particle[i], 0);
    EXPECT_LT(particle[i], particles);
    EXPECT_GE(zone[i], 0);
    EXPECT_LE(zone[i], 2);
    ++zones[std::clamp<std::int64_t>(zone[i], 0, 2)];
    EXPECT_GT(std::max(sigma[i], tau[i]), bond_strength_Pa());
    if (i > 0) {
      EXPECT_GE(t[i], t[i - 1]);
    }
    // Times count from the start of cyclic loading (3 Hz in every preset): a break while the
    // sleeper is seated (cycle 0) is at a negative time, one in cycle k within that cycle.
    constexpr double kPeriod = 1.0 / 3.0;
    if (cycle[i] == 0) {
      EXPECT_LT(t[i], 0.0);
    } else {
      EXPECT_GE(t[i], (cycle[i] - 1) * kPeriod - 1e-9);
      EXPECT_LE(t[i], cycle[i] * kPeriod + 1e-9);
    }
  }
  // With weakened bonds the run must break some (else the records above were never read).
  if (bond_strength_Pa() < 5e8) {
    EXPECT_GT(total, 0u) << "no asperity broke at " << bond_strength_Pa() << " Pa";
  }
  const auto& last_cycle = cycles.back();
  std::printf(
      "%s breakage, pad %s, %d cycle(s): broken asperities %llu of %lld particles' %lld "
      "(interface %d, beneath %d, elsewhere %d); max contact force %.0f N; peak bond "
      "utilisation %.3f; time step %.3g s; wall time %.0f s\n",
      base_spec().at("preset").get<std::string>().c_str(), pad.c_str(), smoke_cycles(),
      static_cast<unsigned long long>(total), static_cast<long long>(particles),
      static_cast<long long>(2 * particles), zones[0], zones[1], zones[2],
      last_cycle.at("max_contact_force_N").get<double>(),
      last_cycle.at("max_bond_utilisation").get<double>(),
      s.at("run").at("timestep_min_s").get<double>(), s.at("run").at("wall_time_s").get<double>());
  return total;
}

TEST_F(BreakageSmoke, RunsAndReportsBreaksWithoutAndWithPad) {
  EXPECT_EQ(bed_stats_.value("particle_model", ""), "asperity");
  std::string pads = env_or("BOXDEM_BREAKAGE_PADS", "none") + ",";
  for (std::size_t at; (at = pads.find(',')) != std::string::npos; pads.erase(0, at + 1)) {
    const std::string pad = pads.substr(0, at);
    if (pad.empty()) continue;
    std::printf("broken asperities, pad %s: %llu\n", pad.c_str(),
                static_cast<unsigned long long>(run_and_check(*bed_, pad)));
  }
}

// solver.asperity_mass_scale in the box: every bonded asperity carries the scaled mass and
// moments with its true weight, a released one weighs its scaled mass, and a run
// resumed from a checkpoint taken after breaks ends bit-identical to the one that went on.
TEST_F(BreakageSmoke, ScaledAsperitiesKeepTheirInertiaWhenReleasedAndResume) {
  constexpr double kScale = 25.0;
  json given = base_spec();
  given["cycles"] = 1;
  given["solver"] = {{"asperity_mass_scale", kScale}};
  const spec::JobSpec spec = spec::parse_job_spec(given);
  scenario::BoxTest a(spec, *bed_);
  std::vector<std::string> checkpoints;
  std::vector<std::size_t> breaks_at_checkpoint;
  std::vector<double> wall_at_checkpoint;
  using Clock = std::chrono::steady_clock;
  const auto seconds_since = [](Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
  };
  scenario::BoxTestControl c;
  c.checkpoint_interval_s = 0.1;
  const auto a_start = Clock::now();
  c.on_checkpoint = [&](const std::string& bytes) {
    checkpoints.push_back(bytes);
    breaks_at_checkpoint.push_back(a.record().breaks.size());
    wall_at_checkpoint.push_back(seconds_since(a_start));
  };
  ASSERT_EQ(a.run(c), scenario::BoxTestOutcome::kCompleted);
  const World& w = a.world();
  const Bodies& bd = w.bodies();
  std::size_t scaled = 0, released = 0;
  for (std::uint32_t i = 0; i < w.bonds(); ++i) {
    const std::uint32_t asp = w.pebbles().body[w.bond_b(i)];
    if (w.bond_intact(i)) {
      EXPECT_DOUBLE_EQ(bd.mass[asp], kScale * bd.gravity_mass[asp]) << "bond " << i;
      ++scaled;
    } else {
      EXPECT_EQ(bd.mass[asp], bd.gravity_mass[asp]) << "bond " << i;
      ++released;
    }
    // The moments stay scaled (a sphere's, 0.4 m r^2 of its inertial mass).
    const double r = w.pebbles().radius[w.bond_b(i)];
    EXPECT_NEAR(bd.inertia[asp].x() / (0.4 * bd.mass[asp] * r * r), 1.0, 1e-12) << i;
  }
  EXPECT_EQ(released, a.record().breaks.size());
  EXPECT_GT(released, 0u) << "nothing broke: the release went untested";
  EXPECT_EQ(a.record().asperities_mass_scaled, scaled + released);
  EXPECT_EQ(scaled + released, 2 * a.record().ballast_particles);
  // Before any break the box weighs what the exact one does, though its inertial mass is larger.
  const scenario::BoxTest fresh(spec, *bed_);
  const scenario::BoxTest exact(spec::parse_job_spec(base_spec()), *bed_);
  EXPECT_EQ(fresh.world().total_mass(scenario::kBallastGroup),
            exact.world().total_mass(scenario::kBallastGroup));
  double inertial = 0.0, inertial_exact = 0.0;
  for (const double m : fresh.world().bodies().mass) inertial += m;
  for (const double m : exact.world().bodies().mass) inertial_exact += m;
  EXPECT_GT(inertial, inertial_exact);

  // Resume from the first checkpoint taken after a break (the last one if none).
  std::size_t pick = checkpoints.size() - 1;
  for (std::size_t k = 0; k < checkpoints.size(); ++k) {
    if (breaks_at_checkpoint[k] > 0) {
      pick = k;
      break;
    }
  }
  ASSERT_FALSE(checkpoints.empty());
  // Builds with box state version 8 did not checkpoint the builds that ran a test: their
  // checkpoints must be refused by name, not parsed as if the layout were the same.
  std::string older = checkpoints[pick];
  const std::uint32_t eight = 8;
  std::memcpy(older.data() + 4, &eight, sizeof eight);
  try {
    scenario::BoxTest refused(spec, older);
    ADD_FAILURE() << "a version-8 checkpoint was accepted";
  } catch (const std::runtime_error& e) {
    // Any later version refuses it (10 added CycleRecord::pad_sleeper_overlap_ratio), naming
    // both versions.
    EXPECT_NE(std::string(e.what()).find("box state version 8, this build reads version "),
              std::string::npos)
        << e.what();
  }
  // A checkpoint that another build wrote: the resumed run names both builds, in order.
  {
    std::string other = checkpoints[pick];
    const std::string mine = version_string();
    // Every mention of this build (the bed's statistics name it too) becomes another's.
    const std::string theirs(mine.size(), 'x');
    std::size_t replaced = 0;
    for (auto at = other.find(mine); at != std::string::npos; at = other.find(mine, at)) {
      other.replace(at, mine.size(), theirs);
      ++replaced;
    }
    ASSERT_GT(replaced, 0u);
    const scenario::BoxTest c2(spec, other);
    EXPECT_EQ(c2.record().code_versions, (std::vector<std::string>{theirs, mine}));
  }
  scenario::BoxTest b(spec, checkpoints[pick]);
  EXPECT_EQ(b.record().code_versions, std::vector<std::string>{version_string()});  // one build
  const auto b_start = Clock::now();
  ASSERT_EQ(b.run({}), scenario::BoxTestOutcome::kCompleted);
  // The resumed run's wall time counts the first segment up to its checkpoint, not only its own.
  const double b_wall = seconds_since(b_start);
  EXPECT_NEAR(b.record().wall_time_s - b_wall, wall_at_checkpoint[pick],
              0.05 + 0.02 * wall_at_checkpoint[pick])
      << "resumed " << b.record().wall_time_s << " s, its own segment " << b_wall << " s";
  EXPECT_EQ(b.record().breaks.size(), a.record().breaks.size());
  EXPECT_EQ(b.record().asperities_mass_scaled, a.record().asperities_mass_scaled);
  EXPECT_EQ(b.world().bodies().mass, bd.mass);
  EXPECT_EQ(b.world().bodies().x, bd.x);
  std::printf(
      "asperity_mass_scale %g: %zu released, %zu still scaled, resumed from checkpoint "
      "%zu of %zu (%zu breaks by then), %llu steps\n",
      kScale, released, scaled, pick + 1, checkpoints.size(), breaks_at_checkpoint[pick],
      static_cast<unsigned long long>(a.record().steps));
}

}  // namespace
}  // namespace boxdem
