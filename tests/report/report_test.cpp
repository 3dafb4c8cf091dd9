// The figures behind `boxdem plot` and the web page, and the per-cycle table: tick rules, escaping,
// what each figure draws from known data, the readers on files written here, and the CLI.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>

#include "service/report/cycle_table.hpp"
#include "service/report/result_figures.hpp"
#include "service/report/svg_plot.hpp"
#include "solver/io/h5.hpp"

namespace {

using boxdem::report::Figure;
using boxdem::report::RunData;
using boxdem::report::Series;
using nlohmann::json;
namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// data-points of every series of the figure `id` in an SVG, in order.
std::vector<std::pair<std::string, int>> series_of(const std::string& svg) {
  std::vector<std::pair<std::string, int>> out;
  const std::regex re("class=\"series\" data-label=\"([^\"]*)\" data-points=\"(\\d+)\"");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), re); it != std::sregex_iterator();
       ++it) {
    out.emplace_back((*it)[1], std::stoi((*it)[2]));
  }
  return out;
}

const Figure* find(const std::vector<Figure>& figs, const std::string& id) {
  for (const Figure& f : figs) {
    if (f.id == id) return &f;
  }
  return nullptr;
}

json summary_of(std::vector<double> settlement, std::vector<double> k) {
  json cycles = json::array();
  for (std::size_t i = 0; i < settlement.size(); ++i) {
    json c = {{"cycle", i + 1},
              {"permanent_settlement_mm", settlement[i]},
              {"peak_force_kN", 40.0},
              {"interface_particles_max_load", 12}};
    c["stiffness_kN_per_mm"] = std::isfinite(k[i]) ? json(k[i]) : json(nullptr);
    cycles.push_back(c);
  }
  return {{"cycles", cycles},
          {"valid", false},
          {"invalid_reasons", {"cycle 2: K is undefined"}},
          {"warnings", {"servo <slow>"}}};
}

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / (name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

struct CliRun {
  int code;
  std::string out;
};

CliRun run(const std::string& args) {
  const std::string cmd = std::string(BOXDEM_BINARY) + " " + args + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  while (std::size_t n = std::fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  const int status = ::pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

TEST(NiceTicks, RoundStepsCoverTheRange) {
  EXPECT_EQ(boxdem::report::nice_ticks(0, 1, 5), (std::vector<double>{0, 0.2, 0.4, 0.6, 0.8, 1}));
  EXPECT_EQ(boxdem::report::nice_ticks(-3, 7, 5), (std::vector<double>{-2, 0, 2, 4, 6}));
  const auto t = boxdem::report::nice_ticks(0.13, 0.87, 4);
  ASSERT_EQ(t.size(), 4u);
  EXPECT_NEAR(t.front(), 0.2, 1e-12);
  EXPECT_NEAR(t.back(), 0.8, 1e-12);
  EXPECT_EQ(boxdem::report::nice_ticks(1e5, 3e5, 2), (std::vector<double>{1e5, 2e5, 3e5}));
  EXPECT_TRUE(boxdem::report::nice_ticks(1, 1, 5).empty());
  EXPECT_TRUE(boxdem::report::nice_ticks(0, kNaN, 5).empty());
}

TEST(SvgPlot, EscapesTextAndCarriesNoActiveOrInlineStyle) {
  Figure f;
  f.id = "t";
  f.title = "a <script>alert('x')</script> & \"b\"\x01";
  f.series.push_back(boxdem::report::make_series("<img src=x>", {0, 1}, {0, 1}));
  f.notes = {"note <b>"};
  const std::string svg = boxdem::report::render_svg(f);
  EXPECT_EQ(svg.find("<script"), std::string::npos);
  EXPECT_EQ(svg.find("<img"), std::string::npos);
  EXPECT_EQ(svg.find("<b>"), std::string::npos);
  EXPECT_EQ(svg.find("style="), std::string::npos);  // a CSP without 'unsafe-inline' holds
  EXPECT_EQ(svg.find('\x01'), std::string::npos);
  EXPECT_NE(svg.find("a &lt;script&gt;alert(&apos;x&apos;)&lt;/script&gt; &amp; &quot;b&quot;"),
            std::string::npos);
}

TEST(SvgPlot, CountsFinitePointsAndBreaksLinesAtGaps) {
  Figure f;
  f.id = "gaps";
  f.series.push_back(
      boxdem::report::make_series("k", {1, 2, 3, 4, 5}, {1, kNaN, 3, 4, 5}, Series::Style::kLine));
  Series seg = boxdem::report::make_series("net", {0, 1, 1, kNaN, 2, 3}, {0, 1, 1, 2, 2, 3},
                                           Series::Style::kSegments);
  seg.weight = {1.0, 0.5, 0.0};
  f.series.push_back(seg);
  const std::string svg = boxdem::report::render_svg(f);
  const auto s = series_of(svg);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0], (std::pair<std::string, int>{"k", 4}));
  EXPECT_EQ(s[1], (std::pair<std::string, int>{"net", 2}));  // the NaN end drops its segment
  // Two polylines: points 1, then 3-5.
  std::size_t polylines = 0;
  for (std::size_t at = svg.find("<polyline"); at != std::string::npos;
       at = svg.find("<polyline", at + 1)) {
    ++polylines;
  }
  EXPECT_EQ(polylines, 2u);
  // Widths follow the weights, 0.3 + 4.5 w: the drawn segments have w = 1 and w = 0.
  EXPECT_NE(svg.find("stroke-width=\"4.8\""), std::string::npos);
  EXPECT_NE(svg.find("stroke-width=\"0.3\""), std::string::npos);
}

TEST(SvgPlot, EmptyFigureSaysSo) {
  Figure f;
  f.id = "none";
  f.title = "nothing";
  const std::string svg = boxdem::report::render_svg(f);
  EXPECT_NE(svg.find("no data"), std::string::npos);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
}

TEST(CycleTable, UndefinedValuesDashAndValidityFollows) {
  const json s = summary_of({0.5, 0.75}, {120.25, kNaN});
  const std::string t = boxdem::report::cycle_table(s);
  EXPECT_NE(t.find("K kN/mm"), std::string::npos);
  EXPECT_NE(t.find("120.25"), std::string::npos);
  EXPECT_NE(t.find("valid: no"), std::string::npos);
  EXPECT_NE(t.find("  - cycle 2: K is undefined"), std::string::npos);
  EXPECT_NE(t.find("  - servo <slow>"), std::string::npos);
  EXPECT_EQ(t.find("bypass"), std::string::npos);  // no pad
  // Row 2's K is "-".
  const auto row2 = t.find("\n    2 ");
  ASSERT_NE(row2, std::string::npos) << t;
  EXPECT_NE(t.substr(row2, t.find('\n', row2 + 1) - row2).find(" - "), std::string::npos);
}

TEST(CycleTable, CsvHasEveryQuantityAndEmptyUndefined) {
  const std::string csv = boxdem::report::cycle_csv(summary_of({0.5, 0.75}, {120.25, kNaN}));
  EXPECT_EQ(csv,
            "cycle,interface_particles_max_load,peak_force_kN,permanent_settlement_mm,"
            "stiffness_kN_per_mm\n"
            "1,12,40,0.5,120.25\n"
            "2,12,40,0.75,\n");
}

TEST(RunFigures, EachFigureDrawsItsData) {
  RunData r;
  r.label = "seed 1";
  r.summary = summary_of({0.5, 0.75, 0.8}, {100, kNaN, 110});
  for (int i = 0; i < 5000; ++i) {
    r.t_s.push_back(i * 1e-4);
    r.displacement_m.push_back(1e-3 * std::sin(i * 1e-3));
    r.target_N.push_back(1e3);
    r.achieved_N.push_back(1e3);
    r.max_contact_N.push_back(10);
    r.mean_contact_N.push_back(1);
  }
  r.max_load.force_N = {10, 20, 5};
  r.max_load.y0 = r.max_load.z0 = r.max_load.y1 = r.max_load.z1 = {0.1, 0.2, 0.3};
  r.box_width_y_m = 0.7;
  r.box_height_z_m = 0.45;
  r.sleeper_y_m = 0.25;
  r.sleeper_z_m = 0.15;
  const auto figs = boxdem::report::run_figures({r});
  const Figure* k = find(figs, "fig11_stiffness");
  ASSERT_NE(k, nullptr);
  EXPECT_EQ(series_of(boxdem::report::render_svg(*k)).at(0).second, 2);  // cycle 2 undefined
  EXPECT_EQ(series_of(boxdem::report::render_svg(*find(figs, "fig10_settlement"))).at(0).second, 3);
  // 5000 samples are thinned to at most 3000 points, the last sample kept.
  const Figure* d = find(figs, "fig09_displacement");
  ASSERT_NE(d, nullptr);
  EXPECT_LE(d->series.at(0).x.size(), 3000u);
  EXPECT_DOUBLE_EQ(d->series.at(0).x.back(), r.t_s.back());
  EXPECT_NEAR(d->series.at(0).y.back(), 1e3 * r.displacement_m.back(), 1e-12);  // in mm
  const Figure* net = find(figs, "fig13_network_max");
  ASSERT_NE(net, nullptr);
  const auto net_series = series_of(boxdem::report::render_svg(*net));
  EXPECT_EQ(net_series.back(), (std::pair<std::string, int>{"contacts", 3}));
  EXPECT_DOUBLE_EQ(net->series.back().weight.at(1), 1.0);     // the largest force is full width
  EXPECT_EQ(find(figs, "fig13_network_min"), nullptr);        // no data, no figure
  EXPECT_EQ(find(figs, "pad_bypass"), nullptr);               // no pad
  EXPECT_EQ(find(figs, "fig20_broken_asperities"), nullptr);  // no breakage model

  r.breakage_model = true;
  r.break_t_s = {0.3, 0.1};
  r.break_y_m = {0.3, 0.4};
  r.break_z_m = {0.1, 0.2};
  r.break_zone = {1, 2};
  RunData other = r;
  other.label = "seed 2";
  const auto two = boxdem::report::run_figures({r, other});
  ASSERT_NE(find(two, "fig20_broken_asperities_2"), nullptr);
  const Figure* count = find(two, "fig20_broken_asperities_1");
  ASSERT_NE(count, nullptr);
  EXPECT_EQ(count->series.at(0).y.back(), 2.0);
  const Figure* where = find(two, "fig21_breakage_positions_1");
  ASSERT_NE(where, nullptr);
  int beneath = 0, elsewhere = 0;
  for (const auto& [label, n] : series_of(boxdem::report::render_svg(*where))) {
    if (label == "beneath the sleeper") beneath = n;
    if (label == "elsewhere") elsewhere = n;
  }
  EXPECT_EQ(beneath, 1);
  EXPECT_EQ(elsewhere, 1);
  // Two runs: one series each on the shared figures.
  EXPECT_EQ(find(two, "fig10_settlement")->series.size(), 2u);
}

TEST(RunFigures, ReadsThePadCurveOfAPadTestFile) {
  const fs::path dir = temp_dir("boxdem_report_pad");
  const fs::path file = dir / "pad.h5";
  {
    auto f = boxdem::io::File::create(file);
    f.set_attr("kind", "pad-test");
    auto g = f.create_group("compression");
    g.write("displacement_m", std::vector<double>{0, 1e-3, 2e-3}, "m");
    g.write("stress_Pa", std::vector<double>{0, 0.1e6, 0.3e6}, "Pa");
    g.set_attr("c_stat_N_per_mm3", 0.092);
  }
  const RunData r = boxdem::report::read_run(file, "soft");
  const auto figs = boxdem::report::run_figures({r});
  ASSERT_EQ(figs.size(), 1u);
  EXPECT_EQ(figs[0].id, "fig08_pad_curve");
  EXPECT_EQ(figs[0].series.at(0).x, (std::vector<double>{0, 1, 2}));  // mm
  EXPECT_NEAR(figs[0].series.at(0).y.at(2), 0.3, 1e-12);              // MPa
  EXPECT_NE(figs[0].notes.at(0).find("0.092"), std::string::npos);

  const fs::path other = dir / "other.h5";
  boxdem::io::File::create(other).set_attr("kind", "something");
  EXPECT_THROW(boxdem::report::read_run(other), std::runtime_error);
  fs::remove_all(dir);
}

TEST(CampaignFigures, MeansWithSpreadAndInvalidSeedsGrey) {
  const json campaign = {
      {"results",
       {{"soft",
         {{"cycles",
           {{{"cycle", 1}, {"permanent_settlement_mm", {{"mean", 1.0}, {"std", 0.2}, {"n", 2}}}},
            {{"cycle", 2},
             {"permanent_settlement_mm", {{"mean", 1.5}, {"std", nullptr}, {"n", 1}}}}}}}}}}};
  std::vector<boxdem::report::CampaignRun> runs = {
      {"soft", 1, true, true, summary_of({0.8, 1.5}, {1, 1})},
      {"soft", 2, false, false, summary_of({1.2, 9.0}, {1, kNaN})}};
  const auto figs = boxdem::report::campaign_figures(campaign, runs);
  const Figure* f = find(figs, "fig10_settlement");
  ASSERT_NE(f, nullptr);
  ASSERT_EQ(f->series.size(), 3u);
  EXPECT_EQ(f->series[2].label, "soft mean");
  EXPECT_EQ(f->series[2].y, (std::vector<double>{1.0, 1.5}));
  EXPECT_EQ(f->series[2].y_err, (std::vector<double>{0.2, 0.0}));
  EXPECT_EQ(f->series[1].label, "soft seed 2 (invalid, excluded)");
  EXPECT_EQ(f->series[1].colour, "#999999");
  ASSERT_EQ(f->notes.size(), 1u);
  EXPECT_NE(f->notes[0].find("soft seed 2"), std::string::npos);
  EXPECT_NE(boxdem::report::render_svg(*f).find("<path"), std::string::npos);  // the error bar
}

TEST(ReportCli, SummaryTableCsvAndPlot) {
  const fs::path dir = temp_dir("boxdem_report_cli");
  std::ofstream(dir / "s.json") << summary_of({0.5, 0.75}, {120.25, kNaN}).dump();
  CliRun t = run("summary --table " + (dir / "s.json").string());
  EXPECT_EQ(t.code, 0) << t.out;
  EXPECT_NE(t.out.find("settle mm"), std::string::npos);
  CliRun c = run("summary --csv - < " + (dir / "s.json").string());
  EXPECT_EQ(c.code, 0) << c.out;
  EXPECT_EQ(c.out.rfind("cycle,", 0), 0u) << c.out;
  EXPECT_EQ(run("summary --tabel x.json").code, 2);
  std::ofstream(dir / "bad.json") << "{\"no\": 1}";
  CliRun bad = run("summary --table " + (dir / "bad.json").string());
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.out.find("no \"cycles\""), std::string::npos) << bad.out;

  {
    auto f = boxdem::io::File::create(dir / "pad.h5");
    f.set_attr("kind", "pad-test");
    auto g = f.create_group("compression");
    g.write("displacement_m", std::vector<double>{0, 1e-3}, "m");
    g.write("stress_Pa", std::vector<double>{0, 1e5}, "Pa");
  }
  CliRun p = run("plot " + (dir / "pad.h5").string() + " -o " + (dir / "figs").string());
  EXPECT_EQ(p.code, 0) << p.out;
  EXPECT_TRUE(fs::exists(dir / "figs" / "fig08_pad_curve.svg"));
  EXPECT_TRUE(fs::exists(dir / "figs" / "index.html"));
  CliRun noout = run("plot " + (dir / "pad.h5").string());
  EXPECT_EQ(noout.code, 2);
  EXPECT_NE(noout.out.find("-o DIR is required"), std::string::npos);
  CliRun labels = run("plot a.h5 b.h5 --label x -o " + (dir / "f2").string());
  EXPECT_EQ(labels.code, 2);
  EXPECT_NE(labels.out.find("1 --label for 2 files"), std::string::npos);
  CliRun missing = run("plot " + (dir / "nope.h5").string() + " -o " + (dir / "f3").string());
  EXPECT_EQ(missing.code, 1);
  EXPECT_NE(missing.out.find("cannot read"), std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
