// The box test's geometry (paper section 2, Fig. 2 and 4): the box, the sleeper section and the
// envelope trimmed around it, and the walls that make them. Shared by sample preparation, the pad
// builder and the box test so that every part agrees on where things are.
//
// Axes: x across the box (front wall x = 0, back wall x = length_x), y along it (side walls y = 0
// and y = width_y), z up from the bottom z = 0. The sleeper spans x, is centred in y, and its top
// is flush with the box top, so the ballast beneath it is height_z - sleeper_z deep (0.30 m: our
// reading of the paper's geometry, which does not state it).
#pragma once
#include <cstdint>
#include <vector>

#include "solver/core/types.hpp"
#include "solver/model/world.hpp"

namespace boxdem::scenario {

struct BoxGeometry {
  double length_x_m = 0.30;
  double width_y_m = 0.70;
  double height_z_m = 0.45;
  double sleeper_x_m = 0.30;
  double sleeper_y_m = 0.25;
  double sleeper_z_m = 0.15;
  // Below the sleeper's bottom face, the envelope trimmed from every sample so that beds with and
  // without a pad are the same bed (the paper's pad is 9 mm thick).
  double pad_envelope_m = 0.009;

  double sleeper_bottom_z() const { return height_z_m - sleeper_z_m; }
  double sleeper_y0() const { return 0.5 * (width_y_m - sleeper_y_m); }
  double sleeper_y1() const { return 0.5 * (width_y_m + sleeper_y_m); }
  double base_area_m2() const { return sleeper_x_m * sleeper_y_m; }
  // Bulk volume the ballast occupies: the box minus the sleeper and its envelope.
  double ballast_volume_m3() const {
    return length_x_m * width_y_m * height_z_m -
           sleeper_x_m * sleeper_y_m * (sleeper_z_m + pad_envelope_m);
  }
  // A sphere lies entirely inside the box (below its top).
  bool sphere_inside_box(const Vec3& c, double r) const;
  // A sphere intrudes into the sleeper plus the envelope beneath it.
  bool sphere_intrudes_envelope(const Vec3& c, double r) const;
  // Scales every length by s.
  BoxGeometry scaled(double s) const;
};

// Indices of the box's walls in a world, as created by add_box_walls.
struct BoxWalls {
  std::uint32_t front = 0, back = 0, side_y0 = 0, side_y1 = 0, bottom = 0;
  std::vector<std::uint32_t> all() const { return {front, back, side_y0, side_y1, bottom}; }
};

// Adds the five box walls (infinite planes facing inwards, so the same walls also confine a taller
// pluviation box) with `material`.
BoxWalls add_box_walls(World& w, const BoxGeometry& g, std::uint16_t material);

// Adds the sleeper as one wall of four rectangles (bottom, top and the two faces normal to y;
// its ends lie on the front and back walls), positioned at `bottom_z` for its bottom face. The
// wall's position is the centre of its bottom face; moving the wall moves the sleeper.
std::uint32_t add_sleeper_wall(World& w, const BoxGeometry& g, std::uint16_t material,
                               double bottom_z);

}  // namespace boxdem::scenario
