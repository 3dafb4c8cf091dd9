// Sample files: a prepared bed written to HDF5 and loaded into a fresh World is the same bed, bit
// for bit, with its templates, particle ids, materials, settings and statistics; it stays at rest
// when stepped; and files that are not samples are refused.
#include <gtest/gtest.h>

#include <filesystem>

#include "solver/io/h5.hpp"
#include "solver/scenario/sample_file.hpp"
#include "solver/scenario/sample_settings.hpp"
#include "tests/prepare/prepare_test_util.hpp"

namespace boxdem::scenario {
namespace {

using testing::expect_same_bodies;
using testing::reduced_bed;
using testing::reduced_settings;
using testing::same_bits;

class TempDir {
 public:
  TempDir() {
    path_ = std::filesystem::temp_directory_path() /
            ("boxdem-prepare-test-" +
             std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "-" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::filesystem::path operator/(const char* name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

TEST(SampleFile, RoundTripsIntoAFreshWorldExactly) {
  const TempDir dir;
  const auto path = dir / "bed.h5";
  const PreparedBed& bed = reduced_bed();
  const BedSettings settings = reduced_settings();
  write_bed_file(path, bed, settings);
  ASSERT_TRUE(std::filesystem::exists(path));

  World w;
  const LoadedBed loaded = load_bed(path, w);
  expect_same_bodies(bed.world, w);
  EXPECT_EQ(loaded.first_body, 0u);
  EXPECT_EQ(loaded.body_particle, bed.body_particle);
  EXPECT_EQ(loaded.body_template, bed.body_template);
  ASSERT_EQ(loaded.templates.size(), bed.templates.size());
  for (std::size_t t = 0; t < bed.templates.size(); ++t) {
    const BodyTemplate &a = bed.templates[t], &b = loaded.templates[t];
    EXPECT_TRUE(same_bits(a.offsets_m, b.offsets_m));
    EXPECT_TRUE(same_bits(a.radii_m, b.radii_m));
    EXPECT_EQ(a.mass_kg, b.mass_kg);
    EXPECT_EQ(a.principal_inertia_kg_m2, b.principal_inertia_kg_m2);
    EXPECT_EQ(a.mesh_volume_m3, b.mesh_volume_m3);
    EXPECT_EQ(a.sieve_size_m, b.sieve_size_m);
    EXPECT_EQ(a.shape, b.shape);
  }
  // Pebble world positions follow from the exact poses.
  for (std::uint32_t b = 0; b < w.bodies().size(); ++b)
    for (auto p = w.bodies().pebble_begin[b]; p < w.bodies().pebble_begin[b + 1]; ++p)
      EXPECT_EQ(w.pebbles().x[p], w.bodies().x[b] + w.rotation(b) * w.pebbles().offset[p]);

  // Materials, settings, statistics.
  ASSERT_EQ(w.materials().size(), 2u);
  for (const auto& [mine, theirs] : {std::pair{loaded.materials.ballast, bed.materials.ballast},
                                     std::pair{loaded.materials.wall, bed.materials.wall}}) {
    const Material &a = w.materials()[mine], &b = bed.world.materials()[theirs];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.density_kg_per_m3, b.density_kg_per_m3);
    EXPECT_EQ(a.elastic.shear_modulus_Pa, b.elastic.shear_modulus_Pa);
    EXPECT_EQ(a.elastic.poisson, b.elastic.poisson);
    EXPECT_EQ(a.friction, b.friction);
  }
  EXPECT_EQ(loaded.local_damping, 0.7);
  EXPECT_EQ(to_json(loaded.settings), to_json(settings));
  EXPECT_EQ(loaded.settings.prepare.seed, settings.prepare.seed);
  EXPECT_EQ(to_json(loaded.stats), to_json(bed.stats));
  EXPECT_EQ(loaded.particle_model, "clump");
  EXPECT_EQ(loaded.shape_names, bed.shape_names);

  // A box test starts from it: with walls and gravity, the loaded bed stays where it is.
  add_box_walls(w, loaded.settings.prepare.box, loaded.materials.wall);
  w.settings().gravity = Vec3(0, 0, -10);
  w.settings().damping = loaded.local_damping;
  const std::vector<Vec3> x0 = w.bodies().x;
  w.run_steps(2000);
  double moved = 0.0, mean_moved = 0.0;
  for (std::size_t b = 0; b < x0.size(); ++b) {
    const double d = (w.bodies().x[b] - x0[b]).norm();
    moved = std::max(moved, d);
    mean_moved += d / static_cast<double>(x0.size());
  }
  std::printf(
      "displacement over %.4f s after loading: largest %.3g m, mean %.3g m; mean force ratio "
      "%.3g\n",
      w.time(), moved, mean_moved, w.mean_force_ratio(kBallastGroup));
  // A mis-loaded pose or contact history throws stones centimetres; a trimmed bed only lets a few
  // surface stones, freed by the trim, shift by about a millimetre.
  EXPECT_LT(moved, 2e-3);
  EXPECT_LT(mean_moved, 2e-4);
}

TEST(SampleFile, LoadsBesideOtherBodies) {
  const TempDir dir;
  const auto path = dir / "bed.h5";
  write_bed_file(path, reduced_bed(), reduced_settings());
  World w;
  Material pad;
  pad.name = "pad";
  const int pad_id = w.add_material(pad);
  w.add_sphere(Vec3(1, 1, 1), 0.01, static_cast<std::uint16_t>(pad_id), 2);
  const LoadedBed loaded = load_bed(path, w);
  EXPECT_EQ(loaded.first_body, 1u);
  EXPECT_EQ(loaded.materials.ballast, 1);
  EXPECT_EQ(loaded.materials.wall, 2);
  EXPECT_EQ(w.bodies().size(), 1 + reduced_bed().world.bodies().size());
  EXPECT_EQ(w.bodies().x[1], reduced_bed().world.bodies().x[0]);
}

TEST(SampleFile, RefusesFilesThatAreNotSamples) {
  const TempDir dir;
  const auto path = dir / "other.h5";
  {
    io::File f = io::File::create(path);
    f.set_attr("format", "boxdem-results");
  }
  World w;
  EXPECT_THROW(load_bed(path, w), std::runtime_error);
  {
    io::File f = io::File::create(path);
    f.set_attr("format", "boxdem-sample");
    f.set_attr("format_version", 99);
  }
  try {
    load_bed(path, w);
    FAIL() << "version 99 accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("version 99"), std::string::npos) << e.what();
  }
}

TEST(SampleFile, DatasetsCarryUnits) {
  const TempDir dir;
  const auto path = dir / "bed.h5";
  write_bed_file(path, reduced_bed(), reduced_settings());
  const io::File f = io::File::open(path);
  EXPECT_EQ(f.attr_string("format"), "boxdem-sample");
  EXPECT_EQ(f.open_dataset("bodies/position").unit(), "m");
  EXPECT_EQ(f.open_dataset("bodies/velocity").unit(), "m/s");
  EXPECT_EQ(f.open_dataset("templates/mass").unit(), "kg");
  EXPECT_EQ(f.open_dataset("templates/principal_inertia").unit(), "kg m^2");
  EXPECT_EQ(f.read<double>("bodies/orientation").cols(), 4u);
  EXPECT_EQ(f.read<std::int64_t>("bodies/particle").rows(), reduced_bed().world.bodies().size());
  EXPECT_EQ(f.read<std::uint64_t>("seed").data.at(0), reduced_settings().prepare.seed);
  const auto stats = nlohmann::json::parse(f.read_string("statistics"));
  EXPECT_EQ(stats.at("particles_kept").get<std::size_t>(), reduced_bed().stats.particles_kept);
}

}  // namespace
}  // namespace boxdem::scenario
