// The particle factory of sample preparation: what a ballast particle is made of. Preparation
// (sample.cpp) only places, settles and trims "particles"; a factory decides what one particle is:
// one rigid clump today (the paper's model), or later several bodies joined by bonds (Lu &
// McDowell's two-ball clump with bonded breakable asperities, issue 7). Every body a factory
// makes comes from a BodyTemplate the factory registers, so a prepared bed can be written to and
// rebuilt from a file without the factory.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "solver/core/random.hpp"
#include "solver/core/types.hpp"
#include "solver/geometry/bubble_pack.hpp"
#include "solver/geometry/grading.hpp"
#include "solver/model/world.hpp"

namespace boxdem::scenario {

// One rigid body's make-up at its final size: pebbles in its principal frame (relative to the
// centre of mass), mass and principal inertia (from the surface mesh, as in the paper), and the
// solid volume it counts for in the porosity (the mesh volume, not the pebbles' union).
struct BodyTemplate {
  std::vector<Vec3> offsets_m;
  std::vector<double> radii_m;
  double mass_kg = 0.0;
  Vec3 principal_inertia_kg_m2 = Vec3::Zero();
  double mesh_volume_m3 = 0.0;
  double sieve_size_m = 0.0;
  std::int32_t shape = -1;  // index into the factory's shape_names(); -1: none

  // Largest distance from the centre of mass to a pebble's surface.
  double bounding_radius_m() const;
};

// One particle as the factory draws it, in the particle's own frame: its bodies (template, pose
// relative to the particle frame) and the bonds that join them.
struct ParticleDraft {
  struct Body {
    std::uint32_t template_id = 0;
    Vec3 position_m = Vec3::Zero();
    Quat orientation = Quat::Identity();
  };
  struct Bond {
    std::uint32_t body_a = 0, pebble_a = 0;  // body index within the draft, pebble within body
    std::uint32_t body_b = 0, pebble_b = 0;
    std::uint32_t kind = 0;  // index into the factory's bond_kinds()
  };
  std::vector<Body> bodies;
  std::vector<Bond> bonds;
};

class ParticleFactory {
 public:
  virtual ~ParticleFactory() = default;

  // "clump", ...: recorded in the sample so a reader knows what a particle is.
  virtual std::string model() const = 0;
  // Draws the next particle (shape, size) and registers its templates. Deterministic in `rng`.
  virtual ParticleDraft draw(Rng& rng) = 0;
  // Expected solid (mesh) volume of one particle, for choosing how many to create.
  virtual double mean_particle_volume_m3() const = 0;
  virtual std::vector<std::string> shape_names() const { return {}; }
  // The particle's own settings as JSON text when they are not in BallastSettings ("null" when
  // there are none), so that a preparation checkpoint can tell them apart.
  virtual std::string settings_json() const { return "null"; }
  // Bond kinds the drafts' bonds refer to.
  virtual std::vector<BondKind> bond_kinds() const { return {}; }

  const std::vector<BodyTemplate>& templates() const { return templates_; }

 protected:
  std::uint32_t add_template(BodyTemplate t);

 private:
  std::vector<BodyTemplate> templates_;
};

// The paper's particle: one unbreakable rigid clump, bubble-packed from a stone's surface mesh
// and scaled to a sieve size drawn from the grading; the shape is drawn evenly from the library.
struct ClumpFactoryParams {
  std::vector<geometry::TriMesh> shapes;  // closed surface meshes, any size and frame
  std::vector<std::string> shape_names;
  geometry::BubblePackParams bubble_pack = geometry::BubblePackParams::paper();
  std::vector<geometry::SievePoint> grading;  // percent passing by mass
  double size_scale = 1.0;                    // multiplies every drawn sieve size
  double density_kg_per_m3 = 2960.0;
};

class ClumpFactory : public ParticleFactory {
 public:
  // Bubble-packs each shape once (the slow part) at its own size; draws only rescale.
  explicit ClumpFactory(ClumpFactoryParams params);

  std::string model() const override { return "clump"; }
  ParticleDraft draw(Rng& rng) override;
  double mean_particle_volume_m3() const override;
  std::vector<std::string> shape_names() const override { return params_.shape_names; }

  const std::vector<geometry::ClumpTemplate>& base_templates() const { return base_; }

 private:
  ClumpFactoryParams params_;
  geometry::Grading grading_;
  std::vector<geometry::ClumpTemplate> base_;
};

}  // namespace boxdem::scenario
