// Sample files: write and load prepared beds.
#include "solver/scenario/sample_file.hpp"

#include <stdexcept>

#include "solver/core/version.hpp"
#include "solver/io/atomic.hpp"
#include "solver/scenario/sample_settings.hpp"

namespace boxdem::scenario {

using nlohmann::json;

namespace {

constexpr const char* kFormat = "boxdem-sample";

json bond_kind_json(const BondKind& k) {
  return {{"contact_bond", k.contact_bond},
          {"cb_linear_kn_N_per_m", k.cb.linear.kn_N_per_m},
          {"cb_linear_ks_N_per_m", k.cb.linear.ks_N_per_m},
          {"cb_linear_friction", k.cb.linear.friction},
          {"cb_kn_N_per_m", k.cb.kn_N_per_m},
          {"cb_ks_N_per_m", k.cb.ks_N_per_m},
          {"cb_tensile_strength_N", k.cb.tensile_strength_N},
          {"cb_shear_strength_N", k.cb.shear_strength_N},
          {"parallel_bond", k.parallel_bond},
          {"pb_kn_Pa_per_m", k.pb.kn_Pa_per_m},
          {"pb_ks_Pa_per_m", k.pb.ks_Pa_per_m},
          {"pb_radius_multiplier", k.pb.radius_multiplier},
          {"pb_tensile_strength_Pa", k.pb.tensile_strength_Pa},
          {"pb_shear_strength_Pa", k.pb.shear_strength_Pa},
          {"pb_moment_contribution", k.pb.moment_contribution}};
}

BondKind bond_kind_from_json(const json& j) {
  BondKind k;
  k.contact_bond = j.at("contact_bond").get<bool>();
  k.cb.linear.kn_N_per_m = j.at("cb_linear_kn_N_per_m").get<double>();
  k.cb.linear.ks_N_per_m = j.at("cb_linear_ks_N_per_m").get<double>();
  k.cb.linear.friction = j.at("cb_linear_friction").get<double>();
  k.cb.kn_N_per_m = j.at("cb_kn_N_per_m").get<double>();
  k.cb.ks_N_per_m = j.at("cb_ks_N_per_m").get<double>();
  k.cb.tensile_strength_N = j.at("cb_tensile_strength_N").get<double>();
  k.cb.shear_strength_N = j.at("cb_shear_strength_N").get<double>();
  k.parallel_bond = j.at("parallel_bond").get<bool>();
  k.pb.kn_Pa_per_m = j.at("pb_kn_Pa_per_m").get<double>();
  k.pb.ks_Pa_per_m = j.at("pb_ks_Pa_per_m").get<double>();
  k.pb.radius_multiplier = j.at("pb_radius_multiplier").get<double>();
  k.pb.tensile_strength_Pa = j.at("pb_tensile_strength_Pa").get<double>();
  k.pb.shear_strength_Pa = j.at("pb_shear_strength_Pa").get<double>();
  k.pb.moment_contribution = j.at("pb_moment_contribution").get<double>();
  return k;
}

template <class T>
std::vector<std::int64_t> as_int64(const std::vector<T>& v) {
  return std::vector<std::int64_t>(v.begin(), v.end());
}

std::vector<Vec3> rows3(const io::Array<double>& a, const std::string& what) {
  if (a.rank() != 2 || a.cols() != 3) throw std::runtime_error("sample: " + what + " is not N x 3");
  std::vector<Vec3> out(a.rows());
  for (std::size_t i = 0; i < a.rows(); ++i) out[i] = Vec3(a(i, 0), a(i, 1), a(i, 2));
  return out;
}

}  // namespace

void write_bed(io::Group& g, const PreparedBed& bed, const BedSettings& settings) {
  const World& w = bed.world;
  g.set_attr("format", kFormat);
  g.set_attr("format_version", kSampleFormatVersion);
  g.set_attr("boxdem_version", version_string());
  g.set_attr("particle_model", bed.stats.particle_model);
  g.set_attr("particles_kept", bed.stats.particles_kept);
  g.set_attr("porosity", bed.stats.porosity);
  g.set_attr("coordination_number", bed.stats.coordination_number);
  g.write_string("settings", to_json(settings).dump(2));
  g.write("seed", std::vector<std::uint64_t>{settings.prepare.seed}, "1");
  g.write_string("statistics", to_json(bed.stats).dump(2));
  if (!bed.particle_settings.empty()) g.write_string("particle_settings", bed.particle_settings);

  // Materials: the bed's own two, in the World's order.
  {
    const auto& mats = w.materials();
    const std::uint16_t ids[2] = {bed.materials.ballast, bed.materials.wall};
    json names = json::array();
    std::vector<double> rho, G, nu, mu;
    for (auto id : ids) {
      const Material& m = mats.at(id);
      names.push_back(m.name);
      rho.push_back(m.density_kg_per_m3);
      G.push_back(m.elastic.shear_modulus_Pa);
      nu.push_back(m.elastic.poisson);
      mu.push_back(m.friction);
    }
    io::Group mg = g.create_group("materials");
    mg.write_string("names", names.dump());
    mg.write("density_kg_per_m3", rho, "kg/m^3");
    mg.write("shear_modulus_Pa", G, "Pa");
    mg.write("poisson_ratio", nu, "1");
    mg.write("friction", mu, "1");
    mg.write("local_damping", std::vector<double>{w.settings().damping}, "1");
  }

  // Templates.
  {
    std::vector<std::int64_t> begin{0};
    std::vector<Vec3> offsets, inertia;
    std::vector<double> radii, mass, volume, sieve;
    std::vector<std::int32_t> shape;
    for (const auto& t : bed.templates) {
      offsets.insert(offsets.end(), t.offsets_m.begin(), t.offsets_m.end());
      radii.insert(radii.end(), t.radii_m.begin(), t.radii_m.end());
      begin.push_back(static_cast<std::int64_t>(offsets.size()));
      mass.push_back(t.mass_kg);
      inertia.push_back(t.principal_inertia_kg_m2);
      volume.push_back(t.mesh_volume_m3);
      sieve.push_back(t.sieve_size_m);
      shape.push_back(t.shape);
    }
    io::Group tg = g.create_group("templates");
    tg.write("pebble_begin", begin, "index");
    tg.write("offset", offsets, "m");
    tg.write("radius", radii, "m");
    tg.write("mass", mass, "kg");
    tg.write("principal_inertia", inertia, "kg m^2");
    tg.write("mesh_volume", volume, "m^3");
    tg.write("sieve_size", sieve, "m");
    tg.write("shape", shape, "index");
    io::Group sg = g.create_group("shapes");
    sg.write_string("names", json(bed.shape_names).dump());
  }

  // Bodies.
  {
    const Bodies& b = w.bodies();
    std::vector<double> q;
    q.reserve(4 * b.size());
    for (const Quat& r : b.q) {
      q.push_back(r.w());
      q.push_back(r.x());
      q.push_back(r.y());
      q.push_back(r.z());
    }
    io::Group bg = g.create_group("bodies");
    bg.write("position", b.x, "m");
    bg.write("orientation", q, 4, "1").set_attr("order", "w x y z");
    bg.write("velocity", b.v, "m/s");
    bg.write("angular_momentum", b.L, "kg m^2/s");
    bg.write("angular_velocity", b.omega, "rad/s");
    bg.write("template", as_int64(bed.body_template), "index");
    bg.write("particle", as_int64(bed.body_particle), "index");
    bg.write("group", b.group, "index");
    bg.write("flags", b.flags, "1");
  }

  // Pebbles, for plotting.
  {
    const Pebbles& p = w.pebbles();
    std::vector<Vec3> x(p.size());
    for (std::uint32_t b = 0; b < w.bodies().size(); ++b) {
      const Mat3 R = w.rotation(b);
      for (auto i = w.bodies().pebble_begin[b]; i < w.bodies().pebble_begin[b + 1]; ++i)
        x[i] = w.bodies().x[b] + R * p.offset[i];
    }
    io::Group pg = g.create_group("pebbles");
    pg.write("position", x, "m");
    pg.write("radius", p.radius, "m");
    pg.write("body", as_int64(p.body), "index");
  }

  // Particle bonds.
  {
    json kinds = json::array();
    for (const auto& k : bed.bond_kinds) kinds.push_back(bond_kind_json(k));
    std::vector<std::int64_t> a, b, kind;
    for (const auto& bond : bed.bonds) {
      a.push_back(bond.pebble_a);
      b.push_back(bond.pebble_b);
      kind.push_back(bond.kind);
    }
    io::Group bg = g.create_group("bonds");
    bg.write_string("kinds", kinds.dump());
    bg.write("pebble_a", a, "index");
    bg.write("pebble_b", b, "index");
    bg.write("kind", kind, "index");
  }
}

void write_bed_file(const std::filesystem::path& path, const PreparedBed& bed,
                    const BedSettings& settings) {
  io::AtomicFile out(path);
  write_bed(out.file(), bed, settings);
  out.commit();
}

LoadedBed load_bed(const io::Group& g, World& w) {
  if (!g.has_attr("format") || g.attr_string("format") != kFormat)
    throw std::runtime_error("not a boxdem sample: " + g.file_name());
  const auto version = g.attr_int64("format_version");
  if (version != kSampleFormatVersion)
    throw std::runtime_error("sample format version " + std::to_string(version) +
                             " is not supported (expected " + std::to_string(kSampleFormatVersion) +
                             ")");
  LoadedBed out;
  out.settings_json = json::parse(g.read_string("settings"));
  out.settings = bed_settings_from_json(out.settings_json);
  out.settings.prepare.seed = g.read<std::uint64_t>("seed").data.at(0);
  out.stats = statistics_from_json(json::parse(g.read_string("statistics")));
  out.particle_model = g.attr_string("particle_model");
  out.boxdem_version = g.attr_string("boxdem_version");
  if (g.exists("particle_settings"))
    out.particle_settings = json::parse(g.read_string("particle_settings"));
  out.shape_names = json::parse(g.read_string("shapes/names")).get<std::vector<std::string>>();

  // Materials.
  {
    const auto names = json::parse(g.read_string("materials/names"));
    const auto rho = g.read<double>("materials/density_kg_per_m3").data;
    const auto G = g.read<double>("materials/shear_modulus_Pa").data;
    const auto nu = g.read<double>("materials/poisson_ratio").data;
    const auto mu = g.read<double>("materials/friction").data;
    if (names.size() != 2 || rho.size() != 2 || G.size() != 2 || nu.size() != 2 || mu.size() != 2)
      throw std::runtime_error("sample: /materials must hold two materials");
    std::uint16_t ids[2];
    for (int i = 0; i < 2; ++i) {
      Material m;
      m.name = names[i].get<std::string>();
      m.density_kg_per_m3 = rho[i];
      m.elastic = {G[i], nu[i], false};
      m.friction = mu[i];
      ids[i] = static_cast<std::uint16_t>(w.add_material(m));
    }
    out.materials = {ids[0], ids[1]};
    out.local_damping = g.read<double>("materials/local_damping").data.at(0);
  }

  // Templates.
  {
    const auto begin = g.read<std::int64_t>("templates/pebble_begin").data;
    const auto offsets = rows3(g.read<double>("templates/offset"), "/templates/offset");
    const auto radii = g.read<double>("templates/radius").data;
    const auto mass = g.read<double>("templates/mass").data;
    const auto inertia =
        rows3(g.read<double>("templates/principal_inertia"), "/templates/principal_inertia");
    const auto volume = g.read<double>("templates/mesh_volume").data;
    const auto sieve = g.read<double>("templates/sieve_size").data;
    const auto shape = g.read<std::int64_t>("templates/shape").data;
    const std::size_t nt = mass.size();
    if (begin.size() != nt + 1 || inertia.size() != nt || volume.size() != nt ||
        sieve.size() != nt || shape.size() != nt || radii.size() != offsets.size() ||
        static_cast<std::size_t>(begin.back()) != offsets.size())
      throw std::runtime_error("sample: /templates arrays disagree in size");
    out.templates.resize(nt);
    for (std::size_t t = 0; t < nt; ++t) {
      BodyTemplate& bt = out.templates[t];
      bt.offsets_m.assign(offsets.begin() + begin[t], offsets.begin() + begin[t + 1]);
      bt.radii_m.assign(radii.begin() + begin[t], radii.begin() + begin[t + 1]);
      bt.mass_kg = mass[t];
      bt.principal_inertia_kg_m2 = inertia[t];
      bt.mesh_volume_m3 = volume[t];
      bt.sieve_size_m = sieve[t];
      bt.shape = static_cast<std::int32_t>(shape[t]);
    }
  }

  // Bodies, with their exact stored state (add_body normalises the orientation and zeroes the
  // velocities, so both are set again afterwards).
  const std::uint32_t first_pebble = static_cast<std::uint32_t>(w.pebbles().size());
  {
    const auto x = rows3(g.read<double>("bodies/position"), "/bodies/position");
    const auto qa = g.read<double>("bodies/orientation");
    const auto v = rows3(g.read<double>("bodies/velocity"), "/bodies/velocity");
    const auto L = rows3(g.read<double>("bodies/angular_momentum"), "/bodies/angular_momentum");
    const auto omega = rows3(g.read<double>("bodies/angular_velocity"), "/bodies/angular_velocity");
    const auto tmpl = g.read<std::int64_t>("bodies/template").data;
    const auto particle = g.read<std::int64_t>("bodies/particle").data;
    const auto group = g.read<std::int32_t>("bodies/group").data;
    const auto flags = g.read<std::uint8_t>("bodies/flags").data;
    const std::size_t n = x.size();
    if (qa.rows() != n || qa.cols() != 4 || v.size() != n || L.size() != n || omega.size() != n ||
        tmpl.size() != n || particle.size() != n || group.size() != n || flags.size() != n)
      throw std::runtime_error("sample: /bodies arrays disagree in size");
    out.first_body = static_cast<std::uint32_t>(w.bodies().size());
    for (std::size_t i = 0; i < n; ++i) {
      if (tmpl[i] < 0 || static_cast<std::size_t>(tmpl[i]) >= out.templates.size())
        throw std::runtime_error("sample: body " + std::to_string(i) + " has no template");
      const BodyTemplate& t = out.templates[static_cast<std::size_t>(tmpl[i])];
      const Quat q(qa(i, 0), qa(i, 1), qa(i, 2), qa(i, 3));
      const auto b = w.add_body(x[i], q, t.mass_kg, t.principal_inertia_kg_m2, t.offsets_m,
                                t.radii_m, out.materials.ballast, group[i], flags[i]);
      Bodies& bodies = w.bodies();
      bodies.q[b] = q;
      bodies.v[b] = v[i];
      bodies.L[b] = L[i];
      bodies.omega[b] = omega[i];
      const Mat3 R = q.toRotationMatrix();
      for (auto p = bodies.pebble_begin[b]; p < bodies.pebble_begin[b + 1]; ++p)
        w.pebbles().x[p] = x[i] + R * w.pebbles().offset[p];
      out.body_template.push_back(static_cast<std::uint32_t>(tmpl[i]));
      out.body_particle.push_back(static_cast<std::uint32_t>(particle[i]));
    }
    w.invalidate_neighbours();
  }

  // Bonds, re-made unloaded where the bed left them.
  {
    const auto kinds = json::parse(g.read_string("bonds/kinds"));
    std::vector<int> kind_id;
    for (const auto& k : kinds) kind_id.push_back(w.add_bond_kind(bond_kind_from_json(k)));
    const auto a = g.read<std::int64_t>("bonds/pebble_a").data;
    const auto b = g.read<std::int64_t>("bonds/pebble_b").data;
    const auto kind = g.read<std::int64_t>("bonds/kind").data;
    if (b.size() != a.size() || kind.size() != a.size())
      throw std::runtime_error("sample: /bonds arrays disagree in size");
    for (std::size_t i = 0; i < a.size(); ++i)
      w.add_bond(first_pebble + static_cast<std::uint32_t>(a[i]),
                 first_pebble + static_cast<std::uint32_t>(b[i]),
                 kind_id.at(static_cast<std::size_t>(kind[i])));
  }
  return out;
}

LoadedBed load_bed(const std::filesystem::path& path, World& w) {
  const io::File f = io::File::open(path);
  return load_bed(f, w);
}

bool keep_prepare_checkpoints(PrepareControl& control, const std::filesystem::path& path,
                              double interval_s, bool resume) {
  control.checkpoint_interval_s = interval_s;
  control.on_checkpoint = [path](const std::string& bytes) {
    io::write_file_atomically(path, bytes);
  };
  if (!resume || !std::filesystem::exists(path)) return false;
  std::string bytes = io::read_file(path);
  if (!is_prepare_checkpoint(bytes)) {
    throw std::runtime_error(path.string() +
                             " is not a preparation checkpoint (a box test's?); name another "
                             "--checkpoint file, or remove it to prepare afresh");
  }
  control.resume_state = std::move(bytes);
  return true;
}

}  // namespace boxdem::scenario
