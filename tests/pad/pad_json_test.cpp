// The pad's JSON and HDF5 forms (solver/scenario/pad_json.hpp): presets and custom pads, Table 3's
// rules for fields not given, errors that name the field, the pad-test spec against its schema,
// and the curves file read back with its units.
#include <gtest/gtest.h>

#include <unistd.h>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "solver/core/error.hpp"
#include "solver/io/h5.hpp"
#include "solver/scenario/pad_json.hpp"

namespace boxdem::scenario {
namespace {

using nlohmann::json;

std::string pointer_of(const json& j) {
  try {
    pad_spec_from_json(j);
  } catch (const SpecError& e) {
    return e.pointer();
  }
  return "(no error)";
}

TEST(PadJson, PresetsByName) {
  for (const std::string& n : pad_preset_names()) {
    const PadSpec p = pad_spec_from_json(json(n));
    EXPECT_EQ(p.name, n);
    EXPECT_EQ(p.stiffness.linear_kn_N_per_m, pad_preset(n).stiffness.linear_kn_N_per_m);
  }
  EXPECT_EQ(pointer_of(json("medium")), "/pad");
}

TEST(PadJson, CustomFollowsTable3Rules) {
  const PadSpec p = pad_spec_from_json(
      json{{"linear_stiffness_N_per_m", 1000.0}, {"parallel_bond_stiffness_Pa_per_m", 9e7}});
  EXPECT_EQ(p.name, "custom");
  EXPECT_EQ(p.stiffness.linear_ks_N_per_m, 1000.0);        // shear = normal
  EXPECT_EQ(p.stiffness.contact_bond_kn_N_per_m, 1000.0);  // contact bond = linear
  EXPECT_EQ(p.stiffness.contact_bond_ks_N_per_m, 1000.0);
  EXPECT_EQ(p.stiffness.parallel_bond_ks_Pa_per_m, 9e7);
  EXPECT_FALSE(p.calibrated_to_N_per_mm3);
  EXPECT_EQ(p.ballast_contact, BallastPadContact::kLinear);
  EXPECT_EQ(p.sleeper_bond, SleeperBond::kSymmetric);

  const PadSpec t = pad_spec_from_json(json{{"bedding_modulus_N_per_mm3", 0.1},
                                            {"ballast_contact", "hertz-polyurethane"},
                                            {"preset", "table4"}});
  ASSERT_TRUE(t.target_bedding_modulus_N_per_mm3);
  EXPECT_EQ(*t.target_bedding_modulus_N_per_mm3, 0.1);
  EXPECT_EQ(t.stiffness.parallel_bond_kn_Pa_per_m, 2.76e8);  // the base whose ratios it keeps
  EXPECT_EQ(t.ballast_contact, BallastPadContact::kHertzPolyurethane);
}

TEST(PadJson, RoundTrip) {
  PadSpec p = pad_preset("hard");
  p.ballast_contact = BallastPadContact::kHertzBallast;
  p.sleeper_bond = SleeperBond::kParallel;
  p.layers = 4;
  p.rotational_inertia_scale = 3.0;
  const PadSpec q = pad_spec_from_json(to_json(p));
  EXPECT_EQ(q.rotational_inertia_scale, 3.0);
  EXPECT_EQ(q.stiffness.linear_kn_N_per_m, p.stiffness.linear_kn_N_per_m);
  EXPECT_EQ(q.stiffness.parallel_bond_ks_Pa_per_m, p.stiffness.parallel_bond_ks_Pa_per_m);
  EXPECT_EQ(q.layers, 4);
  EXPECT_EQ(q.ballast_contact, p.ballast_contact);
  EXPECT_EQ(q.sleeper_bond, p.sleeper_bond);
  EXPECT_EQ(q.pb_tensile_strength_Pa, kUnbreakable);
}

TEST(PadJson, ErrorsNameTheField) {
  EXPECT_EQ(pointer_of(json{{"stiffness", 1.0}}), "/pad/stiffness");
  EXPECT_EQ(pointer_of(json{{"layers", 0}}), "/pad/layers");
  EXPECT_EQ(pointer_of(json{{"rotational_inertia_scale", 0.5}}), "/pad/rotational_inertia_scale");
  EXPECT_EQ(pointer_of(json{{"layers", 2.5}}), "/pad/layers");
  EXPECT_EQ(pointer_of(json{{"linear_stiffness_N_per_m", -1.0}}), "/pad/linear_stiffness_N_per_m");
  EXPECT_EQ(pointer_of(json{{"linear_stiffness_N_per_m", "soft"}}),
            "/pad/linear_stiffness_N_per_m");
  EXPECT_EQ(pointer_of(json{{"bedding_modulus_N_per_mm3", 0.1}, {"linear_stiffness_N_per_m", 9.0}}),
            "/pad/bedding_modulus_N_per_mm3");
  EXPECT_EQ(pointer_of(json{{"ballast_contact", "quartz"}}), "/pad/ballast_contact");
  EXPECT_EQ(pointer_of(json{{"preset", "medium"}}), "/pad/preset");
  EXPECT_EQ(pointer_of(json(3)), "/pad");
}

TEST(PadJson, PadTestRequest) {
  const PadTestRequest r =
      pad_test_request_from_json(json{{"pad", "hard"},
                                      {"patch", {{"columns", 14}, {"rows", 16}}},
                                      {"modes", {"tension"}},
                                      {"max_stress_Pa", 2e5},
                                      {"platen_speed_m_per_s", 0.05}});
  EXPECT_EQ(r.test.patch_columns, 14);
  EXPECT_EQ(r.test.patch_rows, 16);
  EXPECT_FALSE(r.test.compression);
  EXPECT_TRUE(r.test.tension);
  EXPECT_EQ(r.test.max_stress_Pa, 2e5);
  EXPECT_EQ(*r.test.platen_speed_m_per_s, 0.05);
  EXPECT_EQ(r.test.pad.name, "hard");
  const PadTestRequest full = pad_test_request_from_json(json{{"patch", "full"}});
  EXPECT_EQ(full.test.patch_columns, 0);
  EXPECT_EQ(full.test.pad.name, "soft");  // the default pad

  auto pointer = [](const json& j) {
    try {
      pad_test_request_from_json(j);
    } catch (const SpecError& e) {
      return e.pointer();
    }
    return std::string("(no error)");
  };
  EXPECT_EQ(pointer(json{{"max_stress_Pa", -1.0}}), "/max_stress_Pa");
  EXPECT_EQ(pointer(json{{"patch", {{"columns", 2}, {"rows", 20}}}}), "/patch/columns");
  EXPECT_EQ(pointer(json{{"modes", {"shear"}}}), "/modes/0");
  EXPECT_EQ(pointer(json{{"pad", {{"layers", 20}}}}), "/pad/layers");
  EXPECT_EQ(pointer(json{{"speed", 1.0}}), "/speed");
  EXPECT_EQ(pointer(json{{"bottom_platen", "ballast"}, {"modes", {"tension"}}}), "/modes");
  EXPECT_EQ(
      pointer(json{{"pad", {{"bedding_modulus_N_per_mm3", 0.1}}}, {"calibrate_to_N_per_mm3", 0.2}}),
      "/calibrate_to_N_per_mm3");
}

TEST(PadJson, CurvesFileHasUnits) {
  PadTestResult r;
  r.pad = pad_preset("soft");
  PadTestCurve c;
  c.mode = PadTestMode::kCompression;
  c.time_s = {0.0, 1e-3};
  c.displacement_m = {0.0, 1e-3};
  c.stress_Pa = {0.0, 9.2e4};
  c.sleeper_force_N = {0.0, 9.2e4 * 0.075};
  c.patch_force_N = {0.0, 1.0};
  c.free_edge_stress_Pa = {0.0, 9e4};
  c.peak_overlap_ratio = {0.0, 0.2};
  c.modulus_N_per_mm3 = 0.092;
  r.compression = c;
  const auto path =
      std::filesystem::temp_directory_path() / ("pad_curves_" + std::to_string(::getpid()) + ".h5");
  write_pad_test_h5(path, json{{"pad", "soft"}}, r, to_json(r));
  {
    const io::File f = io::File::open(path);
    EXPECT_EQ(f.attr_string("kind"), "pad-test");
    EXPECT_EQ(f.open_dataset("compression/displacement_m").unit(), "m");
    EXPECT_EQ(f.open_dataset("compression/sleeper_force_N").unit(), "N");
    EXPECT_EQ(f.open_dataset("compression/stress_Pa").unit(), "Pa");
    EXPECT_EQ(f.read<double>("compression/stress_Pa").data[1], 9.2e4);
    EXPECT_EQ(f.open_group("compression").attr_double("modulus_N_per_mm3"), 0.092);
    EXPECT_FALSE(f.exists("tension"));
    EXPECT_EQ(json::parse(f.read_string("spec"))["pad"], "soft");
    EXPECT_TRUE(json::parse(f.read_string("result")).contains("full_pad"));
  }
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace boxdem::scenario
