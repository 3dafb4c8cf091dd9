// Bad job specs fail with a message naming the field (JSON pointer) and the limit; good ones get
// the preset's defaults.
#include <gtest/gtest.h>

#include "solver/core/error.hpp"
#include "solver/spec/job_spec.hpp"

namespace boxdem::spec {
namespace {

using nlohmann::json;

std::string error_pointer(const json& j) {
  try {
    parse_job_spec(j);
  } catch (const SpecError& e) {
    return e.pointer() + " | " + e.detail();
  }
  return "accepted";
}

TEST(JobSpec, DefaultsArePaper) {
  const JobSpec s = parse_job_spec(json::object());
  EXPECT_EQ(s.preset, "paper");
  EXPECT_EQ(s.cycles, 15);
  EXPECT_DOUBLE_EQ(s.load.min_N, 3000.0);
  EXPECT_DOUBLE_EQ(s.load.max_N, 40000.0);
  EXPECT_DOUBLE_EQ(s.load.frequency_Hz, 3.0);
  EXPECT_FALSE(s.has_pad());
  EXPECT_DOUBLE_EQ(s.box().length_x_m, 0.30);
  EXPECT_DOUBLE_EQ(s.box().sleeper_bottom_z(), 0.30);
  EXPECT_EQ(parse_job_spec(json{{"breakage", "asperity"}}).cycles, 20);
}

TEST(JobSpec, ReducedPresetsKeepTheBearingPressure) {
  for (const char* p : {"smoke", "tiny"}) {
    const JobSpec s = parse_job_spec(json{{"preset", p}});
    const double area = s.box().base_area_m2();
    EXPECT_NEAR(s.load.max_N / area / 1e6, 40e3 / 0.075 / 1e6, 1e-9) << p;
    EXPECT_NEAR(s.load.min_N / area / 1e6, 3e3 / 0.075 / 1e6, 1e-9) << p;
    EXPECT_FALSE(preset_differences(p).empty());
  }
}

TEST(JobSpec, BadSpecsNameTheField) {
  EXPECT_EQ(error_pointer(json{{"cycles", "many"}}).substr(0, 8), "/cycles ");
  EXPECT_EQ(error_pointer(json{{"cycles", 0}}).substr(0, 8), "/cycles ");
  EXPECT_NE(error_pointer(json{{"cycles", 100000}}).find("10000"), std::string::npos);
  EXPECT_EQ(error_pointer(json{{"pad", "squishy"}}).substr(0, 5), "/pad ");
  EXPECT_EQ(error_pointer(json{{"load", {{"min_kN", -1}}}}).substr(0, 13), "/load/min_kN ");
  EXPECT_EQ(error_pointer(json{{"load", {{"min_kN", 50}, {"max_kN", 40}}}}).substr(0, 13),
            "/load/min_kN ");
  const std::string unknown = error_pointer(json{{"cylces", 3}});
  EXPECT_NE(unknown.find("cylces"), std::string::npos) << unknown;
  EXPECT_EQ(error_pointer(json{{"seed", -3}}).substr(0, 6), "/seed ");
  EXPECT_EQ(error_pointer(json{{"preset", "huge"}}).substr(0, 8), "/preset ");
  EXPECT_EQ(error_pointer(json{{"ballast", {{"friction", -1}}}}).substr(0, 9), "/ballast/");
  EXPECT_EQ(error_pointer(json::array()), " | a job spec must be a JSON object");
  // The faster pad scheme only ever makes the spheres' spin heavier.
  EXPECT_EQ(error_pointer(json{{"solver", {{"pad_rotational_inertia_scale", 0.5}}}}),
            "/solver/pad_rotational_inertia_scale | must be >= 1");
  EXPECT_EQ(parse_job_spec(json{{"solver", {{"pad_rotational_inertia_scale", 4}}}})
                .solver.pad_rotational_inertia_scale,
            4.0);
  EXPECT_EQ(parse_job_spec(json::object()).solver.pad_rotational_inertia_scale, 1.0);
}

TEST(JobSpec, SampleKeyIgnoresThePadAndLoads) {
  const json a = {{"preset", "tiny"}, {"seed", 2}, {"pad", "soft"}};
  const json b = {{"preset", "tiny"}, {"seed", 2}, {"pad", "none"}, {"load", {{"max_kN", 2}}}};
  const json c = {{"preset", "tiny"}, {"seed", 3}};
  EXPECT_EQ(sample_key(parse_job_spec(a)), sample_key(parse_job_spec(b)));
  EXPECT_NE(sample_key(parse_job_spec(a)), sample_key(parse_job_spec(c)));
}

}  // namespace
}  // namespace boxdem::spec
