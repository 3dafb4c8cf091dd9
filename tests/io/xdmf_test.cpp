// XDMF sidecars: well-formed XML (parsed by Python's xml.etree), the structure ParaView's legacy
// reader expects, and every HDF5 reference naming an existing dataset of the stated shape.
#include "solver/io/xdmf.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "solver/core/types.hpp"
#include "tests/io/io_test_util.hpp"

namespace boxdem::io {
namespace {

using test::TempDir;

// Prints one line per HDF5 DataItem: "<file>|<path>|<dims>|<NumberType>|<Precision>", and one
// per grid and attribute, after checking the structure.
constexpr const char* kParseScript = R"PY(
import sys
import xml.etree.ElementTree as ET

root = ET.parse(sys.argv[1]).getroot()
assert root.tag == "Xdmf" and root.get("Version") == "2.0"
domain = root.find("Domain")
for coll in domain.findall("Grid"):
    assert coll.get("GridType") == "Collection" and coll.get("CollectionType") == "Temporal"
    for grid in coll.findall("Grid"):
        topo = grid.find("Topology")
        geo = grid.find("Geometry")
        assert geo.get("GeometryType") == "XYZ"
        n = int(topo.get("NumberOfElements"))
        kind = topo.get("TopologyType")
        if kind == "Polyvertex":
            assert topo.find("DataItem") is None and topo.get("NodesPerElement") == "1"
        else:
            assert kind == "Polyline" and topo.get("NodesPerElement") == "2"
            assert topo.find("DataItem").get("Dimensions") == "%d 2" % n
        print("GRID|%s|%s|%s|%d" % (coll.get("Name"), grid.get("Name"), kind, n))
        print("TIME|%s" % grid.find("Time").get("Value"))
        for a in grid.findall("Attribute"):
            print("ATTR|%s|%s|%s" % (a.get("Name"), a.get("AttributeType"), a.get("Center")))
for item in root.iter("DataItem"):
    assert item.get("Format") == "HDF"
    fname, path = item.text.strip().split(":", 1)
    print("ITEM|%s|%s|%s|%s|%s" % (fname, path, item.get("Dimensions"), item.get("NumberType"),
                                   item.get("Precision")))
)PY";

std::vector<std::vector<std::string>> parse_lines(const std::string& out) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(out);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> fields;
    std::size_t pos = 0, bar;
    while ((bar = line.find('|', pos)) != std::string::npos) {
      fields.push_back(line.substr(pos, bar - pos));
      pos = bar + 1;
    }
    fields.push_back(line.substr(pos));
    rows.push_back(std::move(fields));
  }
  return rows;
}

// Writes two particle snapshots and one contact network into `path`.
XdmfSeries write_snapshots(const std::filesystem::path& path) {
  AtomicFile out(path);
  File& f = out.file();
  XdmfSeries s;
  for (int k = 0; k < 2; ++k) {
    const std::string g = "snapshots/" + std::to_string(k);
    const std::size_t n = 5 + k;
    std::vector<Vec3> pos, vel;
    std::vector<double> r;
    std::vector<std::uint64_t> id;
    for (std::size_t i = 0; i < n; ++i) {
      pos.emplace_back(0.01 * i, 0.02 * i, 0.1 + k);
      vel.emplace_back(0, 0, -1.0 * i);
      r.push_back(0.02);
      id.push_back(i);
    }
    f.write(g + "/positions", pos, "m");
    f.write(g + "/velocity", vel, "m/s");
    f.write(g + "/radius", r, "m");
    f.write(g + "/clump_id", id, "index");
    s.particles.push_back(
        {.time = 0.1 * k + 1.0 / 3.0,
         .positions = "/" + g + "/positions",
         .radii = g + "/radius",
         .fields = {{"velocity", g + "/velocity"}, {"clump <id> & \"name\"", g + "/clump_id"}}});
  }
  f.write("contacts/last_max/points", std::vector<Vec3>{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}}, "m");
  f.write("contacts/last_max/lines", std::vector<std::int64_t>{0, 1, 1, 2}, 2, "index");
  f.write("contacts/last_max/fn", std::vector<double>{10.0, 250.0}, "N");
  f.write("contacts/last_max/force", std::vector<Vec3>{{0, 0, 10}, {0, 0, 250}}, "N");
  s.contacts.push_back({.time = 5.0,
                        .points = "contacts/last_max/points",
                        .connectivity = "contacts/last_max/lines",
                        .force_magnitude = "contacts/last_max/fn",
                        .fields = {{"force", "contacts/last_max/force"}}});
  out.commit();
  return s;
}

TEST(Xdmf, WellFormedAndReferencesExistingDatasets) {
  TempDir dir;
  if (!test::have_system_python()) GTEST_SKIP() << "no " << test::kSystemPython;
  const auto h5 = dir / "results.h5";
  const XdmfSeries series = write_snapshots(h5);
  const auto xdmf = dir / "results.xdmf";
  write_xdmf(xdmf, h5, series);
  EXPECT_EQ(dir.listing(), (std::vector<std::string>{"results.h5", "results.xdmf"}));

  const test::ProcessResult r = test::run_python(dir.path(), kParseScript, {xdmf.string()});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto rows = parse_lines(r.output);
  File f = File::open(h5);
  int items = 0, grids = 0;
  std::vector<std::string> attrs, times;
  for (const auto& row : rows) {
    if (row[0] == "ITEM") {
      ++items;
      ASSERT_EQ(row.size(), 6u);
      EXPECT_EQ(row[1], "results.h5");  // relative to the sidecar
      ASSERT_TRUE(f.is_dataset(row[2])) << row[2];
      const Dataset d = f.open_dataset(row[2]);
      std::string dims;
      for (auto x : d.shape()) dims += (dims.empty() ? "" : " ") + std::to_string(x);
      EXPECT_EQ(row[3], dims) << row[2];
      const DType t = d.dtype();
      if (t == DType::kFloat64) {
        EXPECT_EQ(row[4] + row[5], "Float8") << row[2];
      } else {
        EXPECT_EQ(row[4] + row[5], "Int8") << row[2];
      }
    } else if (row[0] == "GRID") {
      ++grids;
    } else if (row[0] == "ATTR") {
      attrs.push_back(row[1] + "/" + row[2] + "/" + row[3]);
    } else if (row[0] == "TIME") {
      times.push_back(row[1]);
    }
  }
  EXPECT_EQ(grids, 3);
  EXPECT_EQ(items, 2 * 4 + 4);
  EXPECT_EQ(attrs,
            (std::vector<std::string>{
                "radius/Scalar/Node", "velocity/Vector/Node",
                "clump <id> & \"name\"/Scalar/Node",  // escaped in XML, intact once parsed
                "radius/Scalar/Node", "velocity/Vector/Node", "clump <id> & \"name\"/Scalar/Node",
                "force_magnitude/Scalar/Cell", "force/Vector/Cell"}));
  ASSERT_EQ(times.size(), 3u);
  EXPECT_EQ(std::stod(times[1]), 0.1 + 1.0 / 3.0);  // round-trips exactly
  EXPECT_EQ(times[2], "5");
}

TEST(Xdmf, ReferenceIsRelativeToTheSidecar) {
  TempDir dir;
  const auto h5 = dir / "results.h5";
  const XdmfSeries series = write_snapshots(h5);
  std::filesystem::create_directory(dir / "viz");
  write_xdmf(dir / "viz" / "particles.xdmf", h5, series);
  std::ifstream in(dir / "viz" / "particles.xdmf");
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_NE(text.str().find(">../results.h5:/snapshots/0/positions<"), std::string::npos)
      << text.str();
}

TEST(Xdmf, RejectsMissingOrMisshapenDatasets) {
  TempDir dir;
  const auto h5 = dir / "results.h5";
  XdmfSeries series = write_snapshots(h5);
  File f = File::open(h5);
  EXPECT_NO_THROW(xdmf_document(f, "results.h5", series));

  XdmfSeries missing = series;
  missing.particles[0].radii = "snapshots/0/nope";
  EXPECT_THROW(xdmf_document(f, "results.h5", missing), H5Error);

  XdmfSeries wrong_rows = series;
  wrong_rows.particles[0].radii = "snapshots/1/radius";  // 6 radii for 5 particles
  EXPECT_THROW(xdmf_document(f, "results.h5", wrong_rows), H5Error);

  XdmfSeries not_vec3 = series;
  not_vec3.particles[0].positions = "contacts/last_max/lines";
  EXPECT_THROW(xdmf_document(f, "results.h5", not_vec3), H5Error);

  XdmfSeries float_conn = series;
  float_conn.contacts[0].connectivity = "contacts/last_max/force";
  EXPECT_THROW(xdmf_document(f, "results.h5", float_conn), H5Error);

  XdmfSeries duplicate = series;
  duplicate.particles[0].fields.push_back({"radius", "snapshots/0/radius"});
  EXPECT_THROW(xdmf_document(f, "results.h5", duplicate), std::invalid_argument);

  EXPECT_THROW(xdmf_document(f, "c:results.h5", series), std::invalid_argument);
  EXPECT_THROW(write_xdmf(dir / "x.xdmf", dir / "absent.h5", series), H5Error);
  EXPECT_FALSE(std::filesystem::exists(dir / "x.xdmf"));
}

// Prints one line per cuboid grid: "<name>|<time or ->|<24 corner coordinates>", after checking
// that it is one hexahedron 0..7 whose corners follow the XDMF/VTK order (positive volume).
constexpr const char* kCuboidScript = R"PY(
import sys
import xml.etree.ElementTree as ET

def cuboid(grid):
    topo = grid.find("Topology")
    assert topo.get("TopologyType") == "Hexahedron" and topo.get("NumberOfElements") == "1"
    conn = topo.find("DataItem")
    assert conn.get("Format") == "XML" and conn.get("Dimensions") == "1 8"
    assert conn.text.split() == [str(i) for i in range(8)]
    geo = grid.find("Geometry/DataItem")
    assert geo.get("Format") == "XML" and geo.get("Dimensions") == "8 3"
    c = [float(v) for v in geo.text.split()]
    p = [c[3 * i:3 * i + 3] for i in range(8)]
    d = lambda a, b: [b[k] - a[k] for k in range(3)]
    u, v, w = d(p[0], p[1]), d(p[0], p[3]), d(p[0], p[4])
    n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    assert sum(n[k] * w[k] for k in range(3)) > 0, "bottom face must turn towards the top"
    t = grid.find("Time")
    print("%s|%s|%s" % (grid.get("Name"), t.get("Value") if t is not None else "-",
                        " ".join(geo.text.split())))

domain = ET.parse(sys.argv[1]).getroot().find("Domain")
for grid in domain.findall("Grid"):
    if grid.get("Name") in ("particles", "contacts"):
        continue
    if grid.get("GridType") == "Collection":
        assert grid.get("CollectionType") == "Temporal"
        for g in grid.findall("Grid"):
            cuboid(g)
    else:
        cuboid(grid)
)PY";

TEST(Xdmf, CuboidsAreInlineHexahedra) {
  TempDir dir;
  if (!test::have_system_python()) GTEST_SKIP() << "no " << test::kSystemPython;
  const auto h5 = dir / "results.h5";
  XdmfSeries series = write_snapshots(h5);
  series.cuboids = {
      {"box", {{std::nullopt, {0, 0, 0}, {0.3, 0.7, 0.45}}}},
      {"sleeper",
       {{0.25, {0, 0.225, 0.3}, {0.3, 0.475, 0.45}}, {0.5, {0, 0.225, 0.29}, {0.3, 0.475, 0.44}}}}};
  const File f = File::open(h5);
  const auto xdmf = dir / "cuboids.xdmf";
  std::ofstream(xdmf) << xdmf_document(f, "results.h5", series);
  const test::ProcessResult r = test::run_python(dir.path(), kCuboidScript, {xdmf.string()});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output,
            "box|-|0 0 0 0.3 0 0 0.3 0.7 0 0 0.7 0 0 0 0.45 0.3 0 0.45 0.3 0.7 0.45 0 0.7 0.45\n"
            "sleeper_0|0.25|0 0.225 0.3 0.3 0.225 0.3 0.3 0.475 0.3 0 0.475 0.3 "
            "0 0.225 0.45 0.3 0.225 0.45 0.3 0.475 0.45 0 0.475 0.45\n"
            "sleeper_1|0.5|0 0.225 0.29 0.3 0.225 0.29 0.3 0.475 0.29 0 0.475 0.29 "
            "0 0.225 0.44 0.3 0.225 0.44 0.3 0.475 0.44 0 0.475 0.44\n");

  const auto refused = [&](XdmfSeries s) {
    EXPECT_THROW(xdmf_document(f, "results.h5", s), std::invalid_argument);
  };
  XdmfSeries bad = series;
  bad.cuboids[1].snapshots[1].time.reset();  // an untimed snapshot among timed ones
  refused(bad);
  bad = series;
  bad.cuboids[0].snapshots.push_back(bad.cuboids[0].snapshots[0]);  // two untimed
  refused(bad);
  bad = series;
  bad.cuboids[0].snapshots.clear();
  refused(bad);
  bad = series;
  bad.cuboids[0].snapshots[0].hi[2] = -1.0;  // lo above hi
  refused(bad);
  bad = series;
  bad.cuboids[0].snapshots[0].lo[0] = std::nan("");
  refused(bad);
  bad = series;
  bad.cuboids[1].name = "box";
  refused(bad);
  bad = series;
  bad.cuboids[1].name = "particles";
  refused(bad);
}

TEST(Xdmf, Escape) {
  EXPECT_EQ(xml_escape("a<b>&\"c'"), "a&lt;b&gt;&amp;&quot;c&apos;");
  EXPECT_EQ(xml_escape("Ω ok"), "Ω ok");
  EXPECT_THROW(xml_escape(std::string("a\x01", 2)), std::invalid_argument);
}

}  // namespace
}  // namespace boxdem::io
