// The world: rigid bodies made of spherical pebbles, walls, materials and the contact table, the
// contact store with its history, and one explicit time step. Bodies and pebbles are stored as
// structures of arrays; forces are computed per contact into contact arrays and then gathered per
// pebble and per body in a fixed order, so a run gives bit-identical results on any thread count.
#pragma once
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "solver/contact/broad_phase.hpp"
#include "solver/core/partition.hpp"
#include "solver/core/types.hpp"
#include "solver/laws/batch_isa.hpp"
#include "solver/laws/bond_batch.hpp"
#include "solver/laws/contact_bond.hpp"
#include "solver/laws/parallel_bond.hpp"
#include "solver/model/material.hpp"

namespace boxdem {

// Per-body flags.
enum BodyFlags : std::uint8_t {
  kFixX = 1,  // translation along x prescribed (velocity kept as set)
  kFixY = 2,
  kFixZ = 4,
  kFixRotation = 8,  // no rotation at all
  kNoGravity = 16,
  kFixTranslation = kFixX | kFixY | kFixZ,
};

struct Bodies {
  std::vector<Vec3> x;               // centre of mass
  std::vector<Vec3> v;               // velocity (at the half step)
  std::vector<Quat> q;               // orientation, principal body frame -> world
  std::vector<Vec3> L;               // angular momentum, world frame (at the half step)
  std::vector<Vec3> omega;           // angular velocity, world frame (at the half step)
  std::vector<double> mass;          // inertial mass
  std::vector<Vec3> inertia;         // principal moments, body frame
  std::vector<double> gravity_mass;  // what gravity pulls on: the created mass, which
                                     // set_inertial_mass leaves (set_gravity_mass sets it)
  std::vector<Vec3> force;           // contact + bond force of the current step
  std::vector<Vec3> torque;
  std::vector<std::uint8_t> flags;
  std::vector<std::int32_t> group;  // user tag (e.g. ballast, pad)
  std::vector<std::uint32_t>
      pebble_begin;  // pebbles of body b: [pebble_begin[b], pebble_begin[b+1])
  std::size_t size() const { return x.size(); }
};

struct Pebbles {
  std::vector<std::uint32_t> body;
  std::vector<Vec3> offset;  // centre in the body's principal frame, relative to its centre of mass
  std::vector<double> radius;
  std::vector<std::uint16_t> material;
  std::vector<Vec3> x;  // world centre, refreshed every step
  std::size_t size() const { return body.size(); }
};

// One planar piece of a wall, in the wall's frame (translated by the wall's position).
struct Facet {
  enum class Kind : std::uint8_t { kPlane, kRect };
  Kind kind = Kind::kPlane;
  Vec3 origin = Vec3::Zero();   // a point on the plane; the centre for a rectangle
  Vec3 normal = Vec3::UnitZ();  // unit, pointing to the side where pebbles live
  Vec3 u = Vec3::UnitX();       // rectangle in-plane unit axes (u x v = normal)
  Vec3 v = Vec3::UnitY();
  double half_u = 0.0, half_v = 0.0;
};

// A wall is a rigid, kinematically driven object made of facets (a sleeper is one wall of four
// rectangles). A pebble has at most one contact with a wall, at the closest point over its facets,
// so a pebble at the sleeper's edge is not pushed twice.
struct Wall {
  std::string name;
  std::vector<Facet> facets;
  Vec3 position = Vec3::Zero();  // translation of the wall frame; moment reference point
  Vec3 velocity = Vec3::Zero();
  std::uint16_t material = 0;
  Vec3 force = Vec3::Zero();   // force exerted ON the wall by pebbles, last step
  Vec3 moment = Vec3::Zero();  // moment about `position` exerted on the wall, last step
  int contacts = 0;            // active contacts, last step
};

// An infinite plane through (0, 0, z) facing `normal` (a platen, a sleeper face).
inline Wall plane_wall(std::string name, double z, const Vec3& normal, std::uint16_t material) {
  Wall w;
  w.name = std::move(name);
  Facet f;
  f.kind = Facet::Kind::kPlane;
  f.origin = Vec3::Zero();
  f.normal = normal;
  w.facets.push_back(f);
  w.position = Vec3(0, 0, z);
  w.material = material;
  return w;
}

struct ClosestPoint {
  double distance = 0.0;  // >= 0 for rectangles edges; signed for planes and rectangle faces
  Vec3 point = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();  // from the wall to the pebble
  bool valid = false;
};

// Closest point of a facet (in world coordinates, wall translated by `offset`) to `x`; pure.
ClosestPoint closest_point(const Facet& f, const Vec3& offset, const Vec3& x, double radius);

struct Energies {
  double kinetic = 0.0;        // translational + rotational
  double gravitational = 0.0;  // -sum m g.x, relative to x = 0
  double elastic = 0.0;        // stored in contacts (normal + shear)
  double friction = 0.0;       // dissipated by Coulomb slip, cumulative
  double damping = 0.0;        // dissipated by local damping, cumulative
  double wall_work = 0.0;      // work done on the pebbles by moving walls, cumulative
  double bond_elastic = 0.0;   // stored in bonds
  double bond_break = 0.0;     // elastic energy lost with broken bonds, cumulative
  double total() const { return kinetic + gravitational + elastic + bond_elastic - wall_work; }
  // kinetic + gravitational + elastic + dissipated stays constant when wall work is counted:
  double balance() const {
    return kinetic + gravitational + elastic + bond_elastic + friction + damping + bond_break -
           wall_work;
  }
};

struct TimeStepSettings {
  bool automatic = true;
  double fixed_s = 1e-6;  // used when !automatic
  // dt = safety / omega_max over the bodies, with omega_max^2 the larger of the translational
  // (K_b / m_b) and rotational (eigenvalue) bounds. The two are applied separately and a spring
  // shared by two bodies couples them, so the true frequency may reach 2 omega_max: safety <= 1
  // keeps omega dt <= 2, central differences' limit (the spec schema enforces it).
  double safety = 0.5;
  double max_s = 1e-4;   // ceiling
  int every_steps = 50;  // re-estimation interval
  // Impacts: dt <= t_hertz(v_max) / impact_steps, with t_hertz the Hertz contact duration of the
  // lightest body hitting at the largest current speed (10 steps per collision keeps central
  // differences well inside their stability limit; raise it for collision-accurate studies).
  double impact_steps = 10.0;
};

// Which bound set the current dt, so a run can say what its step count is paying for.
enum class StepLimit : std::uint8_t {
  kFixed,        // settings().dt.automatic is off
  kCeiling,      // settings().dt.max_s
  kTranslation,  // a body's mass against its summed contact and bond stiffness
  kRotation,     // a body's inertia against its rotational stiffness (largest eigenvalue)
  kImpact,       // the Hertz or linear collision duration at the largest current speed
};
inline constexpr std::size_t kStepLimitCount = 5;
const char* step_limit_name(StepLimit limit);

struct WorldSettings {
  Vec3 gravity = Vec3(0, 0, -9.81);
  double damping = 0.0;  // local non-viscous damping coefficient alpha
  double skin = -1.0;    // neighbour-list skin [m]; < 0: 0.25 * smallest pebble radius
  TimeStepSettings dt;
  bool track_energy = false;
  // The pad's pairs (unbreakable contact + parallel bond) through the batched kernel
  // (laws/bond_batch.hpp); off, every bond takes the one-bond path. Same numbers to rounding.
  bool batch_pad_bonds = true;
};

// A contact between two pebbles of different bodies, or between a pebble and a wall, as of the
// last step. For pebble-wall contacts `b` is the wall index.
struct ContactView {
  std::uint32_t a = 0, b = 0;
  bool wall = false;
  Vec3 point = Vec3::Zero();
  Vec3 normal = Vec3::Zero();  // from a to b (for walls: from the pebble into the wall)
  Vec3 force_on_a = Vec3::Zero();
  double normal_force = 0.0;  // also the history of hz_mode 1
  double overlap = 0.0;
  Vec3 shear_history = Vec3::Zero();  // stored shear force on a, which the next step updates
};

// A kind of bond: a contact bond (PFC linearcbond: it owns the pair's whole interaction while
// intact) and/or a parallel bond (Potyondy & Cundall, acting beside the pair's contact law).
struct BondKind {
  bool contact_bond = false;
  laws::ContactBondParams cb;
  bool parallel_bond = false;
  laws::ParallelBondParams pb;
};

struct BondUtilisation {
  std::size_t breakable = 0;   // parallel bonds with a finite strength (intact or not)
  double max = 0.0;            // largest max(sigma / tensile, tau / shear) over them
  std::uint32_t max_bond = 0;  // the bond that reached it (valid when max > 0)
  std::size_t over_half = 0;   // bonds whose peak reached half their strength
};

// A bond failure, recorded once per bond part.
struct BondEvent {
  double time_s = 0.0;
  std::uint32_t bond = 0;
  std::uint32_t a = 0, b = 0;  // pebbles (b is a wall index when `wall`)
  bool wall = false;
  Vec3 position = Vec3::Zero();
  enum class Part : std::uint8_t { kContactBond = 1, kParallelBond = 2 } part = Part::kParallelBond;
  laws::BondFailure mode = laws::BondFailure::kNone;
  double sigma_Pa = 0.0, tau_Pa = 0.0;                // parallel bond stresses at failure
  double tensile_force_N = 0.0, shear_force_N = 0.0;  // contact bond loads at failure
};

class World {
 public:
  World() = default;

  // ---- construction -------------------------------------------------------------------------
  int add_material(const Material& m);  // returns its id; resets the table row to Hertz defaults
  std::vector<Material>& materials() { return materials_; }
  const std::vector<Material>& materials() const { return materials_; }
  ContactTable& contact_table() { return table_; }
  const ContactTable& contact_table() const { return table_; }

  // A rigid body of pebbles. `offsets` are pebble centres in the principal frame relative to the
  // centre of mass; `principal_inertia` in the same frame; `orientation` maps that frame to world.
  std::uint32_t add_body(const Vec3& x, const Quat& orientation, double mass,
                         const Vec3& principal_inertia, const std::vector<Vec3>& offsets,
                         const std::vector<double>& radii, std::uint16_t material,
                         std::int32_t group = 0, std::uint8_t flags = 0);
  // A single sphere with mass and inertia from its material's density.
  std::uint32_t add_sphere(const Vec3& x, double radius, std::uint16_t material,
                           std::int32_t group = 0, std::uint8_t flags = 0);
  std::uint32_t add_wall(const Wall& w);
  // Removes the bodies for which `remove(b)` is true, keeping the others' contacts and history.
  // Returns the number removed.
  std::size_t remove_bodies(const std::function<bool(std::uint32_t)>& remove);

  // ---- bonds ------------------------------------------------------------------------------
  int add_bond_kind(const BondKind& k);
  const std::vector<BondKind>& bond_kinds() const { return bond_kinds_; }
  // Bonds two pebbles of different bodies (or a pebble to a wall) in their current position; the
  // bond's reference normal is the current one and it starts unloaded.
  std::uint32_t add_bond(std::uint32_t pebble_a, std::uint32_t pebble_b, int kind);
  std::uint32_t add_wall_bond(std::uint32_t pebble, std::uint32_t wall, int kind);
  std::size_t bonds() const { return bonds_.size(); }
  std::size_t intact_bonds() const;
  const std::vector<BondEvent>& bond_events() const { return bond_events_; }
  // How close the breakable parallel bonds came to breaking since the last reset: a bed with no
  // breaks says nothing else about its bonds' strength, and the rim stress is what a user sizes
  // an asperity by (laws/parallel_bond.hpp).
  BondUtilisation bond_utilisation() const;
  void reset_bond_utilisation();
  // Parallel- and contact-bond state of bond i as of now, the batched lanes' included (for
  // measurements and tests).
  laws::ParallelBondState parallel_bond_state(std::uint32_t i) const;
  laws::ContactBondState contact_bond_state(std::uint32_t i) const;
  bool bond_intact(std::uint32_t i) const;
  // Bond endpoints: pebbles a and b, or pebble a and wall b.
  std::uint32_t bond_a(std::uint32_t i) const { return bonds_.a[i]; }
  std::uint32_t bond_b(std::uint32_t i) const { return bonds_.b[i]; }
  bool bond_to_wall(std::uint32_t i) const { return bonds_.to_wall[i] != 0; }
  // Force on side a of bond i in the last step (both parts together).
  // Zero before the first step has computed it.
  Vec3 bond_force(std::uint32_t i) const {
    return i < bonds_.force.size() ? bonds_.force[i] : Vec3::Zero();
  }

  // ---- state ---------------------------------------------------------------------------------
  Bodies& bodies() { return bodies_; }
  const Bodies& bodies() const { return bodies_; }
  const Pebbles& pebbles() const { return pebbles_; }
  // A pebble's radius or body must not be changed here once bonds are batched: the pad's lanes
  // copy both when they load (World::load_bond_lanes), not every step.
  Pebbles& pebbles() { return pebbles_; }
  std::vector<Wall>& walls() { return walls_; }
  const std::vector<Wall>& walls() const { return walls_; }
  WorldSettings& settings() { return settings_; }
  const WorldSettings& settings() const { return settings_; }

  double time() const { return time_; }
  std::uint64_t steps() const { return steps_; }
  double dt() const { return dt_; }
  const Energies& energies() const { return energies_; }
  // Energies with kinetic, gravitational and elastic evaluated now (cumulative terms as tracked).
  Energies current_energies() const;
  std::uint64_t neighbour_rebuilds() const { return rebuilds_; }
  double max_speed() const { return max_speed_; }
  // The bound that set dt at its last estimate, and steps taken under each bound since the start
  // (indexed by StepLimit).
  StepLimit step_limit() const { return step_limit_; }
  const std::array<std::uint64_t, kStepLimitCount>& steps_by_limit() const {
    return steps_by_limit_;
  }

  // ---- stepping ------------------------------------------------------------------------------
  // Advances one time step.
  void step();
  void run_steps(std::uint64_t n) {
    for (std::uint64_t i = 0; i < n; ++i) step();
  }
  // Sets dt from the current state (contacts, speeds) without stepping; called by step() every
  // settings().dt.every_steps steps.
  void estimate_time_step();
  // Forces a rebuild of the neighbour lists at the next step (e.g. after moving bodies by hand).
  void invalidate_neighbours() { need_rebuild_ = true; }
  // The instruction set of the batched kernels (laws/batch_isa.hpp): the widest this CPU has
  // unless a test picks another to show that every build gives the same trajectory. A property
  // of the machine, not of the state: checkpoints do not carry it. Throws std::invalid_argument
  // for a set this CPU lacks.
  void set_batch_isa(laws::BatchIsa isa);
  laws::BatchIsa batch_isa() const { return batch_isa_; }

  // ---- checkpoints (world_state.cpp) -------------------------------------------------------
  // The complete state as bytes: materials, contact table, settings, bodies, pebbles, walls,
  // contacts with their history and order, neighbour-list reference positions, bonds and their
  // events, time, step count, time step and energies. Loading it into a fresh World and stepping
  // gives bit-identical results to never having stopped.
  std::string save_state() const;
  void load_state(const std::string& bytes);

  // ---- inspection ----------------------------------------------------------------------------
  // Active contacts of the last step, pebble-pebble first then pebble-wall, in a fixed order.
  std::vector<ContactView> contacts() const;
  std::size_t active_contacts() const;
  // Sum of the masses gravity pulls on (gravity_mass).
  double total_mass(std::int32_t group = -1) const;
  // Gives body b a new inertial mass and principal moments, keeping its weight (gravity_mass),
  // velocity and angular velocity: density scaling of bodies whose own stiff springs would
  // otherwise set the step. Throws on a non-positive mass or moment.
  void set_inertial_mass(std::uint32_t b, double mass, const Vec3& principal_inertia);
  // The mass gravity pulls on (positive).
  void set_gravity_mass(std::uint32_t b, double mass);
  // Ratio of mean |unbalanced force| to mean |contact force| over bodies of `group` (-1: all):
  // PFC's equilibrium measure.
  double mean_force_ratio(std::int32_t group = -1) const;
  // Body-frame -> world rotation matrix of body b.
  Mat3 rotation(std::uint32_t b) const { return bodies_.q[b].toRotationMatrix(); }

 private:
  void update_pebble_positions();
  // Pebble positions from the bodies, and whether the neighbour lists are stale, in one pass.
  bool refresh_positions_and_check();
  Vec3 pebble_position(std::uint32_t p) const;
  void rebuild_neighbours();
  // Orphaned work-sharing loops: called inside one parallel region (or serially).
  void compute_pebble_contacts();
  void compute_wall_contacts();
  // with_stiffness: also store each bond's stiffnesses and contact point for the time-step
  // estimate's gather (gather_body<true>); other steps need the point of wall bonds only.
  void compute_bonds(bool with_stiffness);
  bool batchable_bond(std::size_t i) const;
  void rebuild_bond_batches();
  void load_bond_lanes();
  void flush_bond_lanes();
  // The lanes' state words written over the batched bonds' entries of cb and pb.
  void overlay_bond_lanes(std::vector<laws::ContactBondState>& cb,
                          std::vector<laws::ParallelBondState>& pb) const;
  // Bond i's states as of now, the lanes' included.
  void bond_state(std::uint32_t i, laws::ContactBondState& cb, laws::ParallelBondState& pb) const;
  // Every bond's contact- and parallel-bond state as of now, the lanes' included.
  void current_bond_states(std::vector<laws::ContactBondState>& cb,
                           std::vector<laws::ParallelBondState>& pb) const;
  template <class OneBond>
  void compute_bond_batch(std::size_t batch, bool with_stiffness, const OneBond& one_bond);
  void rebuild_bond_index();
  void collect_wall_bonds();  // derived, not checkpointed: also called on loading
  template <bool kStiffness>
  std::uint32_t gather_body(std::size_t b);  // returns the touching contacts it summed
  double max_wall_speed() const;
  void gather_forces();
  void sum_wall_forces();
  // Central-difference update of every body; with `gather`, each body first gathers its forces
  // (one pass over the bodies instead of two when the time step is not re-estimated in between).
  void integrate(bool gather = false);
  void refresh_omega(std::uint32_t b);

  std::vector<Material> materials_;
  ContactTable table_;
  Bodies bodies_;
  Pebbles pebbles_;
  std::vector<Wall> walls_;
  WorldSettings settings_;

  // Contact store: pebble-pebble candidate pairs (a < b, sorted) with history and per-step output.
  struct PairStore {
    std::vector<std::uint32_t> a, b;
    std::vector<Vec3> shear;        // history: stored shear force on a
    std::vector<double> fn;         // normal force (also history for hz_mode 1)
    std::vector<Vec3> force;        // total force on a
    std::vector<Vec3> point;        // contact point
    std::vector<double> stiffness;  // k_n + k_s, for the time step
    std::vector<double> overlap;
    std::vector<double> slip;  // slip energy of this step
    // 0: not touching; shear, fn, stiffness and slip are then zero (the pair loop relies on it
    // and skips rewriting them) and force, point and overlap are stale, read by nobody. Merges
    // and remaps carry it with the history.
    std::vector<std::uint8_t> active;
    void resize(std::size_t n);
    std::size_t size() const { return a.size(); }
  };
  // Pebble-wall candidate pairs (sorted by pebble, then wall).
  struct WallStore {
    std::vector<std::uint32_t> pebble, wall;
    std::vector<Vec3> shear;
    std::vector<double> fn;
    std::vector<Vec3> force;  // on the pebble
    std::vector<Vec3> point;
    std::vector<Vec3> normal;  // from wall to pebble
    std::vector<double> stiffness;
    std::vector<double> overlap;
    std::vector<double> slip;
    std::vector<std::uint8_t> active;
    void resize(std::size_t n);
    std::size_t size() const { return pebble.size(); }
  };
  PairStore pairs_;
  WallStore wall_pairs_;

  struct BondStore {
    std::vector<std::uint32_t> a, b;
    std::vector<std::uint8_t> to_wall;
    std::vector<std::uint16_t> kind;
    std::vector<std::uint16_t> facet;  // wall bonds: the facet the pebble is bonded to
    std::vector<laws::ContactBondState> cb;
    std::vector<laws::ParallelBondState> pb;
    std::vector<laws::ParallelBondSection> section;
    // Per-step output.
    std::vector<Vec3> force, torque_a, torque_b, point;
    // stiffness: normal plus shear springs, for the translational bound; shear_stiffness: the
    // shear part of it, so that the rotational bound can put each on its own direction.
    std::vector<double> stiffness, shear_stiffness, rot_stiffness, energy;
    // This step's failures: bit 0 contact bond, bit 1 parallel bond. A slot of `pending` or
    // `pending_pb` holds an event only in a step whose bit for it is set.
    std::vector<std::uint8_t> failed;
    std::vector<BondEvent> pending;
    std::vector<BondEvent> pending_pb;
    // Largest rim-stress utilisation of each breakable parallel bond since the last reset:
    // max(sigma / tensile strength, tau / shear strength), 1 or more in its breaking step.
    std::vector<double> peak_utilisation;
    std::size_t size() const { return a.size(); }
  };
  BondStore bonds_;
  std::vector<BondKind> bond_kinds_;
  std::vector<BondEvent> bond_events_;
  bool bond_index_dirty_ = true;
  // Derived from the bonds, not checkpointed: the pad's pairs for the batched kernel, the rest.
  bool bond_batches_dirty_ = true;
  std::vector<std::uint32_t> batch_bonds_, single_bonds_;
  // The batched bonds in lanes (laws::PadBondLanes, one per kBondBatch of batch_bonds_), with
  // each lane's pebbles and bodies in batch order. While live, the lanes hold those bonds' state
  // and bonds_.cb / bonds_.pb lag behind: flush_bond_lanes writes them back before anything
  // else reads or replaces them (a rebuild of the batches, removing bodies, the one-bond mode).
  std::vector<laws::PadBondLanes> bond_lanes_;
  std::vector<std::uint32_t> lane_pa_, lane_pb_, lane_ba_, lane_bb_;
  std::vector<std::int32_t> bond_lane_slot_;  // index into batch_bonds_, or -1
  bool bond_lanes_live_ = false;
  std::vector<std::uint32_t> wall_bonds_;        // bonds to a wall, in bond order
  std::vector<std::uint32_t> bond_entry_begin_;  // CSR per pebble: entry = 2 * bond + side
  std::vector<std::uint32_t> bond_entries_;
  // CSR of contact entries per pebble: entry = 2 * pair index + side (0: a, 1: b).
  std::vector<std::uint32_t> pebble_entry_begin_;
  std::vector<std::uint32_t> pebble_entries_;
  std::vector<std::uint32_t> pebble_wall_begin_;  // wall pairs of pebble p: contiguous range

  // Per-pebble gathered force, torque about the pebble centre, and contact stiffness.
  std::vector<Vec3> pebble_force_, pebble_torque_;
  std::vector<double> pebble_stiffness_;
  std::vector<double> pebble_rot_extra_;  // rotational stiffness of bonds (bending, twisting)
  std::vector<double> body_stiffness_;    // summed isotropic spring bound per body, last estimate
  std::vector<double> body_rot_omega2_;   // bound on the squared rotation frequency, last estimate

  // Derived, not checkpointed: how the body, contact and bond loops are split over the threads
  // (solver/core/partition.hpp). Modelled costs per block of bodies: a fixed part from its
  // pebbles and listed contacts and bonds (refreshed when those lists are rebuilt) for the
  // gather and integration, its pebbles for their placement, and the touching contacts its
  // gather met at the last step; per block of pairs, those touching at the last step. The
  // splits learn from each block's measured time what the models miss. They decide only which
  // thread computes what.
  std::vector<double> body_block_fixed_, body_block_place_;
  std::vector<std::uint32_t> body_block_touching_;
  std::vector<std::uint32_t> pair_block_touching_;
  AdaptiveSplit place_split_, body_split_, pair_split_, bond_split_;
  bool body_cost_dirty_ = true;
  // Derived with the costs: each body's pebbles that list a pair, a wall pair or a bond, in
  // pebble order (CSR per body). The gather visits only these; a clump's other pebbles (most of
  // its 41) carry no force, and looping over them was most of a clump's gather.
  std::vector<std::uint32_t> body_listed_begin_, listed_pebbles_;
  void update_body_fixed_costs();
  void begin_body_passes();
  void begin_pair_pass();

  contact::BroadPhase broad_phase_;
  std::vector<std::uint64_t> excluded_pairs_;  // pairs whose interaction a bond owns (sorted keys)
  std::vector<Vec3> pebble_ref_x_;             // positions at the last rebuild
  std::vector<Vec3> wall_ref_x_;
  double skin_ = 0.0;
  bool need_rebuild_ = true;
  std::uint64_t rebuilds_ = 0;

  double time_ = 0.0;
  std::uint64_t steps_ = 0;
  double dt_ = 0.0;
  double max_speed_ = 0.0;
  StepLimit step_limit_ = StepLimit::kCeiling;
  double estimate_wall_speed_ = 0.0;  // fastest wall at the last estimate
  std::array<std::uint64_t, kStepLimitCount> steps_by_limit_{};
  Energies energies_;
  laws::BatchIsa batch_isa_ = laws::best_batch_isa();
};

}  // namespace boxdem
