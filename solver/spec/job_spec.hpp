// The job spec: one box test as users submit it (schemas/job-spec.schema.json). Parsing validates
// against the embedded schema first (so the CLI and the service reject exactly the same specs),
// then applies the preset's defaults and the cross-field rules the schema cannot express
// (F_min < F_max, ...). Every error is a boxdem::SpecError naming the field as a JSON pointer and
// the limit. Shared by the solver (boxdem run) and the service (POST /v1/jobs).
#pragma once
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "solver/core/json_difference.hpp"
#include "solver/scenario/asperity.hpp"
#include "solver/scenario/box_geometry.hpp"
#include "solver/scenario/sample.hpp"
#include "solver/scenario/sample_file.hpp"

namespace boxdem::spec {

struct LoadSpec {
  double min_N = 3000.0;
  double max_N = 40000.0;
  double frequency_Hz = 3.0;
  // Seating: the force rises from zero to min_N over ramp_s and is held for hold_s, then cyclic
  // loading starts (t = 0, displacement zero).
  double ramp_s = 0.05;
  double hold_s = 0.05;
};

struct SolverSpec {
  bool auto_timestep = true;
  double timestep_s = 1e-6;  // when !auto_timestep
  double timestep_safety = 0.5;
  double timestep_max_s = 2e-5;
  // The faster scheme of issue 8 item 3, off (1) by default: the pad spheres' moments of inertia
  // times this, their mass true (scenario::PadSpec::rotational_inertia_scale).
  double pad_rotational_inertia_scale = 1.0;
  // Breakage runs: each bonded asperity ball's mass and moments times this, its weight true while
  // bonded and scaled alike once released (scenario::BoxTest::scale_asperities). 1: exact.
  double asperity_mass_scale = 1.0;
};

struct OutputSpec {
  double sample_interval_s = 5e-4;      // time series resolution
  double checkpoint_interval_s = 0.25;  // simulated seconds between checkpoints (0: only on stop)
};

struct WallSpec {
  double shear_modulus_Pa = 28e9;
  double poisson_ratio = 0.25;
  double friction = 0.5;
  bool rigid = false;
};

struct JobSpec {
  std::string name;
  std::string preset = "paper";
  std::uint64_t seed = 1;
  int cycles = 15;
  std::string breakage = "none";        // "none" | "asperity"
  scenario::AsperitySettings asperity;  // the breakage particle (spec "asperity")
  std::string sample;                   // prepared sample id (service); empty: prepare
  nlohmann::json pad = "none";          // "none" | preset name | object
  LoadSpec load;
  scenario::BedSettings bed;  // ballast, box geometry and preparation
  WallSpec walls;
  SolverSpec solver;
  OutputSpec output;
  nlohmann::json given;  // the spec as submitted

  bool has_pad() const { return !(pad.is_string() && pad.get<std::string>() == "none"); }
  const scenario::BoxGeometry& box() const { return bed.prepare.box; }
};

// Parses and validates; throws boxdem::SpecError.
JobSpec parse_job_spec(const nlohmann::json& given);

// Every resolved value (what the run actually used), for provenance and the results file.
nlohmann::json to_json(const JobSpec& s);

// The canonical part of a spec that decides its bed: preset, seed, breakage model, ballast and
// preparation settings. Specs with equal keys share one prepared sample.
nlohmann::json sample_key(const JobSpec& s);

// The bed the spec asks for: the paper's rigid clumps, or with breakage "asperity" Lu & McDowell's
// particles with bonded asperities (issue 7, scenario/asperity.hpp). Depends on sample_key only.
scenario::PreparedBed prepare_spec_bed(const JobSpec& s, const scenario::PrepareControl& control);

// A run on a prepared sample (`boxdem run --sample`, or the bed a resumed run finds beside its
// results) must start from the bed its spec describes: otherwise its results file would record
// one seed and preparation while its stones came from another. Throws SpecError naming the first
// field in which the sample's stored settings differ from the spec's, with both values, and how
// many differ. `name` is how the message names the sample.
void check_sample_matches(const JobSpec& s, const scenario::LoadedBed& bed,
                          const std::string& name);

// How a preset differs from "paper", in words, for the docs and the results file.
nlohmann::json preset_differences(const std::string& preset);

}  // namespace boxdem::spec
