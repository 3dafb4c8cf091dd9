// Lu & McDowell's particle on its own: its geometry (asperities touching their own ball only, the
// sieve size), mass properties against a brute-force integration, the intact particle's principal
// frame, the bond kind, and the spec's "asperity" object.
#include <gtest/gtest.h>

#include <cmath>

#include "solver/core/error.hpp"
#include "solver/scenario/asperity.hpp"
#include "solver/spec/job_spec.hpp"

namespace boxdem::scenario {
namespace {

TEST(AsperityParticle, GeometryOfTheDefaults) {
  const AsperitySettings s;
  // Passing along the clump axis, the asperities fit inside the balls' square at 45 degrees:
  // the sieve size is the balls' diameter.
  EXPECT_NEAR(asperity_sieve_factor(s), 2.0, 1e-9);
  const AsperityParticle p = make_asperity_particle(s, 0.04, 2960.0);
  EXPECT_NEAR(p.ball_radius_m, 0.02, 1e-12);
  EXPECT_NEAR(p.asperity_radius_m, 0.002, 1e-12);
  const double R = p.ball_radius_m, r = p.asperity_radius_m;
  for (int k = 0; k < 2; ++k) {
    const Vec3& a = p.asperity_centre_m[k];
    // Touching its own ball (no overlap, so the bond and the Hertz contact start unloaded) ...
    EXPECT_NEAR((a - p.clump.offsets_m[k]).norm(), R + r, 1e-15);
    // ... and clear of the other one.
    EXPECT_GT((a - p.clump.offsets_m[1 - k]).norm(), R + r + 0.1 * r);
    // At 45 degrees from the axis, outwards.
    const Vec3 n = (a - p.clump.offsets_m[k]).normalized();
    const double outward = k == 0 ? -1.0 : 1.0;
    EXPECT_NEAR(std::acos(outward * n.x()) * 180.0 / kPi, 45.0, 1e-9);
  }
  // Point-symmetric, so the centre of mass stays at the clump centre.
  EXPECT_LT((p.asperity_centre_m[0] + p.asperity_centre_m[1]).norm(), 1e-15);
  // Volume: two balls with centres R apart (union 9/4 pi R^3) plus two asperities.
  const double v = 2.25 * kPi * R * R * R + 2.0 * 4.0 / 3.0 * kPi * r * r * r;
  EXPECT_NEAR(p.rigid.mesh_volume_m3 / v, 1.0, 1e-12);
  EXPECT_NEAR(asperity_volume_factor(s), v / (R * R * R), 1e-9);
}

// The union of two balls by brute force on a lattice: volume and the moments about x and y.
TEST(AsperityParticle, ClumpMassPropertiesMatchIntegration) {
  for (const double spacing : {0.5, 1.0, 1.6}) {
    AsperitySettings s;
    s.ball_spacing_ratio = spacing;
    const AsperityParticle p = make_asperity_particle(s, 0.04, 1000.0);
    const double R = p.ball_radius_m, c = 0.5 * spacing * R;
    const int n = 240;
    const double h = 2.0 * (c + R) / n;
    double vol = 0.0, ixx = 0.0, iyy = 0.0;
    for (int i = 0; i < n; ++i) {
      const double x = -(c + R) + (i + 0.5) * h;
      for (int j = 0; j < n; ++j) {
        const double y = -(c + R) + (j + 0.5) * h;
        for (int k = 0; k < n; ++k) {
          const double z = -(c + R) + (k + 0.5) * h;
          const double yz = y * y + z * z;
          if ((x - c) * (x - c) + yz > R * R && (x + c) * (x + c) + yz > R * R) continue;
          vol += 1.0;
          ixx += yz;
          iyy += x * x + z * z;
        }
      }
    }
    const double dv = h * h * h;
    vol *= dv;
    ixx *= 1000.0 * dv;
    iyy *= 1000.0 * dv;
    EXPECT_NEAR(p.clump.mesh_volume_m3 / vol, 1.0, 2e-3) << spacing;
    EXPECT_NEAR(p.clump.mass_kg, 1000.0 * p.clump.mesh_volume_m3, 1e-15);
    EXPECT_NEAR(p.clump.principal_inertia_kg_m2.x() / ixx, 1.0, 4e-3) << spacing;
    EXPECT_NEAR(p.clump.principal_inertia_kg_m2.y() / iyy, 1.0, 4e-3) << spacing;
    EXPECT_EQ(p.clump.principal_inertia_kg_m2.y(), p.clump.principal_inertia_kg_m2.z());
  }
}

TEST(AsperityParticle, IntactParticleIsTheSameSpheresInItsPrincipalFrame) {
  const AsperitySettings s;
  const AsperityParticle p = make_asperity_particle(s, 0.035, 2960.0);
  const Mat3 V = p.rigid_to_particle.toRotationMatrix();
  ASSERT_EQ(p.rigid.offsets_m.size(), 4u);
  const Vec3 in_particle[4] = {p.clump.offsets_m[0], p.clump.offsets_m[1], p.asperity_centre_m[0],
                               p.asperity_centre_m[1]};
  for (int i = 0; i < 4; ++i) EXPECT_LT((V * p.rigid.offsets_m[i] - in_particle[i]).norm(), 1e-15);
  EXPECT_DOUBLE_EQ(p.rigid.mass_kg, p.clump.mass_kg + 2.0 * p.asperity.mass_kg);
  // Its inertia tensor is diagonal in its principal frame: rebuild it there from the parts.
  Mat3 J = Mat3::Zero();
  const Mat3 Vt = V.transpose();
  J += Vt * Mat3(p.clump.principal_inertia_kg_m2.asDiagonal()) * V;
  for (const Vec3& a : p.asperity_centre_m) {
    const Vec3 d = Vt * a;
    J += p.asperity.principal_inertia_kg_m2.x() * Mat3::Identity() +
         p.asperity.mass_kg * (d.squaredNorm() * Mat3::Identity() - d * d.transpose());
  }
  const double scale = J.norm();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      const double expected = i == j ? p.rigid.principal_inertia_kg_m2[i] : 0.0;
      EXPECT_NEAR(J(i, j), expected, 1e-12 * scale);
    }
}

TEST(AsperityParticle, BondKindIsTable5) {
  const BondKind k = asperity_bond_kind(AsperitySettings{});
  EXPECT_TRUE(k.parallel_bond);
  EXPECT_FALSE(k.contact_bond);
  EXPECT_EQ(k.pb.kn_Pa_per_m, 3.5e12);
  EXPECT_EQ(k.pb.ks_Pa_per_m, 3.5e12);
  EXPECT_EQ(k.pb.tensile_strength_Pa, 5e8);
  EXPECT_EQ(k.pb.shear_strength_Pa, 5e8);
  EXPECT_EQ(k.pb.radius_multiplier, 1.0);
}

TEST(AsperitySpec, ParsedIntoTheJobSpec) {
  const spec::JobSpec a = spec::parse_job_spec({{"breakage", "asperity"}});
  EXPECT_EQ(a.cycles, 20);
  EXPECT_EQ(a.asperity.asperity_radius_ratio, AsperitySettings{}.asperity_radius_ratio);
  const nlohmann::json given = {
      {"preset", "smoke"},
      {"breakage", "asperity"},
      {"asperity", {{"asperity_radius_ratio", 0.2}, {"bond_tensile_strength_Pa", 1e8}}}};
  const spec::JobSpec b = spec::parse_job_spec(given);
  EXPECT_EQ(b.asperity.asperity_radius_ratio, 0.2);
  EXPECT_EQ(b.asperity.bond_tensile_strength_Pa, 1e8);
  EXPECT_EQ(b.asperity.bond_shear_strength_Pa, 5e8);
  // The particle is part of what decides the bed, and of the resolved spec.
  EXPECT_NE(spec::sample_key(a),
            spec::sample_key(spec::parse_job_spec(
                {{"breakage", "asperity"}, {"asperity", {{"asperity_polar_angle_deg", 30.0}}}})));
  EXPECT_EQ(spec::to_json(b).at("asperity").at("asperity_radius_ratio"), 0.2);
  // Round trip through JSON.
  const AsperitySettings back =
      asperity_settings_from_json(to_json(b.asperity), AsperitySettings{});
  EXPECT_EQ(to_json(back), to_json(b.asperity));
}

TEST(AsperitySpec, ErrorsNameTheField) {
  auto pointer_of = [](const nlohmann::json& given) {
    try {
      spec::parse_job_spec(given);
    } catch (const SpecError& e) {
      return e.pointer();
    }
    return std::string("no error");
  };
  EXPECT_EQ(pointer_of({{"asperity", {{"asperity_radius_ratio", 0.0}}}}),
            "/asperity/asperity_radius_ratio");
  EXPECT_EQ(pointer_of({{"asperity", {{"asperity_polar_angle_deg", 120.0}}}}),
            "/asperity/asperity_polar_angle_deg");
  EXPECT_EQ(pointer_of({{"asperity", {{"spacing", 1.0}}}}), "/asperity/spacing");
  // The asperity mass scale: 1 to 1000, and only where there are asperities to scale.
  EXPECT_EQ(pointer_of({{"breakage", "asperity"}, {"solver", {{"asperity_mass_scale", 0.5}}}}),
            "/solver/asperity_mass_scale");
  EXPECT_EQ(pointer_of({{"breakage", "asperity"}, {"solver", {{"asperity_mass_scale", 2e3}}}}),
            "/solver/asperity_mass_scale");
  EXPECT_EQ(pointer_of({{"solver", {{"asperity_mass_scale", 25.0}}}}),
            "/solver/asperity_mass_scale");
  EXPECT_EQ(pointer_of({{"breakage", "asperity"}, {"solver", {{"asperity_mass_scale", 25.0}}}}),
            "no error");
  EXPECT_EQ(spec::to_json(spec::parse_job_spec({{"breakage", "asperity"},
                                                {"solver", {{"asperity_mass_scale", 25.0}}}}))
                .at("solver")
                .at("asperity_mass_scale"),
            25.0);
  // The C++ reader says the same without the schema in front of it.
  try {
    asperity_settings_from_json({{"ball_spacing_ratio", 2.5}}, AsperitySettings{});
    ADD_FAILURE() << "no error";
  } catch (const SpecError& e) {
    EXPECT_EQ(e.pointer(), "/asperity/ball_spacing_ratio");
  }
}

}  // namespace
}  // namespace boxdem::scenario
