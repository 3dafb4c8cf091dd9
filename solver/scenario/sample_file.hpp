// Prepared beds as files: a sample (HDF5, through solver/io) holds everything needed to rebuild the
// bed in a fresh World (materials, body templates, every body's state, particle ids, particle
// bonds), the settings and seed it was made from, and its statistics. A box test starts from the
// relaxed bed, so a sample carries no contact history: the first step of a loaded bed finds its
// contacts afresh (overlaps, hence normal forces, are exact; stored shear springs start at zero),
// and bonds are re-made unloaded in their current positions.
//
// Layout (all numeric datasets carry units):
//   /            attrs format = "boxdem-sample", format_version, boxdem_version, particle_model,
//                particles_kept, porosity, coordination_number
//   /settings    JSON of BedSettings (seed included);   /seed  uint64
//   /statistics  JSON of BedStatistics
//   /particle_settings  JSON of the particle's own settings (asperity beds; absent for clumps)
//   /materials   names (JSON), density_kg_per_m3, shear_modulus_Pa, poisson_ratio, friction,
//                local_damping; row 0 is the ballast, row 1 the walls
//   /templates   pebble_begin, offset (m), radius (m), mass (kg), principal_inertia (kg m^2),
//                mesh_volume (m^3), sieve_size (m), shape (index into /shapes)
//   /shapes      names (JSON)
//   /bodies      position (m), orientation (w, x, y, z), velocity (m/s), angular_momentum,
//                angular_velocity, template, particle, group, flags
//   /pebbles     position (m), radius (m), body: for plotting only, load_bed ignores them
//   /bonds       kinds (JSON), pebble_a, pebble_b (pebble indices within the bed), kind
#pragma once
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "solver/io/h5.hpp"
#include "solver/scenario/sample.hpp"

namespace boxdem::scenario {

inline constexpr int kSampleFormatVersion = 1;

// Writes the bed into `g` (a file's root, or a group of a results file).
void write_bed(io::Group& g, const PreparedBed& bed, const BedSettings& settings);
// Writes a sample file atomically (complete under its name, or not there at all).
void write_bed_file(const std::filesystem::path& path, const PreparedBed& bed,
                    const BedSettings& settings);

struct LoadedBed {
  SampleMaterials materials;         // ids in the World loaded into
  BedSettings settings;              // what the bed was made from (box geometry, seed, ...)
  nlohmann::json settings_json;      // the same as stored, before defaults fill it in
  nlohmann::json particle_settings;  // the particle's own settings (asperity); null if none
  std::string boxdem_version;        // of the build that made the bed
  BedStatistics stats;
  std::string particle_model;
  std::vector<std::string> shape_names;
  std::vector<BodyTemplate> templates;
  std::uint32_t first_body = 0;  // the bed's bodies are [first_body, first_body + size)
  std::vector<std::uint32_t> body_template;
  std::vector<std::uint32_t> body_particle;
  double local_damping = 0.0;  // the ballast's; the World's setting is left to the caller
};

// Adds the bed's two materials, its bodies (with their exact stored state: position, orientation,
// velocity, angular momentum and velocity) and its bonds to `w`. Walls are not in a sample; the
// box test adds them from settings.prepare.box with materials.wall. Throws io::H5Error or
// std::runtime_error for a file that is not a sample of a supported version.
LoadedBed load_bed(const io::Group& g, World& w);
LoadedBed load_bed(const std::filesystem::path& path, World& w);

// Preparation checkpoints kept in a file (PrepareControl::on_checkpoint and resume_state): from
// here on `control` writes each one to `path`, atomically, every `interval_s` simulated seconds.
// With `resume`, a preparation checkpoint already in `path` is continued; returns whether there
// was one. With `resume` and a file there that is not a preparation checkpoint (a box test's),
// throws std::runtime_error naming it rather than write over it.
bool keep_prepare_checkpoints(PrepareControl& control, const std::filesystem::path& path,
                              double interval_s, bool resume);

}  // namespace boxdem::scenario
