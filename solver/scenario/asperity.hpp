// The breakable ballast particle of the paper's section 5 (Li & McDowell 2018, Table 5, after Lu &
// McDowell 2006, "Discrete element modelling of ballast abrasion", Geotechnique 56(9)): a rigid
// two-ball clump with two smaller "asperity" balls bonded to its surface by parallel bonds. This
// file owns that particle (its geometry, mass properties and bonds), its factory for sample
// preparation, the preparation of a bed of such particles, and the "asperity" object of the job
// spec.
//
// Geometry. The papers give the make-up but not the sizes (we could not find the 2006 note's
// figures), so they are settings, all relative to the clump ball radius R:
//   - two equal balls of radius R, centres a distance ball_spacing_ratio * R apart on the clump
//     axis x (default 1: each centre on the other ball's surface, length 3R, width 2R, so
//     elongation I/L = 0.67, inside the range measured on railway ballast);
//   - one asperity ball of radius r = asperity_radius_ratio * R on each clump ball, touching it
//     (centre distance R + r, no overlap, so the bond starts unloaded and the Hertz contact between
//     the two is open), at asperity_polar_angle_deg from the clump axis measured at that ball's
//     centre, pointing outwards: at the particle's "shoulders", where a crushed stone has its
//     corners. The two asperities are point-symmetric about the particle's centre (one at +y on
//     the -x ball, one at -y on the +x ball), so the centre of mass stays at the clump centre.
//   Default r/R = 0.10, chosen so that the paper's box breaks asperities under the paper's load,
//   as its Fig. 20 shows. A force F through the asperity's centre at an angle t to the bond's
//   axis gives the bond (radius r, lever r) the rim stress sigma = F (4 sin t - cos t) / (pi r^2),
//   at most sqrt(17) F / (pi r^2): with Table 5's 5e8 Pa, F = 3.8e8 r^2 N/m^2 breaks it, 6 kN
//   at r/R 0.25 on a 16 mm ball, 1 kN at 0.10. Measured on the paper preset, seed 1, no pad,
//   the largest utilisation (max_bond_utilisation: sigma / strength) of any bond in the first
//   cycle was 0.37 at r/R 0.25, with no break (max contact force 6.4 kN), while at 0.10 bonds
//   reached their strength and broke within the first cycle. The asperities are then 0.1 % of
//   the particle's volume (abrasion takes small fragments off corners). The price is the step:
//   the bond's rotational frequency goes as r^-1/2, so the step is about 0.5-0.6 times r/R
//   0.25's (measured 1.3-1.7e-7 s against 2.7-3.0e-7 s on the paper bed).
// Each asperity hangs by exactly one parallel bond to its clump ball (radius multiplier x min(R, r)
// = r), so broken bonds are broken asperities; a broken asperity is from then on a free ball with
// its mass and contacts. The asperity-ball pair stays in contact detection: the Hertz contact
// acts beside the bond (both carry compression), as in PFC.
//
// Size. The particle's sieve size (the smallest square aperture it passes along one of its axes;
// 2R for the defaults) is size_scale x a size drawn from the ballast grading (and x the ballast's
// size_scale). The two-ball particle fills 0.90 of its sieve size cubed against about 0.55 for the
// reference stones, so at the grading's sizes the box would hold far fewer than the paper's 1632;
// size_scale is calibrated so that the paper's box holds about 1632 after trimming. Measured on
// the paper preset, seed 1, prepared to its equilibrium criteria (relaxation met in each):
// 1,233 kept at 0.84 (the value before; it had been calibrated under shorter preparation caps),
// 1,722 at 0.786, 1,832 at 0.765 and 1,633 at 0.795, the default (all at r/R 0.25; at the
// default r/R 0.10 the particle is 1.7 % smaller in volume and the box kept 1,657, its
// relaxation stopped by its time cap). The bed's porosity is
// 0.52-0.53 over the box. In the 0.84 bed the core packs at porosity 0.455 (sampled away from the
// walls), but the top 5 cm beside the sleeper is about a quarter solid: a particle that crosses
// the box top is deleted whole, and these particles are large and round.
//
// Preparation. While the bed is made, each particle is one rigid body of four pebbles (the
// intact particle, i.e. the bonds infinitely stiff and unbreakable); after trimming it is split
// into its three bodies with the same rigid motion, and the bonds are made, unloaded. Two
// reasons: the preparation's drops and its g = 50 compaction are numerical devices whose breaks
// would be counted nowhere, and a stiff bond on a light ball sets a time step some 30 times
// smaller than the rigid particle's. The bed's bodies differ from a bonded one's by the bonds'
// micrometre compliance only.
#pragma once
#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string_view>
#include <vector>

#include "solver/model/world.hpp"
#include "solver/scenario/sample.hpp"
#include "solver/scenario/sample_particles.hpp"

namespace boxdem::scenario {

struct AsperitySettings {
  double ball_spacing_ratio = 1.0;         // clump ball centre distance / R, in (0, 2]
  double asperity_radius_ratio = 0.10;     // r / R, in (0, 1]
  double asperity_polar_angle_deg = 45.0;  // from the clump axis, outwards, in [0, 90]
  double size_scale = 0.795;               // particle sieve size / drawn grading size
  // Particles created: fill_fraction as BallastSettings::fill_fraction, calibrated for this
  // particle (the ballast's is calibrated for the clumps). Ignored when ballast.clump_count > 0.
  double fill_fraction = 1.20;
  // Table 5.
  double bond_normal_stiffness_Pa_per_m = 3.5e12;
  double bond_shear_stiffness_Pa_per_m = 3.5e12;
  double bond_tensile_strength_Pa = 5e8;
  double bond_shear_strength_Pa = 5e8;
  double bond_radius_multiplier = 1.0;
};

// The settings of a preset ("paper", "smoke", "tiny"): the particle is the same in all three, it
// is already cheap; the reduced boxes differ only in the preparation (bed_preset).
AsperitySettings asperity_preset(std::string_view preset);
// Reads the spec's "asperity" object over `base`; throws SpecError naming /asperity/<field>.
AsperitySettings asperity_settings_from_json(const nlohmann::json& j, AsperitySettings base);
nlohmann::json to_json(const AsperitySettings& s);
// Geometric and physical checks (the other asperity cannot touch the other ball, ...).
void validate(const AsperitySettings& s);

// Sieve size / R of the particle the settings describe.
double asperity_sieve_factor(const AsperitySettings& s);
// Volume / R^3 of the particle (clump balls' union plus the two asperities).
double asperity_volume_factor(const AsperitySettings& s);

// One particle at a given size, in its own frame: origin at the centre of mass, clump axis x.
struct AsperityParticle {
  double ball_radius_m = 0.0;
  double asperity_radius_m = 0.0;
  BodyTemplate clump;     // the two balls; its principal frame is the particle frame
  BodyTemplate asperity;  // one ball (both asperities are alike)
  std::array<Vec3, 2> asperity_centre_m{};  // particle frame; asperity k sits on clump ball k
  // The intact particle as one rigid body (four pebbles: balls 0, 1, asperities 0, 1) and the
  // rotation from its principal frame to the particle frame.
  BodyTemplate rigid;
  Quat rigid_to_particle = Quat::Identity();
};
AsperityParticle make_asperity_particle(const AsperitySettings& s, double sieve_size_m,
                                        double density_kg_per_m3);

// The asperity bond (one kind for both asperities).
BondKind asperity_bond_kind(const AsperitySettings& s);

// Bodies and bonds of one particle put into a World.
struct PlacedAsperityParticle {
  std::uint32_t clump_body = 0;
  std::array<std::uint32_t, 2> asperity_body{};
  std::array<std::uint32_t, 2> bond{};  // bond k: clump ball k (side a) - asperity k (side b)
};
// Adds the particle with its frame at `x`, turned by `q`, as three bodies joined by two bonds of
// world bond kind `bond_kind`, all at rest.
PlacedAsperityParticle add_asperity_particle(World& w, const AsperityParticle& p, const Vec3& x,
                                             const Quat& q, std::uint16_t material, int bond_kind,
                                             std::int32_t group = kBallastGroup);

// Draws intact (rigid) particles for prepare_bed: sizes from the grading, one rigid template per
// particle, no bonds. particle(t) gives the split make-up of the particle of rigid template t.
class AsperityFactory : public ParticleFactory {
 public:
  AsperityFactory(const AsperitySettings& s, const BallastSettings& ballast);

  std::string model() const override { return "asperity"; }
  std::string settings_json() const override { return to_json(settings_).dump(); }
  ParticleDraft draw(Rng& rng) override;
  double mean_particle_volume_m3() const override;

  const AsperityParticle& particle(std::uint32_t template_id) const {
    return particles_.at(template_id);
  }
  const AsperitySettings& settings() const { return settings_; }

 private:
  AsperitySettings settings_;
  double size_scale_ = 1.0;  // asperity size_scale x ballast size_scale
  double density_kg_per_m3_ = 0.0;
  geometry::Grading grading_;
  std::vector<AsperityParticle> particles_;  // per template
};

// Prepares a bed of asperity particles (prepare_bed with intact particles), then splits every
// particle into its clump and asperities with the rigid motion it had and records its two bonds
// (bond_kinds = {asperity_bond_kind(s)}). Statistics are those of prepare_bed, with bodies_kept
// counting the split bodies. A stopped preparation is returned as prepare_bed left it.
PreparedBed prepare_asperity_bed(const AsperitySettings& s, const BallastSettings& ballast,
                                 const PrepareSettings& prepare,
                                 const PrepareControl& control = {});

}  // namespace boxdem::scenario
