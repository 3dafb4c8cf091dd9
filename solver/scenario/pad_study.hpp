// The ballast-pad contact study (issue 4 item 3): what the law between a ballast pebble and a pad
// sphere does to (1) the pad-test modulus when the pad's bottom face rests on ballast material
// instead of a bonded platen, (2) the indentation of the pad by one ballast clump, and (3) the
// time step; plus the hook for (4), smoke box tests over several seeds, which needs the box test
// and is run by whoever owns it. This file owns the indentation test and the study's bookkeeping.
//
// Indentation: a patch of pad bonded under a fixed rigid platen (the sleeper); one bubble-packed
// ballast clump (a library stone, 41 pebbles, lying on its flat side) beneath it is pushed up into
// the pad at a prescribed slow speed, without rotation, until the pad's reaction reaches
// max_force_N. The indentation is the clump's travel since first contact.
#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "solver/scenario/pad.hpp"
#include "solver/scenario/pad_test.hpp"

namespace boxdem::scenario {

// A patch of pad under a rigid platen and one library stone beneath it: what the indentation and
// the impact share.
struct StoneUnderPadSpec {
  PadSpec pad = pad_preset("soft");
  int patch_columns = 26;  // 85 x 72 mm: wider than the stone's footprint plus the pad's spread
  int patch_rows = 26;
  std::string stone = "ballast-01";  // geometry::library_shape name
  double sieve_size_m = 0.040;       // d50 of the grading
  int pebbles = 41;
  double density_kg_per_m3 = 2960.0;
  double shear_modulus_Pa = 28e9;  // the ballast's (paper Table 1)
  double poisson = 0.25;
  double friction = 0.5;
  double timestep_safety = 0.5;  // TimeStepSettings::safety, to check a larger step (issue 8)
  // How the stone faces the pad: on its flat side (its short principal axis along the load), or
  // corner first (its farthest pebble straight up into the pad, the sharpest load a stone puts
  // on it).
  enum class Facing : std::uint8_t { kFlat = 0, kCorner = 1 } facing = Facing::kFlat;
};

struct IndentationSpec : StoneUnderPadSpec {
  double max_force_N = 800.0;  // about 40 kN shared by the ~50 clumps under the sleeper
  double speed_m_per_s = 0.1;
  int curve_points = 100;
};

struct IndentationResult {
  BallastPadContact law = BallastPadContact::kLinear;
  std::vector<double> indentation_m, force_N;
  std::vector<int> pad_contacts;              // ballast-pad contacts per sample
  std::vector<double> ballast_overlap_ratio;  // largest ballast-pad overlap / pad radius
  bool reached_max_force = false;
  double depth_at_max_force_m = 0.0;
  // Depth at fractions of max_force_N (1/8, 1/4, 1/2, 1).
  std::vector<double> depth_at_force_fraction_m;
  int pad_contacts_at_peak = 0;
  double peak_ballast_overlap_ratio = 0.0;
  double peak_pad_overlap_ratio = 0.0;  // between pad spheres
  // How the lattice gives way under the stone (issue 30): the largest separation of bonded pad
  // spheres beyond touching, and the largest sideways move of a pad sphere, both over r, per
  // sample and at their peak over the run.
  std::vector<double> pad_extension_ratio, pad_lateral_shift_ratio;
  double peak_pad_extension_ratio = 0.0, peak_pad_lateral_shift_ratio = 0.0;
  // Per sample, the largest pad-pad overlap over r, and per layer (0: the sleeper's) the largest
  // move of a pad sphere towards the sleeper, over r.
  std::vector<double> pad_overlap_ratio;
  std::vector<std::vector<double>> layer_lift_ratio;
  bool reached_sleeper = false;  // a ballast pebble touched the sleeper through the pad
  // The stone's force and travel at the first sample that saw it touch the sleeper.
  double force_at_sleeper_N = 0.0, depth_at_sleeper_m = 0.0;
  double dt_min_s = 0.0, dt_mean_s = 0.0;
  // The step the engine's impact limit would impose at the clump's speed (it pairs the lightest
  // body with the stiffest Hertz pair of the table); the study runs without it (see pad_study.cpp).
  double impact_limit_dt_s = 0.0;
  std::uint64_t steps = 0;
  double wall_time_s = 0.0;
};

IndentationResult indent_pad(const IndentationSpec& spec);

struct BallastContactStudyRow {
  BallastPadContact law = BallastPadContact::kLinear;
  double bonded_modulus_N_per_mm3 = 0.0;          // the calibration stack (unchanged by the law)
  double ballast_platen_modulus_N_per_mm3 = 0.0;  // bottom face on ballast, compression
  double ballast_platen_r_squared = 0.0;
  double ballast_platen_peak_overlap_ratio = 0.0;
  double ballast_platen_dt_min_s = 0.0;
  IndentationResult indentation;
};

struct BallastContactStudySpec {
  PadTestSpec pad_test;         // pad_test.pad is the pad studied
  IndentationSpec indentation;  // its pad is replaced by pad_test.pad with each law
  std::vector<BallastPadContact> laws = {BallastPadContact::kLinear,
                                         BallastPadContact::kHertzPolyurethane,
                                         BallastPadContact::kHertzBallast};
};

std::vector<BallastContactStudyRow> ballast_contact_study(const BallastContactStudySpec& spec);

// ---- a free impact: the check of the faster scheme (issue 8 item 3) ---------------------------
//
// The same stone and patch as the indentation, but the stone is free: it flies into the pad at
// `speed_m_per_s`, `angle_deg` off the pad's normal (so friction drags the face sideways and the
// pad spheres turn), under the pad's local damping and no gravity, for `duration_s`. What a
// scheme that changes the pad's dynamics must leave alone: the peak force on the sleeper, the
// deepest indentation, and the stone's velocity and spin afterwards.
struct ImpactSpec : StoneUnderPadSpec {
  double speed_m_per_s = 0.5;  // the servo's sleeper moves at up to 0.25 m/s
  double angle_deg = 30.0;
  double duration_s = 0.02;
};

struct ImpactResult {
  double peak_sleeper_force_N = 0.0;
  double max_indentation_m = 0.0;  // along the normal, past first contact
  Vec3 final_velocity_m_s = Vec3::Zero();
  Vec3 final_spin_rad_s = Vec3::Zero();
  double contact_time_s = 0.0;  // time with at least one stone-pad contact
  double peak_ballast_overlap_ratio = 0.0;
  std::uint64_t steps = 0;
  double dt_min_s = 0.0, dt_mean_s = 0.0;
  double wall_time_s = 0.0;
};

ImpactResult impact_pad(const ImpactSpec& spec);

// ---- part (4): smoke box tests ------------------------------------------------------------

// What one box test reports for the comparison; the runner is the box test's owner's.
struct BoxSmokeOutcome {
  double permanent_settlement_m = 0.0;      // at the last cycle's minimum load
  double trackbed_stiffness_N_per_m = 0.0;  // last cycle, (Fmax - Fmin) / (dmax - dmin)
  double mean_dt_s = 0.0;
  double wall_time_s = 0.0;
};
using BoxSmokeRunner = std::function<BoxSmokeOutcome(const PadSpec& pad, std::uint64_t seed)>;

struct BoxSmokeComparison {
  BallastPadContact law = BallastPadContact::kLinear;
  std::vector<std::uint64_t> seeds;
  std::vector<BoxSmokeOutcome> runs;
  double mean_settlement_m = 0.0, sd_settlement_m = 0.0;
  double mean_stiffness_N_per_m = 0.0, sd_stiffness_N_per_m = 0.0;
  double mean_dt_s = 0.0;
};

// Runs `run` for every law and seed (the pad otherwise as given) and aggregates mean and sample
// standard deviation per law.
std::vector<BoxSmokeComparison> compare_ballast_contacts_in_box(
    const PadSpec& pad, const std::vector<BallastPadContact>& laws,
    const std::vector<std::uint64_t>& seeds, const BoxSmokeRunner& run);

}  // namespace boxdem::scenario
