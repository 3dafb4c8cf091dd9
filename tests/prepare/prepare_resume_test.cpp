// Preparation checkpoints (and the progress a preparation reports): a bed resumed from any
// checkpoint (mid-phase, at a phase's start, or the one a stop writes) is the bed of a preparation
// that never stopped, bit for bit and on another thread count; a checkpoint of other settings, or a
// damaged one, is refused.
#include <gtest/gtest.h>
#include <omp.h>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "solver/run.hpp"
#include "solver/scenario/asperity.hpp"
#include "tests/prepare/prepare_test_util.hpp"

namespace boxdem::scenario {
namespace {

using testing::expect_same_bodies;

// short_settings with phases of a few hundred steps each, so that each holds a few intervals.
BedSettings resume_settings(std::uint64_t seed) {
  BedSettings s = testing::short_settings(seed);
  s.prepare.settle.max_time_s = 0.05;
  s.prepare.compact.max_time_s = 0.012;
  s.prepare.relax.max_time_s = 0.012;
  return s;
}

constexpr double kInterval = 0.004;  // simulated seconds between checkpoints

struct Reference {
  PreparedBed bed;
  std::vector<std::string> checkpoints;
  std::vector<std::string> phase_of;  // the phase each checkpoint was written in
};

// The uninterrupted preparation and every checkpoint it wrote, made once.
const Reference& reference() {
  static const Reference r = [] {
    Reference out;
    const BedSettings s = resume_settings(7);
    PrepareControl c;
    c.checkpoint_interval_s = kInterval;
    std::string phase;
    c.progress_interval_s = 0.0;
    c.on_progress = [&phase](const PrepareProgress& p) { phase = p.phase; };
    c.on_checkpoint = [&](const std::string& bytes) {
      out.checkpoints.push_back(bytes);
      out.phase_of.push_back(phase);
    };
    out.bed = prepare_bed(s.ballast, s.prepare, c);
    return out;
  }();
  return r;
}

PreparedBed resume_from(const std::string& bytes, int threads = 0) {
  const BedSettings s = resume_settings(7);
  PrepareControl c;
  c.resume_state = bytes;
  const int saved = omp_get_max_threads();
  if (threads > 0) omp_set_num_threads(threads);
  PreparedBed bed = prepare_bed(s.ballast, s.prepare, c);
  omp_set_num_threads(saved);
  return bed;
}

void expect_same_bed(const PreparedBed& a, const PreparedBed& b) {
  ASSERT_TRUE(a.completed);
  ASSERT_TRUE(b.completed);
  expect_same_bodies(a.world, b.world);
  EXPECT_EQ(a.world.time(), b.world.time());
  EXPECT_EQ(a.world.steps(), b.world.steps());
  EXPECT_EQ(a.body_particle, b.body_particle);
  EXPECT_EQ(a.body_template, b.body_template);
  EXPECT_EQ(a.stats.particles_kept, b.stats.particles_kept);
  EXPECT_EQ(a.stats.porosity, b.stats.porosity);
  EXPECT_EQ(a.stats.coordination_number, b.stats.coordination_number);
  EXPECT_EQ(a.stats.sim_time_s, b.stats.sim_time_s);
  ASSERT_EQ(a.stats.phases.size(), 3u);
  ASSERT_EQ(b.stats.phases.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(a.stats.phases[i].name, b.stats.phases[i].name);
    EXPECT_EQ(a.stats.phases[i].steps, b.stats.phases[i].steps) << a.stats.phases[i].name;
    EXPECT_EQ(a.stats.phases[i].sim_time_s, b.stats.phases[i].sim_time_s);
    EXPECT_EQ(a.stats.phases[i].equilibrium_reached, b.stats.phases[i].equilibrium_reached);
    EXPECT_EQ(a.stats.phases[i].mean_force_ratio, b.stats.phases[i].mean_force_ratio);
    EXPECT_EQ(a.stats.phases[i].steps_by_limit, b.stats.phases[i].steps_by_limit);
  }
}

TEST(PrepareResume, CheckpointsAtEachPhaseStartAndEveryInterval) {
  const Reference& r = reference();
  ASSERT_TRUE(r.bed.completed);
  // Each phase: one at its start, then one at the first check past each interval (a check is
  // every 100 steps, so intervals round up to whole checks).
  std::size_t settle = 0, compact = 0, relax = 0;
  for (const auto& p : r.phase_of) {
    settle += p == "settle";
    compact += p == "compact";
    relax += p == "relax";
  }
  EXPECT_EQ(settle + compact + relax, r.checkpoints.size());
  const auto expected = [](const PhaseRecord& p, double block_s) {
    return 1.0 + p.sim_time_s / (kInterval + block_s);
  };
  for (const auto& [n, p] :
       {std::pair{settle, r.bed.stats.phases[0]}, std::pair{compact, r.bed.stats.phases[1]},
        std::pair{relax, r.bed.stats.phases[2]}}) {
    const double block = p.sim_time_s / static_cast<double>(p.steps) * 100.0;
    EXPECT_GE(static_cast<double>(n), std::floor(expected(p, block)) - 1.0) << p.name;
    EXPECT_LE(static_cast<double>(n), 1.0 + p.sim_time_s / kInterval) << p.name;
    EXPECT_GE(n, 2u) << p.name;
  }
}

TEST(PrepareResume, FromMidSettlingAtCompactionStartAndMidRelaxationSameBedBitForBit) {
  const Reference& r = reference();
  ASSERT_GE(r.checkpoints.size(), 6u);
  // The checkpoints in order: settle start, its intervals, compact start, ..., relax's last.
  const std::size_t mid_settle = 3;
  std::size_t compact_start = 0;
  while (compact_start < r.phase_of.size() && r.phase_of[compact_start] != "compact")
    ++compact_start;
  ASSERT_EQ(r.phase_of[mid_settle], "settle");
  ASSERT_EQ(r.phase_of.back(), "relax");
  ASSERT_GT(compact_start, mid_settle);
  const std::size_t last = r.checkpoints.size() - 1;  // within relaxation
  expect_same_bed(r.bed, resume_from(r.checkpoints[mid_settle], 1));
  expect_same_bed(r.bed, resume_from(r.checkpoints[compact_start], 2));
  const PreparedBed tail = resume_from(r.checkpoints[last], 2);
  expect_same_bed(r.bed, tail);
  EXPECT_EQ(r.bed.stats.segments, 1);
  EXPECT_EQ(tail.stats.segments, 2);
  EXPECT_EQ(tail.stats.code_versions, r.bed.stats.code_versions);
  const PrepareCheckpointInfo info = describe_prepare_checkpoint(r.checkpoints[last]);
  EXPECT_EQ(info.phase, "relax");
  EXPECT_EQ(info.finished_phases, 2u);
  EXPECT_GT(info.phase_time_s, 0.0);
  EXPECT_EQ(describe_prepare_checkpoint(r.checkpoints[compact_start]).phase_time_s, 0.0);
  // Wall time counts the segments before the resume too: the whole bed's at least its phases'.
  double phases_wall = 0.0;
  for (const auto& p : tail.stats.phases) phases_wall += p.wall_time_s;
  EXPECT_GE(tail.stats.wall_time_s, phases_wall);
  EXPECT_GT(tail.stats.phases[0].wall_time_s, 0.0);
}

TEST(PrepareResume, AStopWritesACheckpointThatResumesToTheSameBed) {
  const BedSettings s = resume_settings(7);
  std::atomic<bool> stop{false};
  std::string last;
  int written = 0;
  PrepareControl c;
  c.stop = &stop;
  c.progress_interval_s = 0.0;
  c.on_progress = [&](const PrepareProgress& p) {
    if (p.phase == "compact" && p.phase_sim_time_s > 0.005) stop = true;
  };
  c.on_checkpoint = [&](const std::string& bytes) {
    last = bytes;
    ++written;
  };  // no interval: phase starts and the stop only
  const PreparedBed stopped = prepare_bed(s.ballast, s.prepare, c);
  ASSERT_FALSE(stopped.completed);
  ASSERT_EQ(stopped.stats.phases.size(), 2u);
  EXPECT_EQ(written, 3);  // settle start, compact start, the stop
  expect_same_bed(reference().bed, resume_from(last));
}

// The run interface's progress names the preparation's stage, in order, and gives the
// equilibrium measures while a gravity phase runs.
TEST(PrepareProgress, RunProgressNamesTheStageAndItsMeasures) {
  std::vector<RunProgress> seen;
  RunControl rc;
  rc.threads = 1;
  rc.progress_interval_s = 0.0;
  rc.on_progress = [&seen](const RunProgress& p) { seen.push_back(p); };
  const auto file = std::filesystem::temp_directory_path() /
                    ("boxdem_stage_" + std::to_string(::getpid()) + ".h5");
  const RunResult r = prepare_sample(nlohmann::json{{"preset", "tiny"}, {"seed", 2}}, file, rc);
  std::filesystem::remove(file);
  ASSERT_EQ(r.outcome, RunOutcome::kCompleted);
  const std::vector<std::string> order = {"create", "settle", "compact", "relax", "trim"};
  std::vector<std::string> stages;
  for (const RunProgress& p : seen) {
    if (p.phase != "preparing") continue;
    if (stages.empty() || stages.back() != p.stage) stages.push_back(p.stage);
    const bool gravity = p.stage == "settle" || p.stage == "compact" || p.stage == "relax";
    if (!gravity) {
      EXPECT_LT(p.mean_force_ratio, 0.0) << p.stage;
    } else if (p.mean_force_ratio >= 0.0) {
      EXPECT_GE(p.mean_speed_m_per_s, 0.0);
    }
  }
  EXPECT_EQ(stages, order);
  std::size_t measured = 0;
  for (const RunProgress& p : seen) measured += p.mean_force_ratio > 0.0;
  EXPECT_GT(measured, 3u);
  EXPECT_EQ(seen.back().phase, "writing");
  EXPECT_TRUE(seen.back().stage.empty());
}

// Prepares resume_settings(7) with a cancel raised at the first progress report `when` accepts;
// gives the bed and the phase each checkpoint was written in.
std::pair<PreparedBed, std::vector<std::string>> cancelled_when(
    const std::function<bool(const PrepareProgress&)>& when) {
  const BedSettings s = resume_settings(7);
  std::atomic<bool> cancel{false};
  std::vector<std::string> phases;
  std::string phase;
  PrepareControl c;
  c.cancel = &cancel;
  c.progress_interval_s = 0.0;
  c.on_progress = [&](const PrepareProgress& p) {
    phase = p.phase;
    if (when(p)) cancel = true;
  };
  c.on_checkpoint = [&](const std::string&) { phases.push_back(phase); };
  PreparedBed bed = prepare_bed(s.ballast, s.prepare, c);
  return {std::move(bed), phases};
}

TEST(PrepareResume, ACancelWritesNoCheckpoint) {
  const auto [bed, phases] = cancelled_when(
      [](const PrepareProgress& p) { return p.phase == "compact" && p.phase_sim_time_s > 0.005; });
  EXPECT_FALSE(bed.completed);
  ASSERT_EQ(bed.stats.phases.size(), 2u);
  EXPECT_GT(bed.stats.phases[1].sim_time_s, 0.005);
  EXPECT_EQ(phases, (std::vector<std::string>{"settle", "compact"}));  // the phase starts only
}

// A cancel that comes while a phase ends (its last block reached the cap) ends the preparation
// before the next phase writes its start checkpoint.
TEST(PrepareResume, ACancelAsAPhaseEndsWritesNoCheckpointForTheNext) {
  const double cap = resume_settings(7).prepare.settle.max_time_s;
  // The settling's last report, forced once the phase is over.
  const auto [bed, phases] = cancelled_when(
      [cap](const PrepareProgress& p) { return p.phase == "settle" && p.phase_sim_time_s >= cap; });
  EXPECT_FALSE(bed.completed);
  ASSERT_EQ(bed.stats.phases.size(), 2u);
  EXPECT_EQ(bed.stats.phases[1].steps, 0u);
  EXPECT_EQ(phases, std::vector<std::string>{"settle"});
}

// A phase resumed while its criterion is being sustained (met at some checks, not yet at
// sustain_checks of them) ends where the uninterrupted one does: the count is in the checkpoint.
TEST(PrepareResume, ResumedWhileEquilibriumIsBeingSustained) {
  BedSettings s = resume_settings(9);
  s.prepare.relax.equilibrium.max_mean_force_ratio = 1e9;  // met at every check
  s.prepare.relax.equilibrium.max_mean_speed_m_per_s = 1e9;
  s.prepare.relax.equilibrium.sustain_checks = 8;
  s.prepare.relax.max_time_s = 1.0;
  std::string mid;  // a relax checkpoint with the criterion met at some checks, not yet enough
  int sustained_max = 0;
  PrepareControl c;
  c.checkpoint_interval_s = 1e-9;  // one at every check
  c.on_checkpoint = [&](const std::string& bytes) {
    const PrepareCheckpointInfo info = describe_prepare_checkpoint(bytes);
    if (info.phase != "relax") return;
    sustained_max = std::max(sustained_max, info.sustained_checks);
    if (info.sustained_checks == 4) mid = bytes;
  };
  const PreparedBed ref = prepare_bed(s.ballast, s.prepare, c);
  ASSERT_TRUE(ref.completed);
  ASSERT_TRUE(ref.stats.phases[2].equilibrium_reached);
  EXPECT_EQ(sustained_max, 7);  // the eighth check ends the phase before a checkpoint
  ASSERT_FALSE(mid.empty());
  PrepareControl r;
  r.resume_state = mid;
  const PreparedBed resumed = prepare_bed(s.ballast, s.prepare, r);
  ASSERT_TRUE(resumed.completed);
  EXPECT_EQ(resumed.stats.phases[2].steps, ref.stats.phases[2].steps);
  EXPECT_TRUE(resumed.stats.phases[2].equilibrium_reached);
  EXPECT_EQ(resumed.stats.segments, 2);
  testing::expect_same_bodies(ref.world, resumed.world);
}

// The asperity particle's own settings are part of what a checkpoint must match, even where the
// particle count would not tell (clump_count given).
TEST(PrepareResume, AnAsperityBedsCheckpointNamesItsParticleSettings) {
  BedSettings b = bed_preset("tiny");
  b.ballast.clump_count = 12;
  b.prepare.seed = 3;
  AsperitySettings a;
  std::string ck;
  PrepareControl c;
  c.on_checkpoint = [&ck](const std::string& bytes) {
    if (ck.empty()) ck = bytes;
  };
  const PreparedBed ref = prepare_asperity_bed(a, b.ballast, b.prepare, c);
  ASSERT_TRUE(ref.completed);
  ASSERT_FALSE(ck.empty());
  a.asperity_radius_ratio = 0.15;
  PrepareControl r;
  r.resume_state = ck;
  try {
    (void)prepare_asperity_bed(a, b.ballast, b.prepare, r);
    ADD_FAILURE() << "an r/R 0.10 checkpoint resumed an r/R 0.15 bed";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("/particle_settings/asperity_radius_ratio: 0.1 there, "
                                         "0.15 now"),
              std::string::npos)
        << e.what();
  }
  // With a refusal handler the preparation starts afresh instead, and says why.
  std::string why;
  r.on_refused_checkpoint = [&why](const std::string& w) { why = w; };
  const PreparedBed fresh = prepare_asperity_bed(a, b.ballast, b.prepare, r);
  EXPECT_TRUE(fresh.completed);
  EXPECT_EQ(fresh.stats.segments, 1);
  EXPECT_NE(why.find("asperity_radius_ratio"), std::string::npos) << why;
}

TEST(PrepareResume, OtherSettingsOrDamagedBytesAreRefused) {
  const Reference& r = reference();
  ASSERT_FALSE(r.checkpoints.empty());
  const std::string& ck = r.checkpoints[1];
  {
    BedSettings s = resume_settings(8);
    PrepareControl c;
    c.resume_state = ck;
    try {
      (void)prepare_bed(s.ballast, s.prepare, c);
      ADD_FAILURE() << "a checkpoint of seed 7 resumed a seed-8 bed";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("other settings"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("/settings/seed: 7 there, 8 now"), std::string::npos)
          << e.what();
    }
  }
  {
    BedSettings s = resume_settings(7);
    s.prepare.compact.gravity_m_per_s2 = 40.0;
    PrepareControl c;
    c.resume_state = ck;
    try {
      (void)prepare_bed(s.ballast, s.prepare, c);
      ADD_FAILURE() << "a checkpoint of g = 50 resumed a g = 40 compaction";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("compact/gravity_m_per_s2: 50.0 there, 40.0 now"),
                std::string::npos)
          << e.what();
    }
  }
  const BedSettings s = resume_settings(7);
  for (const std::string& bad :
       {ck.substr(0, ck.size() / 2), std::string("BXCK") + ck.substr(4), ck + "x"}) {
    PrepareControl c;
    c.resume_state = bad;
    EXPECT_ANY_THROW((void)prepare_bed(s.ballast, s.prepare, c));
  }
  std::string other_version = ck;
  other_version[4] = static_cast<char>(other_version[4] + 1);
  PrepareControl c;
  c.resume_state = other_version;
  try {
    (void)prepare_bed(s.ballast, s.prepare, c);
    ADD_FAILURE() << "another version was read";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("version"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace boxdem::scenario
