#include "service/report/result_figures.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <stdexcept>

#include "solver/io/h5.hpp"

namespace boxdem::report {

using nlohmann::json;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr const char* kGrey = "#999999";
constexpr const char* kGeometry = "#444444";
// A browser draws a few thousand points per line without strain; longer series are thinned.
constexpr std::size_t kMaxLinePoints = 3000;

std::vector<double> read_or_empty(const io::File& f, const std::string& path) {
  if (!f.is_dataset(path)) return {};
  return f.read<double>(path).data;
}

// Keeps every k-th sample and the last one, k chosen so at most kMaxLinePoints remain.
// The observables of a run are one table, so every column of it is thinned alike.
std::vector<double> thin(const std::vector<double>& v) {
  if (v.size() <= kMaxLinePoints) return v;
  const std::size_t k = (v.size() + kMaxLinePoints - 1) / kMaxLinePoints;
  std::vector<double> out;
  for (std::size_t i = 0; i < v.size(); i += k) out.push_back(v[i]);
  if (!v.empty() && (v.size() - 1) % k != 0) out.push_back(v.back());
  return out;
}

std::vector<double> scaled(const std::vector<double>& v, double s) {
  std::vector<double> out(v.size());
  std::transform(v.begin(), v.end(), out.begin(), [s](double x) { return x * s; });
  return out;
}

Network read_network(const io::File& f, const std::string& label) {
  Network n;
  const std::string cp = "connectivity/" + label;
  if (!f.is_group(cp)) return n;
  const io::Group g = f.open_group(cp);
  if (g.has_attr("time")) n.time_s = g.attr_double("time");
  const std::string pp = "particles/" + label;
  if (f.is_group(pp)) {
    const io::Group p = f.open_group(pp);
    if (p.has_attr("sleeper_bottom_z_m"))
      n.sleeper_bottom_z_m = p.attr_double("sleeper_bottom_z_m");
  }
  if (!g.is_dataset("line_points") || !g.is_dataset("force_magnitude")) return n;
  const io::Array<double> pts = g.read<double>("line_points");
  const std::vector<double> mag = g.read<double>("force_magnitude").data;
  for (std::size_t i = 0; i < mag.size() && 2 * i + 1 < pts.rows(); ++i) {
    n.y0.push_back(pts(2 * i, 1));
    n.z0.push_back(pts(2 * i, 2));
    n.y1.push_back(pts(2 * i + 1, 1));
    n.z1.push_back(pts(2 * i + 1, 2));
    n.force_N.push_back(mag[i]);
  }
  return n;
}

// Per-cycle values of one summary quantity; NaN where the summary has null (an undefined K).
std::vector<double> cycle_values(const json& summary, const std::string& key) {
  std::vector<double> out;
  if (!summary.contains("cycles") || !summary["cycles"].is_array()) return out;
  for (const json& c : summary["cycles"]) {
    const auto it = c.find(key);
    out.push_back(it != c.end() && it->is_number() ? it->get<double>() : kNaN);
  }
  return out;
}

std::vector<double> cycle_numbers(const json& summary) {
  std::vector<double> out = cycle_values(summary, "cycle");
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (!std::isfinite(out[i])) out[i] = static_cast<double>(i + 1);
  }
  return out;
}

struct CycleQuantity {
  const char* id;
  const char* title;
  const char* key;  // in the summary's cycles
  const char* y_label;
  bool pad_only = false;
};

// The per-cycle quantities of Figs. 10-16 and the pad's bypass check, in the order shown.
const std::vector<CycleQuantity>& cycle_quantities() {
  static const std::vector<CycleQuantity> q = {
      {"fig10_settlement", "Permanent settlement per cycle (Fig. 10)", "permanent_settlement_mm",
       "settlement (mm)"},
      {"fig11_stiffness", "Trackbed stiffness per cycle (Fig. 11)", "stiffness_kN_per_mm",
       "K (kN/mm)"},
      {"fig12_interface_max", "Sleeper/pad interface particles at maximum load (Fig. 12)",
       "interface_particles_max_load", "particles"},
      {"fig12_interface_min", "Sleeper/pad interface particles at minimum load (Fig. 12)",
       "interface_particles_min_load", "particles"},
      {"fig14_max_force_cycle", "Maximum contact force per cycle (Fig. 14)", "max_contact_force_N",
       "force (N)"},
      {"fig15_mean_force_cycle", "Mean contact force per cycle (Fig. 15)", "mean_contact_force_N",
       "force (N)"},
      {"fig16_side_wall", "Side wall force at peak load (Fig. 16)", "side_wall_force_kN",
       "force (kN)"},
      {"fig16_bottom_wall", "Bottom wall force at peak load (Fig. 16)", "bottom_wall_force_kN",
       "force (kN)"},
      {"pad_bypass", "Share of the peak load on stones touching the sleeper (pad bypass)",
       "sleeper_ballast_load_fraction", "fraction of peak load", true},
  };
  return q;
}

Figure figure(std::string id, std::string title, std::string x_label, std::string y_label) {
  Figure f;
  f.id = std::move(id);
  f.title = std::move(title);
  f.x_label = std::move(x_label);
  f.y_label = std::move(y_label);
  return f;
}

Series line(std::string label, std::vector<double> x, std::vector<double> y,
            Series::Style style = Series::Style::kLine) {
  return make_series(std::move(label), std::move(x), std::move(y), style);
}

// Whether a summary is a pad run's: its pad compresses in some cycle.
bool has_pad(const json& summary) {
  const std::vector<double> c = cycle_values(summary, "pad_compression_mm");
  return std::any_of(c.begin(), c.end(), [](double v) { return std::isfinite(v) && v != 0.0; });
}

// The box's section and the sleeper's outline in the y-z plane, in metres, as grey lines.
void add_geometry(Figure& fig, const RunData& r, double sleeper_bottom_z_m) {
  if (r.box_width_y_m <= 0 || r.box_height_z_m <= 0) return;
  const double w = r.box_width_y_m, h = r.box_height_z_m;
  Series box = line("", {0, w, w, 0, 0}, {0, 0, h, h, 0});
  box.colour = kGeometry;
  box.stroke_width = 1.2;
  fig.series.push_back(box);
  if (r.sleeper_y_m > 0 && r.sleeper_z_m > 0) {
    const double y0 = 0.5 * (w - r.sleeper_y_m), y1 = y0 + r.sleeper_y_m;
    const double z0 = sleeper_bottom_z_m, z1 = z0 + r.sleeper_z_m;
    Series sl = line("", {y0, y1, y1, y0, y0}, {z0, z0, z1, z1, z0});
    sl.colour = kGeometry;
    sl.stroke_width = 2;
    fig.series.push_back(sl);
  }
}

std::string suffix(const std::vector<RunData>& runs, std::size_t k) {
  return runs.size() > 1 ? "_" + std::to_string(k + 1) : "";
}

std::string of_run(const std::vector<RunData>& runs, std::size_t k) {
  return runs.size() > 1 ? " - " + runs[k].label : "";
}

std::string warning_note(const RunData& r) {
  if (!r.summary.is_object()) return "";
  const json& w = r.summary.value("warnings", json::array());
  if (!w.is_array() || w.empty()) return "";
  return r.label + ": " + std::to_string(w.size()) + " warning" + (w.size() == 1 ? "" : "s") +
         " (see the summary)";
}

}  // namespace

RunData read_run(const std::filesystem::path& file, std::string label) {
  RunData r;
  r.label = label.empty() ? file.stem().string() : std::move(label);
  io::File f = io::File::open(file);
  const std::string kind = f.has_attr("kind") ? f.attr_string("kind") : "";
  if (kind == "pad-test") {
    r.pad = true;
    r.pad_displacement_m = read_or_empty(f, "compression/displacement_m");
    r.pad_stress_Pa = read_or_empty(f, "compression/stress_Pa");
    if (f.is_group("compression")) {
      const io::Group g = f.open_group("compression");
      if (g.has_attr("c_stat_N_per_mm3"))
        r.pad_c_stat_N_per_mm3 = g.attr_double("c_stat_N_per_mm3");
    }
    return r;
  }
  if (!f.is_dataset("summary")) {
    throw std::runtime_error(file.string() +
                             ": neither a box-test results file (no /summary) nor a pad-test file");
  }
  r.summary = json::parse(f.read_string("summary"));
  r.t_s = read_or_empty(f, "observables/time");
  r.displacement_m = read_or_empty(f, "observables/sleeper_displacement");
  r.target_N = read_or_empty(f, "observables/target_force");
  r.achieved_N = read_or_empty(f, "observables/achieved_force");
  r.max_contact_N = read_or_empty(f, "observables/max_contact_force");
  r.mean_contact_N = read_or_empty(f, "observables/mean_contact_force");
  r.min_load = read_network(f, "min_load");
  r.max_load = read_network(f, "max_load");
  r.break_t_s = read_or_empty(f, "breakage/time");
  if (f.is_dataset("breakage/position")) {
    const io::Array<double> p = f.read<double>("breakage/position");
    for (std::size_t i = 0; i < p.rows() && p.cols() == 3; ++i) {
      r.break_y_m.push_back(p(i, 1));
      r.break_z_m.push_back(p(i, 2));
    }
  }
  if (f.is_dataset("breakage/zone")) r.break_zone = f.read<std::int64_t>("breakage/zone").data;
  r.pad_displacement_m = read_or_empty(f, "pad_datasheet/displacement_m");
  r.pad_stress_Pa = read_or_empty(f, "pad_datasheet/stress_Pa");
  if (f.is_group("pad_datasheet")) {
    const io::Group g = f.open_group("pad_datasheet");
    if (g.has_attr("c_stat_N_per_mm3")) r.pad_c_stat_N_per_mm3 = g.attr_double("c_stat_N_per_mm3");
  }
  if (f.is_dataset("parameters/resolved_spec")) {
    const json spec = json::parse(f.read_string("parameters/resolved_spec"));
    r.breakage_model = spec.value("breakage", "none") != "none";
    const json pad = spec.value("pad", json());
    r.pad = !(pad.is_null() || (pad.is_string() && pad.get<std::string>() == "none"));
    const json box = spec.value("bed", json::object())
                         .value("preparation", json::object())
                         .value("box", json::object());
    r.box_width_y_m = box.value("width_y_m", 0.0);
    r.box_height_z_m = box.value("height_z_m", 0.0);
    r.sleeper_y_m = box.value("sleeper_y_m", 0.0);
    r.sleeper_z_m = box.value("sleeper_z_m", 0.0);
  }
  return r;
}

std::vector<Figure> run_figures(const std::vector<RunData>& runs) {
  std::vector<Figure> figs;
  const bool any_box =
      std::any_of(runs.begin(), runs.end(), [](const RunData& r) { return !r.summary.is_null(); });
  const bool any_pad =
      std::any_of(runs.begin(), runs.end(), [](const RunData& r) { return r.pad; });
  std::vector<std::string> warnings;
  for (const RunData& r : runs) {
    if (std::string w = warning_note(r); !w.empty()) warnings.push_back(w);
  }

  if (any_box) {
    Figure disp = figure("fig09_displacement", "Sleeper displacement vs time (Fig. 9)", "time (s)",
                         "displacement (mm, downwards)");
    Figure force =
        figure("fig09_load", "Servo load vs time: target and achieved", "time (s)", "load (kN)");
    Figure fmax = figure("fig14_max_force", "Maximum contact force vs time (Fig. 14)", "time (s)",
                         "force (N)");
    Figure fmean =
        figure("fig15_mean_force", "Mean contact force vs time (Fig. 15)", "time (s)", "force (N)");
    for (const RunData& r : runs) {
      if (r.t_s.empty()) continue;
      const std::vector<double> t = thin(r.t_s);
      // Settlement is stored downwards-positive, as the paper plots it.
      disp.series.push_back(line(r.label, t, thin(scaled(r.displacement_m, 1e3))));
      Series target = line(r.label + " target", t, thin(scaled(r.target_N, 1e-3)));
      target.dashed = true;
      target.stroke_width = 1.2;
      force.series.push_back(line(r.label + " achieved", t, thin(scaled(r.achieved_N, 1e-3))));
      force.series.push_back(target);
      fmax.series.push_back(line(r.label, t, thin(r.max_contact_N)));
      fmean.series.push_back(line(r.label, t, thin(r.mean_contact_N)));
    }
    disp.notes = warnings;
    figs.push_back(disp);
    figs.push_back(force);

    for (const CycleQuantity& q : cycle_quantities()) {
      if (q.pad_only && !any_pad) continue;
      Figure fig = figure(q.id, q.title, "cycle", q.y_label);
      fig.integer_x = true;
      for (const RunData& r : runs) {
        if (r.summary.is_null()) continue;
        fig.series.push_back(line(r.label, cycle_numbers(r.summary), cycle_values(r.summary, q.key),
                                  Series::Style::kLineMarkers));
      }
      if (std::string(q.key) == "stiffness_kN_per_mm") {
        fig.notes.push_back(
            "K = (Fmax - Fmin) / (dmax - dmin) per cycle; a gap is an undefined K "
            "(the sleeper did not rebound)");
      }
      if (std::string(q.key) == "sleeper_ballast_load_fraction") {
        fig.notes.push_back("a valid pad run keeps this below 0.05 at every peak");
        fig.y_min = 0;
      }
      figs.push_back(fig);
      // The time-series force figures sit beside their per-cycle counterparts.
      if (std::string(q.key) == "max_contact_force_N") figs.push_back(fmax);
      if (std::string(q.key) == "mean_contact_force_N") figs.push_back(fmean);
    }

    for (std::size_t k = 0; k < runs.size(); ++k) {
      const RunData& r = runs[k];
      for (const auto& [label, net] :
           {std::pair<const char*, const Network*>{"max", &r.max_load}, {"min", &r.min_load}}) {
        if (net->force_N.empty()) continue;
        Figure fig = figure(std::string("fig13_network_") + label + suffix(runs, k),
                            std::string("Contact force network at ") + label +
                                "imum load, last cycle (Fig. 13)" + of_run(runs, k),
                            "y (m)", "z (m)");
        fig.equal_aspect = true;
        add_geometry(fig, r, net->sleeper_bottom_z_m);
        Series s;
        s.label = "contacts";
        s.style = Series::Style::kSegments;
        s.colour = "#b22222";
        const double fmax_n = *std::max_element(net->force_N.begin(), net->force_N.end());
        for (std::size_t i = 0; i < net->force_N.size(); ++i) {
          s.x.insert(s.x.end(), {net->y0[i], net->y1[i]});
          s.y.insert(s.y.end(), {net->z0[i], net->z1[i]});
          s.weight.push_back(fmax_n > 0 ? net->force_N[i] / fmax_n : 0.0);
        }
        fig.series.push_back(std::move(s));
        fig.notes.push_back("t = " + format_number(net->time_s) + " s; " +
                            std::to_string(net->force_N.size()) +
                            " contacts seen from the side (x into the page); line width grows "
                            "with force, largest " +
                            format_number(fmax_n) + " N");
        figs.push_back(std::move(fig));
      }
      if (!r.breakage_model) continue;
      std::vector<double> t = r.break_t_s;
      std::sort(t.begin(), t.end());
      Figure count = figure("fig20_broken_asperities" + suffix(runs, k),
                            "Broken asperities vs time (Fig. 20)" + of_run(runs, k), "time (s)",
                            "broken asperities (cumulative)");
      std::vector<double> cx = {r.t_s.empty() ? 0.0 : r.t_s.front()}, cy = {0.0};
      for (std::size_t i = 0; i < t.size(); ++i) {
        cx.insert(cx.end(), {t[i], t[i]});
        cy.insert(cy.end(), {static_cast<double>(i), static_cast<double>(i + 1)});
      }
      if (!r.t_s.empty()) {
        cx.push_back(r.t_s.back());
        cy.push_back(static_cast<double>(t.size()));
      }
      count.series.push_back(line(r.label, cx, cy));
      count.notes.push_back(std::to_string(t.size()) + " asperities broke");
      figs.push_back(std::move(count));
      Figure where = figure("fig21_breakage_positions" + suffix(runs, k),
                            "Where asperities broke (Fig. 21)" + of_run(runs, k), "y (m)", "z (m)");
      where.equal_aspect = true;
      add_geometry(where, r, r.max_load.sleeper_bottom_z_m);
      const char* zone_names[] = {"sleeper/pad interface", "beneath the sleeper", "elsewhere"};
      for (std::int64_t zone = 0; zone < 3; ++zone) {
        Series s = line(zone_names[zone], {}, {}, Series::Style::kMarkers);
        for (std::size_t i = 0; i < r.break_y_m.size(); ++i) {
          if (i < r.break_zone.size() && r.break_zone[i] != zone) continue;
          s.x.push_back(r.break_y_m[i]);
          s.y.push_back(r.break_z_m[i]);
        }
        where.series.push_back(std::move(s));
      }
      figs.push_back(std::move(where));
    }
  }

  Figure pad = figure("fig08_pad_curve", "Pad 1-D compression test (Fig. 8)", "compression (mm)",
                      "stress (MPa)");
  for (const RunData& r : runs) {
    if (r.pad_stress_Pa.empty()) continue;
    pad.series.push_back(
        line(r.label, scaled(r.pad_displacement_m, 1e3), scaled(r.pad_stress_Pa, 1e-6)));
    if (r.pad_c_stat_N_per_mm3 > 0) {
      pad.notes.push_back(r.label + ": C_stat " + format_number(r.pad_c_stat_N_per_mm3, 3) +
                          " N/mm^3");
    }
  }
  if (!pad.series.empty()) figs.insert(figs.begin(), pad);
  return figs;
}

std::vector<Figure> campaign_figures(const json& campaign, const std::vector<CampaignRun>& runs) {
  std::vector<Figure> figs;
  const json results = campaign.value("results", json::object());
  std::vector<std::string> variants;
  for (const auto& [name, v] : results.items()) variants.push_back(name);
  const bool any_pad = std::any_of(runs.begin(), runs.end(),
                                   [](const CampaignRun& r) { return has_pad(r.summary); });
  for (const CycleQuantity& q : cycle_quantities()) {
    if (q.pad_only && !any_pad) continue;
    Figure fig =
        figure(q.id, std::string(q.title) + ": mean +- sd per variant", "cycle", q.y_label);
    fig.integer_x = true;
    for (std::size_t v = 0; v < variants.size(); ++v) {
      const std::string colour = palette_colour(v);
      const std::string& name = variants[v];
      for (const CampaignRun& r : runs) {
        if (r.variant != name || r.summary.is_null()) continue;
        // Markers too: a seed with one defined value (an undefined K elsewhere) still shows.
        Series s = line(name + " seed " + std::to_string(r.seed), cycle_numbers(r.summary),
                        cycle_values(r.summary, q.key), Series::Style::kLineMarkers);
        s.stroke_width = 1;
        s.dashed = true;
        if (r.included) {
          s.colour = colour;
          s.opacity = 0.5;
        } else {
          s.colour = kGrey;
          s.label += r.valid ? " (excluded)" : " (invalid, excluded)";
        }
        fig.series.push_back(std::move(s));
      }
      Series mean = line(name + " mean", {}, {}, Series::Style::kLineMarkers);
      mean.colour = colour;
      mean.stroke_width = 2.6;
      for (const json& c : results[name].value("cycles", json::array())) {
        const json stat = c.value(q.key, json());
        if (!stat.is_object()) continue;
        mean.x.push_back(c.value("cycle", 0.0));
        const json m = stat.value("mean", json()), sd = stat.value("std", json());
        mean.y.push_back(m.is_number() ? m.get<double>() : kNaN);
        mean.y_err.push_back(sd.is_number() ? sd.get<double>() : 0.0);
      }
      fig.series.push_back(std::move(mean));
    }
    std::set<std::string> flagged;
    for (const CampaignRun& r : runs) {
      if (!r.valid) flagged.insert(r.variant + " seed " + std::to_string(r.seed));
    }
    if (!flagged.empty()) {
      std::string note = "invalid runs (grey, left out of the means):";
      for (const std::string& f : flagged) note += " " + f + ";";
      note.pop_back();
      fig.notes.push_back(note);
    }
    figs.push_back(std::move(fig));
  }
  return figs;
}

}  // namespace boxdem::report
