#include "solver/scenario/box_geometry.hpp"

#include <algorithm>

namespace boxdem::scenario {

bool BoxGeometry::sphere_inside_box(const Vec3& c, double r) const {
  return c.x() - r >= 0.0 && c.x() + r <= length_x_m && c.y() - r >= 0.0 &&
         c.y() + r <= width_y_m && c.z() - r >= 0.0 && c.z() + r <= height_z_m;
}

bool BoxGeometry::sphere_intrudes_envelope(const Vec3& c, double r) const {
  // Distance from the centre to the envelope box [0, Lx] x [y0, y1] x [zb - pad, +inf).
  const double z0 = sleeper_bottom_z() - pad_envelope_m;
  const double dx = std::max({0.0 - c.x(), 0.0, c.x() - sleeper_x_m});
  const double dy = std::max({sleeper_y0() - c.y(), 0.0, c.y() - sleeper_y1()});
  const double dz = std::max(z0 - c.z(), 0.0);
  return dx * dx + dy * dy + dz * dz < r * r;
}

BoxGeometry BoxGeometry::scaled(double s) const {
  BoxGeometry g = *this;
  g.length_x_m *= s;
  g.width_y_m *= s;
  g.height_z_m *= s;
  g.sleeper_x_m *= s;
  g.sleeper_y_m *= s;
  g.sleeper_z_m *= s;
  g.pad_envelope_m *= s;
  return g;
}

namespace {
Wall plane(const char* name, const Vec3& point, const Vec3& normal, std::uint16_t material) {
  Wall w;
  w.name = name;
  Facet f;
  f.kind = Facet::Kind::kPlane;
  f.origin = point;
  f.normal = normal;
  w.facets.push_back(f);
  w.material = material;
  return w;
}
}  // namespace

BoxWalls add_box_walls(World& w, const BoxGeometry& g, std::uint16_t material) {
  BoxWalls b;
  b.front = w.add_wall(plane("front", Vec3(0, 0, 0), Vec3::UnitX(), material));
  b.back = w.add_wall(plane("back", Vec3(g.length_x_m, 0, 0), -Vec3::UnitX(), material));
  b.side_y0 = w.add_wall(plane("side_y0", Vec3(0, 0, 0), Vec3::UnitY(), material));
  b.side_y1 = w.add_wall(plane("side_y1", Vec3(0, g.width_y_m, 0), -Vec3::UnitY(), material));
  b.bottom = w.add_wall(plane("bottom", Vec3(0, 0, 0), Vec3::UnitZ(), material));
  return b;
}

std::uint32_t add_sleeper_wall(World& w, const BoxGeometry& g, std::uint16_t material,
                               double bottom_z) {
  Wall s;
  s.name = "sleeper";
  s.material = material;
  s.position = Vec3(0.5 * g.length_x_m, 0.5 * g.width_y_m, bottom_z);
  const double hx = 0.5 * g.sleeper_x_m, hy = 0.5 * g.sleeper_y_m, hz = 0.5 * g.sleeper_z_m;
  Facet bottom;
  bottom.kind = Facet::Kind::kRect;
  bottom.origin = Vec3::Zero();
  bottom.normal = -Vec3::UnitZ();
  bottom.u = Vec3::UnitX();
  bottom.v = -Vec3::UnitY();
  bottom.half_u = hx;
  bottom.half_v = hy;
  s.facets.push_back(bottom);
  Facet side0;
  side0.kind = Facet::Kind::kRect;
  side0.origin = Vec3(0, -hy, hz);
  side0.normal = -Vec3::UnitY();
  side0.u = Vec3::UnitX();
  side0.v = Vec3::UnitZ();
  side0.half_u = hx;
  side0.half_v = hz;
  s.facets.push_back(side0);
  Facet side1 = side0;
  side1.origin = Vec3(0, hy, hz);
  side1.normal = Vec3::UnitY();
  side1.v = -Vec3::UnitZ();
  s.facets.push_back(side1);
  // Closed on top: once the sleeper has sunk below the shoulders, a stone or a freed fragment can
  // get in over its side faces' top edges. Inside an open shell one fell freely until the bottom
  // face's one-sided contact caught it from behind at an overlap of two radii and shot it down
  // into the bed (a 0.93 mm fragment, 1.2e5 N, 65-194 m/s in four steps, in a paper-scale
  // breakage run).
  Facet top;
  top.kind = Facet::Kind::kRect;
  top.origin = Vec3(0, 0, 2.0 * hz);
  top.normal = Vec3::UnitZ();
  top.u = Vec3::UnitX();
  top.v = Vec3::UnitY();
  top.half_u = hx;
  top.half_v = hy;
  s.facets.push_back(top);
  return w.add_wall(s);
}

}  // namespace boxdem::scenario
