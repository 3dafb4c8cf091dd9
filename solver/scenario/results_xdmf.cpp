// The XDMF view of a results file (results_xdmf.hpp), built from what the file records.
#include "solver/scenario/results_xdmf.hpp"

#include <algorithm>
#include <nlohmann/json.hpp>
#include <vector>

#include "solver/io/h5.hpp"
#include "solver/io/xdmf.hpp"
#include "solver/scenario/box_geometry.hpp"

namespace boxdem::scenario {

using nlohmann::json;

std::string results_xdmf(const std::filesystem::path& file, std::string_view h5_reference) {
  const io::File f = io::File::open(file, io::File::Access::kReadOnly);
  const json box =
      json::parse(f.read_string("parameters/resolved_spec")).at("bed").at("preparation").at("box");
  BoxGeometry g;
  g.length_x_m = box.at("length_x_m").get<double>();
  g.width_y_m = box.at("width_y_m").get<double>();
  g.height_z_m = box.at("height_z_m").get<double>();
  g.sleeper_x_m = box.at("sleeper_x_m").get<double>();
  g.sleeper_y_m = box.at("sleeper_y_m").get<double>();
  g.sleeper_z_m = box.at("sleeper_z_m").get<double>();
  // A snapshot records the bottom of the pad when there is one; the sleeper's face is above it.
  const json pad = json::parse(f.read_string("pad"));
  const double pad_thickness_m = pad.is_object() ? pad.at("thickness_m").get<double>() : 0.0;

  struct Instant {
    double t_s;
    std::string label;
    double sleeper_face_z_m;
  };
  std::vector<Instant> instants;
  if (f.is_group("particles")) {
    for (const std::string& label : f.open_group("particles").members()) {
      const io::Group p = f.open_group("particles/" + label);
      instants.push_back(
          {p.attr_double("time"), label, p.attr_double("sleeper_bottom_z_m") + pad_thickness_m});
    }
  }
  std::sort(instants.begin(), instants.end(),
            [](const Instant& a, const Instant& b) { return a.t_s < b.t_s; });

  io::XdmfSeries series;
  io::CuboidBlock sleeper{"sleeper", {}};
  for (const Instant& at : instants) {
    const std::string p = "/particles/" + at.label, c = "/connectivity/" + at.label;
    series.particles.push_back({at.t_s, p + "/pebble_position", p + "/pebble_radius", {}});
    // A snapshot without contacts has no network to draw, so no contacts grid.
    if (f.is_dataset(c + "/line_connectivity") &&
        f.open_dataset(c + "/line_connectivity").rows() > 0) {
      series.contacts.push_back(
          {at.t_s, c + "/line_points", c + "/line_connectivity", c + "/force_magnitude", {}});
    }
    sleeper.snapshots.push_back(
        {at.t_s,
         {0.5 * (g.length_x_m - g.sleeper_x_m), g.sleeper_y0(), at.sleeper_face_z_m},
         {0.5 * (g.length_x_m + g.sleeper_x_m), g.sleeper_y1(),
          at.sleeper_face_z_m + g.sleeper_z_m}});
  }
  series.cuboids.push_back(
      {"box", {{std::nullopt, {0, 0, 0}, {g.length_x_m, g.width_y_m, g.height_z_m}}}});
  if (!sleeper.snapshots.empty()) series.cuboids.push_back(std::move(sleeper));
  return io::xdmf_document(f, h5_reference, series);
}

}  // namespace boxdem::scenario
