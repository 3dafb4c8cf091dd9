// The ballast-pad contact study (see pad_study.hpp).
//
// The indentation runs without the engine's impact limit on the time step (impact_steps = 0):
// that limit pairs the lightest body in the World (a pad sphere) with the stiffest Hertz pair in
// the contact table (ballast-ballast, which is always there) whatever law joins ballast and pad,
// so it would hide the very effect measured here; the limit it would impose is reported beside
// the springs' own limit, which the study compares.
#include "solver/scenario/pad_study.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "solver/core/error.hpp"
#include "solver/geometry/bubble_pack.hpp"
#include "solver/geometry/shapes.hpp"

namespace boxdem::scenario {

namespace {

Wall platen(double z, std::uint16_t material) {
  Wall w;
  w.name = "sleeper";
  Facet f;
  f.kind = Facet::Kind::kPlane;
  f.normal = -Vec3::UnitZ();
  w.facets.push_back(f);
  w.position = Vec3(0, 0, z);
  w.material = material;
  return w;
}

// The engine's impact limit (World::estimate_time_step) for a body of mass m_min and pebble
// radius r_min hitting at `speed` against the stiffest Hertz pair e_max, with its default 10
// steps per collision.
double impact_limit_dt(double m_min, double r_min, double e_max, double speed) {
  const double m_eff = 0.5 * m_min, r_eff = 0.5 * r_min;
  return 2.87 * std::pow(m_eff * m_eff / (r_eff * e_max * e_max * speed), 0.2) / 10.0;
}

double depth_at(const IndentationResult& r, double force) {
  for (std::size_t i = 1; i < r.force_N.size(); ++i) {
    if (r.force_N[i] >= force) {
      const double f0 = r.force_N[i - 1], f1 = r.force_N[i];
      const double s = f1 > f0 ? (force - f0) / (f1 - f0) : 1.0;
      return r.indentation_m[i - 1] + s * (r.indentation_m[i] - r.indentation_m[i - 1]);
    }
  }
  return std::numeric_limits<double>::quiet_NaN();
}

// A patch of pad bonded under a fixed rigid platen (the sleeper) and one bubble-packed ballast
// stone lying on its flat side (principal frame: z is the short axis) under the patch's centre,
// its highest point 0.2 mm below the pad; no gravity, the pad's local damping. Shared by the
// indentation and the impact.
struct StoneUnderPad {
  World world;
  std::uint32_t sleeper = 0, body = 0, first_pebble = 0, end_pebble = 0;
  PadInfo pad;
  Vec3 start = Vec3::Zero();
};

StoneUnderPad stone_under_pad(const StoneUnderPadSpec& spec, std::uint8_t body_flags) {
  validate_pad_spec(spec.pad);
  if (!(spec.timestep_safety > 0.0 && spec.timestep_safety <= 1.0))
    throw SpecError("/timestep_safety", "must be in (0, 1]");
  const auto mesh = geometry::library_shape(spec.stone);
  if (!mesh) throw SpecError("/stone", "unknown library shape '" + spec.stone + "'");
  geometry::BubblePackParams bp = geometry::BubblePackParams::paper();
  bp.max_pebbles = spec.pebbles;
  const geometry::ClumpTemplate clump =
      geometry::scaled_to_sieve_size(geometry::bubble_pack(*mesh, bp), spec.sieve_size_m);

  StoneUnderPad rig;
  World& w = rig.world;
  w.settings().gravity = Vec3::Zero();
  w.settings().damping = spec.pad.local_damping;
  // The contact stiffens from nothing to the peak force within a few dozen steps, faster than the
  // usual re-estimate interval: the step must follow it step by step.
  w.settings().dt.every_steps = 1;
  w.settings().dt.safety = spec.timestep_safety;
  Material ballast;
  ballast.name = "ballast";
  ballast.density_kg_per_m3 = spec.density_kg_per_m3;
  ballast.elastic = {spec.shear_modulus_Pa, spec.poisson, false};
  ballast.friction = spec.friction;
  const auto ballast_mat = static_cast<std::uint16_t>(w.add_material(ballast));
  Material wall = ballast;
  wall.name = "sleeper";
  const auto wall_mat = static_cast<std::uint16_t>(w.add_material(wall));

  const double top_face = 0.1;
  const PadLattice lattice =
      patch_pad_lattice(spec.patch_columns, spec.patch_rows, top_face, spec.pad);
  rig.sleeper = w.add_wall(platen(top_face, wall_mat));
  rig.pad = attach_pad(w, lattice, spec.pad, rig.sleeper, std::nullopt);

  std::vector<Vec3> offsets;
  std::vector<double> radii;
  Quat q = Quat::Identity();
  if (spec.facing == StoneUnderPadSpec::Facing::kCorner) {
    Vec3 tip = Vec3::UnitZ();
    double reach = 0.0;
    for (const auto& p : clump.pebbles) {
      if (p.centre_m.norm() + p.radius_m > reach) {
        reach = p.centre_m.norm() + p.radius_m;
        tip = p.centre_m;
      }
    }
    q = Quat::FromTwoVectors(tip, Vec3::UnitZ());
  }
  double top = -std::numeric_limits<double>::max();
  for (const auto& p : clump.pebbles) {
    offsets.push_back(p.centre_m);
    radii.push_back(p.radius_m);
    top = std::max(top, (q * p.centre_m).z() + p.radius_m);
  }
  const double pad_bottom_z = top_face - lattice.thickness_m;
  rig.start = Vec3(0.5 * (lattice.x0_m + lattice.x1_m), 0.5 * (lattice.y0_m + lattice.y1_m),
                   pad_bottom_z - 2e-4 - top);
  rig.body = w.add_body(rig.start, q, clump.volume_m3 * spec.density_kg_per_m3,
                        clump.principal_moments_m5 * spec.density_kg_per_m3, offsets, radii,
                        ballast_mat, 0, body_flags);
  rig.first_pebble = w.bodies().pebble_begin[rig.body];
  rig.end_pebble = w.bodies().pebble_begin[rig.body + 1];
  return rig;
}

}  // namespace

IndentationResult indent_pad(const IndentationSpec& spec) {
  const auto t_start = std::chrono::steady_clock::now();
  StoneUnderPad rig = stone_under_pad(spec, kFixTranslation | kFixRotation | kNoGravity);
  World& w = rig.world;
  w.settings().dt.impact_steps = 0.0;
  const std::uint32_t body = rig.body, sleeper = rig.sleeper;
  const PadInfo& pad = rig.pad;
  const Vec3 centre = rig.start;
  const double pad_thickness = rig.pad.lattice.thickness_m;
  w.bodies().v[body] = Vec3(0, 0, spec.speed_m_per_s);
  const std::uint32_t p0 = rig.first_pebble, p1 = rig.end_pebble;
  const double r_pad = spec.pad.sphere_radius_m;
  std::vector<Vec3> pad_start(pad.sphere_count);
  for (std::uint32_t i = 0; i < pad.sphere_count; ++i)
    pad_start[i] = w.bodies().x[pad.first_body + i];

  IndentationResult out;
  out.law = spec.pad.ballast_contact;
  {
    double m_min = std::numeric_limits<double>::max(), r_min = m_min;
    for (double m : w.bodies().mass) m_min = std::min(m_min, m);
    for (double r : w.pebbles().radius) r_min = std::min(r_min, r);
    const laws::ElasticMaterial stone = {spec.shear_modulus_Pa, spec.poisson, false};
    const laws::HertzParams hp = laws::hertz_params(stone, stone, 0.5);
    out.impact_limit_dt_s = impact_limit_dt(m_min, r_min, hp.e_star_Pa, spec.speed_m_per_s);
  }
  // Expected depth, for the sample spacing and a cap: a few pad thicknesses is plenty (beyond
  // that the clump is pressing the sleeper through the pad).
  const double du = pad_thickness / std::max(spec.curve_points / 4, 1);
  const double max_travel = 4.0 * pad_thickness + 2e-4;
  double contact_z = std::numeric_limits<double>::quiet_NaN();
  double next = 0.0;
  double dt_sum = 0.0;
  out.dt_min_s = std::numeric_limits<double>::max();

  auto sample = [&](double depth) {
    const bool had_reached = out.reached_sleeper;
    int contacts = 0;
    double overlap = 0.0, pad_overlap = 0.0;
    for (const ContactView& c : w.contacts()) {
      if (c.wall) {
        if (c.a >= p0 && c.a < p1 && c.b == sleeper) out.reached_sleeper = true;
        continue;
      }
      const bool a_clump = c.a >= p0 && c.a < p1, b_clump = c.b >= p0 && c.b < p1;
      if (a_clump != b_clump) {
        ++contacts;
        overlap = std::max(overlap, c.overlap / r_pad);
      } else if (!a_clump) {
        pad_overlap = std::max(pad_overlap, c.overlap / r_pad);
      }
    }
    double extension = 0.0, shift = 0.0;
    for (std::uint32_t i = pad.first_bond; i < pad.first_bond + pad.pad_bonds; ++i) {
      const std::uint32_t a = w.bond_a(i), b = w.bond_b(i);
      const double gap = ((w.pebbles().x[b] - w.pebbles().x[a]).norm() - 2.0 * r_pad) / r_pad;
      pad_overlap = std::max(pad_overlap, -gap);
      extension = std::max(extension, gap);
    }
    std::vector<double> lift(static_cast<std::size_t>(spec.pad.layers), 0.0);
    for (std::uint32_t i = 0; i < pad.sphere_count; ++i) {
      const Vec3 d = w.bodies().x[pad.first_body + i] - pad_start[i];
      shift = std::max(shift, std::hypot(d.x(), d.y()) / r_pad);
      double& l = lift[pad.layer[i]];
      l = std::max(l, d.z() / r_pad);
    }
    out.layer_lift_ratio.push_back(lift);
    out.pad_overlap_ratio.push_back(pad_overlap);
    out.pad_extension_ratio.push_back(extension);
    out.pad_lateral_shift_ratio.push_back(shift);
    out.peak_pad_extension_ratio = std::max(out.peak_pad_extension_ratio, extension);
    out.peak_pad_lateral_shift_ratio = std::max(out.peak_pad_lateral_shift_ratio, shift);
    out.indentation_m.push_back(depth);
    out.force_N.push_back(-w.bodies().force[body].z());
    out.pad_contacts.push_back(contacts);
    out.ballast_overlap_ratio.push_back(overlap);
    out.peak_ballast_overlap_ratio = std::max(out.peak_ballast_overlap_ratio, overlap);
    out.peak_pad_overlap_ratio = std::max(out.peak_pad_overlap_ratio, pad_overlap);
    out.pad_contacts_at_peak = contacts;
    if (out.reached_sleeper && !had_reached) {
      out.force_at_sleeper_N = out.force_N.back();
      out.depth_at_sleeper_m = depth;
    }
  };

  while (true) {
    w.step();
    ++out.steps;
    dt_sum += w.dt();
    out.dt_min_s = std::min(out.dt_min_s, w.dt());
    const double z = w.bodies().x[body].z();
    const double force = -w.bodies().force[body].z();
    if (std::isnan(contact_z)) {
      if (force > 0.0) {
        contact_z = z;
        sample(0.0);
        next = du;
      } else if (z - centre.z() > max_travel) {
        break;  // never touched: nothing to indent
      }
      continue;
    }
    const double depth = z - contact_z;
    if (depth >= next || force >= spec.max_force_N) {
      sample(depth);
      next = depth + du;
      if (force >= spec.max_force_N) {
        out.reached_max_force = true;
        break;
      }
    }
    if (depth > max_travel) break;
  }
  out.dt_mean_s = out.steps ? dt_sum / static_cast<double>(out.steps) : 0.0;
  if (!out.indentation_m.empty()) out.depth_at_max_force_m = out.indentation_m.back();
  for (double f : {0.125, 0.25, 0.5, 1.0}) {
    out.depth_at_force_fraction_m.push_back(depth_at(out, f * spec.max_force_N));
  }
  out.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return out;
}

ImpactResult impact_pad(const ImpactSpec& spec) {
  const auto t_start = std::chrono::steady_clock::now();
  if (!(spec.speed_m_per_s > 0.0)) throw SpecError("/speed_m_per_s", "must be positive");
  if (!(spec.angle_deg >= 0.0 && spec.angle_deg < 90.0))
    throw SpecError("/angle_deg", "must be in [0, 90)");
  if (!(spec.duration_s > 0.0)) throw SpecError("/duration_s", "must be positive");
  // The engine's own step bounds, impact included, are kept: the scheme is judged by them.
  StoneUnderPad rig = stone_under_pad(spec, kNoGravity);
  World& w = rig.world;
  const std::uint32_t body = rig.body, sleeper = rig.sleeper;
  const double a = spec.angle_deg * kPi / 180.0;
  w.bodies().v[body] = spec.speed_m_per_s * Vec3(std::sin(a), 0.0, std::cos(a));
  const std::uint32_t p0 = rig.first_pebble, p1 = rig.end_pebble;
  const double r_pad = spec.pad.sphere_radius_m;

  ImpactResult out;
  out.dt_min_s = std::numeric_limits<double>::max();
  double dt_sum = 0.0;
  double contact_z = std::numeric_limits<double>::quiet_NaN();
  while (w.time() < spec.duration_s) {
    w.step();
    ++out.steps;
    dt_sum += w.dt();
    out.dt_min_s = std::min(out.dt_min_s, w.dt());
    out.peak_sleeper_force_N = std::max(out.peak_sleeper_force_N, w.walls()[sleeper].force.z());
    bool touching = false;
    for (const ContactView& c : w.contacts()) {
      if (c.wall) continue;
      const bool a_stone = c.a >= p0 && c.a < p1, b_stone = c.b >= p0 && c.b < p1;
      if (a_stone == b_stone || c.overlap <= 0.0) continue;
      touching = true;
      out.peak_ballast_overlap_ratio = std::max(out.peak_ballast_overlap_ratio, c.overlap / r_pad);
    }
    const double z = w.bodies().x[body].z();
    if (touching) {
      out.contact_time_s += w.dt();
      if (std::isnan(contact_z)) contact_z = z;
    }
    if (!std::isnan(contact_z))
      out.max_indentation_m = std::max(out.max_indentation_m, z - contact_z);
  }
  out.final_velocity_m_s = w.bodies().v[body];
  out.final_spin_rad_s = w.bodies().omega[body];
  out.dt_mean_s = out.steps ? dt_sum / static_cast<double>(out.steps) : 0.0;
  out.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return out;
}

std::vector<BallastContactStudyRow> ballast_contact_study(const BallastContactStudySpec& spec) {
  std::vector<BallastContactStudyRow> rows;
  const PadSpec base = resolve_pad_spec(spec.pad_test.pad, spec.pad_test);
  for (BallastPadContact law : spec.laws) {
    BallastContactStudyRow row;
    row.law = law;
    PadTestSpec t = spec.pad_test;
    t.pad = base;
    t.pad.ballast_contact = law;
    t.tension = false;
    t.bottom_platen = BottomPlaten::kBonded;
    row.bonded_modulus_N_per_mm3 =
        run_pad_test_mode(t, PadTestMode::kCompression).modulus_N_per_mm3;
    t.bottom_platen = BottomPlaten::kBallast;
    const PadTestCurve c = run_pad_test_mode(t, PadTestMode::kCompression);
    row.ballast_platen_modulus_N_per_mm3 = c.modulus_N_per_mm3;
    row.ballast_platen_r_squared = c.r_squared;
    row.ballast_platen_peak_overlap_ratio = c.peak_overlap_ratio_max;
    row.ballast_platen_dt_min_s = c.dt_min_s;
    IndentationSpec is = spec.indentation;
    is.pad = t.pad;
    row.indentation = indent_pad(is);
    rows.push_back(std::move(row));
  }
  return rows;
}

std::vector<BoxSmokeComparison> compare_ballast_contacts_in_box(
    const PadSpec& pad, const std::vector<BallastPadContact>& laws,
    const std::vector<std::uint64_t>& seeds, const BoxSmokeRunner& run) {
  if (!run) throw std::invalid_argument("compare_ballast_contacts_in_box: no runner");
  std::vector<BoxSmokeComparison> out;
  for (BallastPadContact law : laws) {
    BoxSmokeComparison c;
    c.law = law;
    c.seeds = seeds;
    PadSpec p = pad;
    p.ballast_contact = law;
    for (std::uint64_t seed : seeds) c.runs.push_back(run(p, seed));
    const double n = static_cast<double>(c.runs.size());
    if (n > 0) {
      for (const auto& r : c.runs) {
        c.mean_settlement_m += r.permanent_settlement_m / n;
        c.mean_stiffness_N_per_m += r.trackbed_stiffness_N_per_m / n;
        c.mean_dt_s += r.mean_dt_s / n;
      }
    }
    if (n > 1) {
      double ss = 0.0, sk = 0.0;
      for (const auto& r : c.runs) {
        ss += std::pow(r.permanent_settlement_m - c.mean_settlement_m, 2);
        sk += std::pow(r.trackbed_stiffness_N_per_m - c.mean_stiffness_N_per_m, 2);
      }
      c.sd_settlement_m = std::sqrt(ss / (n - 1));
      c.sd_stiffness_N_per_m = std::sqrt(sk / (n - 1));
    }
    out.push_back(std::move(c));
  }
  return out;
}

}  // namespace boxdem::scenario
