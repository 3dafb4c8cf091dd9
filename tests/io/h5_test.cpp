// Round trips through the HDF5 layer: every element type and shape, units, attributes, JSON
// text, groups, extendable series, and the errors (which must name the file and object).
#include "solver/io/h5.hpp"

#include <gtest/gtest.h>

#include <array>
#include <limits>
#include <nlohmann/json.hpp>
#include <thread>

#include "solver/core/types.hpp"
#include "tests/io/io_test_util.hpp"

namespace boxdem::io {
namespace {

using test::TempDir;

template <class T>
std::vector<T> sample_values(std::size_t n) {
  std::vector<T> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = static_cast<T>(i * 7 % 251);
  if (n >= 2) {
    v[0] = std::numeric_limits<T>::max();
    v[1] = std::numeric_limits<T>::lowest();
  }
  return v;
}

template <class T>
class TypedRoundTrip : public ::testing::Test {};
using ElementTypes =
    ::testing::Types<double, std::int32_t, std::int64_t, std::uint8_t, std::uint64_t>;
TYPED_TEST_SUITE(TypedRoundTrip, ElementTypes);

TYPED_TEST(TypedRoundTrip, OneAndTwoDimensions) {
  using T = TypeParam;
  TempDir dir;
  const auto path = dir / "t.h5";
  const std::vector<T> v1 = sample_values<T>(17);
  const std::vector<T> v2 = sample_values<T>(12);
  {
    File f = File::create(path);
    f.write("a/one", v1, "1");
    f.write("a/two", v2, 3, "m");
    f.write("a/empty1", std::vector<T>{}, "1");
    f.write("a/empty2", std::vector<T>{}, 4, "1");
    f.write("a/zipped", v2, 4, "N", Storage{.gzip = 6, .chunk_rows = 2});
    f.close();
  }
  File f = File::open(path);
  const Array<T> one = f.read<T>("a/one");
  EXPECT_EQ(one.data, v1);
  EXPECT_EQ(one.shape, (std::vector<std::uint64_t>{17}));
  const Array<T> two = f.read<T>("a/two");
  EXPECT_EQ(two.data, v2);
  EXPECT_EQ(two.shape, (std::vector<std::uint64_t>{4, 3}));
  EXPECT_EQ(two(1, 2), v2[5]);  // row-major
  EXPECT_TRUE(f.read<T>("a/empty1").data.empty());
  EXPECT_EQ(f.read<T>("a/empty2").shape, (std::vector<std::uint64_t>{0, 4}));
  EXPECT_EQ(f.read<T>("a/zipped").data, v2);
  EXPECT_EQ(f.open_dataset("a/one").dtype(), dtype_of<T>);
  EXPECT_EQ(f.open_dataset("a/one").unit(), "1");
  EXPECT_EQ(f.open_dataset("a/two").unit(), "m");
  EXPECT_EQ(f.open_dataset("a/zipped").unit(), "N");
}

TEST(H5, EigenMatricesKeepElementPositions) {
  TempDir dir;
  const auto path = dir / "e.h5";
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> rm(4, 3);
  Eigen::MatrixXd cm(2, 5);  // column-major: must not come out transposed
  for (int i = 0; i < rm.rows(); ++i)
    for (int j = 0; j < 3; ++j) rm(i, j) = 10 * i + j;
  for (int i = 0; i < cm.rows(); ++i)
    for (int j = 0; j < cm.cols(); ++j) cm(i, j) = 100 * i + j;
  const Eigen::VectorXi ids = Eigen::VectorXi::LinSpaced(6, 0, 5);
  const std::vector<Vec3> pos = {Vec3(1, 2, 3), Vec3(4, 5, 6)};
  {
    File f = File::create(path);
    f.write("rm", rm, "m");
    f.write("cm", cm, "m");
    f.write("ids", ids, "index");
    f.write("block", rm.topRows(2), "m");  // an expression, not a plain matrix
    f.write("pos", pos, "m");
  }
  File f = File::open(path);
  const Array<double> a = f.read<double>("rm");
  ASSERT_EQ(a.shape, (std::vector<std::uint64_t>{4, 3}));
  EXPECT_EQ(a(3, 1), 31.0);
  const Array<double> b = f.read<double>("cm");
  ASSERT_EQ(b.shape, (std::vector<std::uint64_t>{2, 5}));
  EXPECT_EQ(b(1, 4), 104.0);
  EXPECT_EQ(b(0, 3), 3.0);
  const Array<std::int32_t> c = f.read<std::int32_t>("ids");
  EXPECT_EQ(c.shape, (std::vector<std::uint64_t>{6}));
  EXPECT_EQ(c.data[5], 5);
  EXPECT_EQ(f.read<double>("block").shape, (std::vector<std::uint64_t>{2, 3}));
  const Array<double> p = f.read<double>("pos");
  EXPECT_EQ(p.shape, (std::vector<std::uint64_t>{2, 3}));
  EXPECT_EQ(p.data, (std::vector<double>{1, 2, 3, 4, 5, 6}));
}

TEST(H5, UnitIsRequired) {
  TempDir dir;
  File f = File::create(dir / "u.h5");
  const std::vector<double> v{1, 2};
  EXPECT_THROW(f.write("x", v, ""), std::invalid_argument);
  EXPECT_THROW(f.create_series<double>("s", 0, ""), std::invalid_argument);
  EXPECT_FALSE(f.exists("x"));
  EXPECT_FALSE(f.exists("s"));
  EXPECT_THROW(f.write("bad", v, 3, "1"), std::invalid_argument);  // 2 values are not rows of 3
}

// Walks the whole file: every numeric dataset has a non-empty unit.
void expect_units_everywhere(const Group& g, int& numeric) {
  for (const std::string& name : g.members()) {
    if (g.is_group(name)) {
      expect_units_everywhere(g.open_group(name), numeric);
      continue;
    }
    const Dataset d = g.open_dataset(name);
    if (d.is_string()) continue;
    ++numeric;
    ASSERT_TRUE(d.has_attr("unit")) << d.path();
    EXPECT_FALSE(d.unit().empty()) << d.path();
  }
}

TEST(H5, EveryNumericDatasetCarriesAUnit) {
  TempDir dir;
  const auto path = dir / "units.h5";
  {
    File f = File::create(path);
    f.write("observables/sleeper/displacement", std::vector<double>{0, 1e-3}, "m");
    f.write("observables/sleeper/force", std::vector<double>{3e3, 4e4}, "N");
    f.write("counts/broken", std::vector<std::uint64_t>{0, 2}, "count");
    Dataset s = f.create_series<double>("series/t", 0, "s");
    s.append(0.5);
    f.write_string("spec", R"({"a":1})");
  }
  File f = File::open(path);
  int numeric = 0;
  expect_units_everywhere(f, numeric);
  EXPECT_EQ(numeric, 4);
}

TEST(H5, Attributes) {
  TempDir dir;
  const auto path = dir / "attrs.h5";
  {
    File f = File::create(path);
    f.set_attr("name", "box test");
    f.set_attr("pi", 3.14159);
    f.set_attr("big", std::numeric_limits<std::int64_t>::max());
    f.set_attr("small", std::numeric_limits<std::int64_t>::min());
    f.set_attr("cycles", 15);  // plain int
    f.set_attr("seed", std::uint64_t{42});
    f.set_attr("gravity", std::vector<double>{0, 0, -9.81});
    f.set_attr("none", std::vector<double>{});
    f.set_attr("replaced", "first");
    f.set_attr("replaced", 2.0);  // attributes are state: replacing is allowed, even the type
    EXPECT_THROW(f.set_attr("huge", std::numeric_limits<std::uint64_t>::max()),
                 std::invalid_argument);
    Dataset d = f.write("g/d", std::vector<double>{1}, "m");
    d.set_attr("description", "sleeper settlement");
  }
  File f = File::open(path);
  EXPECT_EQ(f.attr_string("name"), "box test");
  EXPECT_DOUBLE_EQ(f.attr_double("pi"), 3.14159);
  EXPECT_EQ(f.attr_int64("big"), std::numeric_limits<std::int64_t>::max());
  EXPECT_EQ(f.attr_int64("small"), std::numeric_limits<std::int64_t>::min());
  EXPECT_EQ(f.attr_int64("cycles"), 15);
  EXPECT_EQ(f.attr_int64("seed"), 42);
  EXPECT_EQ(f.attr_doubles("gravity"), (std::vector<double>{0, 0, -9.81}));
  EXPECT_TRUE(f.attr_doubles("none").empty());
  EXPECT_DOUBLE_EQ(f.attr_double("replaced"), 2.0);
  EXPECT_TRUE(f.has_attr("name"));
  EXPECT_FALSE(f.has_attr("nope"));
  EXPECT_EQ(f.attr_names(), (std::vector<std::string>{"big", "cycles", "gravity", "name", "none",
                                                      "pi", "replaced", "seed", "small"}));
  EXPECT_EQ(f.open_dataset("g/d").attr_string("description"), "sleeper settlement");
  EXPECT_EQ(f.open_dataset("g/d").attr_names(), (std::vector<std::string>{"description", "unit"}));
  // Type mismatches are errors, not conversions.
  EXPECT_THROW(f.attr_double("name"), H5Error);
  EXPECT_THROW(f.attr_int64("pi"), H5Error);
  EXPECT_THROW(f.attr_string("pi"), H5Error);
  EXPECT_THROW(f.attr_double("gravity"), H5Error);
  try {
    f.attr_string("nope");
    FAIL();
  } catch (const H5Error& e) {
    EXPECT_NE(std::string(e.what()).find("attrs.h5:/@nope"), std::string::npos) << e.what();
  }
}

TEST(H5, JsonTextInAttributesAndDatasets) {
  TempDir dir;
  const auto path = dir / "json.h5";
  nlohmann::json spec = {{"name", "pad \"soft\" <test> & more"},
                         {"unicode", "Ω ≈ 28 GPa, ü"},
                         {"nested", {{"cycles", 15}, {"f", 3.0}, {"list", {1, 2, 3}}}},
                         {"text", "line1\nline2\ttab"}};
  std::string big(200000, 'x');  // well above HDF5's 64 KiB limit for compact attribute data
  {
    File f = File::create(path);
    f.set_attr("spec", spec.dump());
    f.write_string("spec", spec.dump(2));
    f.write_string("docs/empty", "");
    f.set_attr("big", big);
    f.write_string("big", big);
  }
  File f = File::open(path);
  EXPECT_EQ(nlohmann::json::parse(f.attr_string("spec")), spec);
  EXPECT_EQ(nlohmann::json::parse(f.read_string("spec")), spec);
  EXPECT_EQ(f.read_string("docs/empty"), "");
  EXPECT_EQ(f.attr_string("big"), big);
  EXPECT_EQ(f.read_string("big"), big);
  EXPECT_TRUE(f.open_dataset("spec").is_string());
  EXPECT_FALSE(f.open_dataset("spec").has_attr("unit"));
  EXPECT_THROW(f.read<double>("spec"), H5Error);
}

TEST(H5, GroupsAndExistence) {
  TempDir dir;
  File f = File::create(dir / "g.h5");
  Group d = f.create_group("observables/sleeper/displacement");
  EXPECT_EQ(d.path(), "/observables/sleeper/displacement");
  EXPECT_TRUE(f.exists("observables"));
  EXPECT_TRUE(f.exists("observables/sleeper"));
  EXPECT_TRUE(f.exists("/observables/sleeper/displacement"));
  EXPECT_TRUE(f.exists("/"));
  EXPECT_TRUE(f.is_group("observables/sleeper"));
  EXPECT_FALSE(f.exists("observables/pad"));
  EXPECT_FALSE(f.exists("missing/deeper/still"));
  EXPECT_THROW(f.create_group("observables/sleeper"), H5Error);
  Group again = f.require_group("observables/sleeper");
  EXPECT_EQ(again.path(), "/observables/sleeper");
  Group walls = f.require_group("observables/walls");
  walls.write("bottom", std::vector<double>{1, 2}, "N");
  EXPECT_TRUE(f.is_dataset("observables/walls/bottom"));
  EXPECT_FALSE(f.is_group("observables/walls/bottom"));
  EXPECT_FALSE(f.exists("observables/walls/bottom/x"));  // a dataset has no children
  EXPECT_THROW(f.require_group("observables/walls/bottom"), H5Error);
  walls.write("side", std::vector<double>{1}, "N");
  walls.write("a_first", std::vector<double>{1}, "N");
  EXPECT_EQ(walls.members(), (std::vector<std::string>{"a_first", "bottom", "side"}));
  EXPECT_EQ(f.members(), (std::vector<std::string>{"observables"}));
  EXPECT_EQ(f.open_group("observables").members(), (std::vector<std::string>{"sleeper", "walls"}));
  // A relative path from a subgroup and an absolute one name the same dataset.
  EXPECT_EQ(walls.read<double>("bottom").data, f.read<double>("/observables/walls/bottom").data);
}

TEST(H5, ExtendableSeries) {
  TempDir dir;
  const auto path = dir / "series.h5";
  {
    File f = File::create(path);
    Dataset t = f.create_series<double>("observables/time", 0, "s");
    Dataset fd = f.create_series<double>("observables/force_disp", 2, "1",
                                         Storage{.gzip = 4, .chunk_rows = 8});
    Dataset n = f.create_series<std::int64_t>("observables/contacts", 3, "count");
    EXPECT_TRUE(t.extendable());
    EXPECT_EQ(t.rows(), 0u);
    for (int i = 0; i < 100; ++i) {
      t.append(i * 0.01);
      fd.append(std::array<double, 2>{1.0 * i, -1.0 * i});
    }
    n.append(std::vector<std::int64_t>{1, 2, 3, 4, 5, 6});  // two rows at once
    n.append(std::vector<std::int64_t>{});                  // nothing
    t.flush();
    EXPECT_EQ(fd.shape(), (std::vector<std::uint64_t>{100, 2}));
    EXPECT_THROW(t.append(std::int64_t{1}), H5Error);                // wrong type
    EXPECT_THROW(fd.append(std::vector<double>{1, 2, 3}), H5Error);  // not whole rows
    Dataset fixed = f.write("fixed", std::vector<double>{1}, "m");
    EXPECT_FALSE(fixed.extendable());
    EXPECT_THROW(fixed.append(2.0), H5Error);
  }
  {
    // A resumed run appends to the series it left behind.
    File f = File::open(path, File::Access::kReadWrite);
    Dataset t = f.open_dataset("observables/time");
    t.append(std::vector<double>{1.0, 1.01});
    Dataset n = f.open_dataset("observables/contacts");
    n.append(std::array<std::int64_t, 3>{7, 8, 9});
  }
  File f = File::open(path);
  const Array<double> t = f.read<double>("observables/time");
  ASSERT_EQ(t.shape, (std::vector<std::uint64_t>{102}));
  EXPECT_DOUBLE_EQ(t.data[99], 0.99);
  EXPECT_DOUBLE_EQ(t.data[101], 1.01);
  const Array<double> fd = f.read<double>("observables/force_disp");
  EXPECT_EQ(fd(42, 0), 42.0);
  EXPECT_EQ(fd(42, 1), -42.0);
  const Array<std::int64_t> n = f.read<std::int64_t>("observables/contacts");
  EXPECT_EQ(n.data, (std::vector<std::int64_t>{1, 2, 3, 4, 5, 6, 7, 8, 9}));
  EXPECT_EQ(f.open_dataset("observables/force_disp").unit(), "1");
}

TEST(H5, ReadsWidenButNeverNarrow) {
  TempDir dir;
  File f = File::create(dir / "w.h5");
  f.write("i32", std::vector<std::int32_t>{-5, 7}, "1");
  f.write("u8", std::vector<std::uint8_t>{250, 3}, "1");
  f.write("i64", std::vector<std::int64_t>{1}, "1");
  f.write("u64", std::vector<std::uint64_t>{1}, "1");
  f.write("f64", std::vector<double>{0.5}, "1");
  EXPECT_EQ(f.read<std::int64_t>("i32").data, (std::vector<std::int64_t>{-5, 7}));
  EXPECT_EQ(f.read<std::int32_t>("u8").data, (std::vector<std::int32_t>{250, 3}));
  EXPECT_EQ(f.read<std::uint64_t>("u8").data, (std::vector<std::uint64_t>{250, 3}));
  EXPECT_THROW(f.read<std::int32_t>("i64"), H5Error);
  EXPECT_THROW(f.read<std::int64_t>("u64"), H5Error);
  EXPECT_THROW(f.read<std::uint64_t>("i32"), H5Error);
  EXPECT_THROW(f.read<std::int64_t>("f64"), H5Error);
  EXPECT_THROW(f.read<double>("i32"), H5Error);
}

TEST(H5, ErrorsNameFileAndObjectAndPrintNothing) {
  TempDir dir;
  const auto path = dir / "err.h5";
  {
    File f = File::create(path);
    f.write("grp/x", std::vector<double>{1}, "m");
  }
  ::testing::internal::CaptureStderr();
  std::string missing_file, missing_ds, duplicate, read_only;
  try {
    File::open(dir / "nope.h5");
  } catch (const H5Error& e) {
    missing_file = e.what();
  }
  File f = File::open(path);
  try {
    f.open_dataset("grp/missing");
  } catch (const H5Error& e) {
    missing_ds = e.what();
  }
  try {
    f.write("grp/y", std::vector<double>{1}, "m");
  } catch (const H5Error& e) {
    read_only = e.what();
  }
  f.close();
  File rw = File::open(path, File::Access::kReadWrite);
  try {
    rw.write("grp/x", std::vector<double>{2}, "m");
  } catch (const H5Error& e) {
    duplicate = e.what();
  }
  const std::string printed = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(printed, "") << "HDF5 printed its error stack";
  EXPECT_NE(missing_file.find("nope.h5"), std::string::npos) << missing_file;
  EXPECT_NE(missing_ds.find("err.h5:/grp/missing"), std::string::npos) << missing_ds;
  EXPECT_NE(read_only.find("err.h5:/grp/y"), std::string::npos) << read_only;
  EXPECT_NE(duplicate.find("err.h5:/grp/x"), std::string::npos) << duplicate;
  EXPECT_EQ(rw.read<double>("grp/x").data, (std::vector<double>{1}));  // untouched
}

TEST(H5, ClosingAFileClosesWhatWasOpenedThroughIt) {
  TempDir dir;
  const auto path = dir / "c.h5";
  File f = File::create(path);
  Dataset s = f.create_series<double>("s", 0, "s");
  s.append(1.0);
  f.close();
  EXPECT_FALSE(f.is_open());
  EXPECT_THROW(s.append(2.0), H5Error);  // the handle died with its file
  File again = File::open(path);
  EXPECT_EQ(again.read<double>("s").data, (std::vector<double>{1.0}));
}

TEST(H5, FilesOnSeveralThreads) {
  // The C API serialises on one lock in Debian's thread-safe build; separate files from
  // separate threads must simply work (as worker threads writing their own outputs will).
  TempDir dir;
  std::vector<std::thread> threads;
  std::vector<int> ok(4, 0);
  for (int k = 0; k < 4; ++k) {
    threads.emplace_back([&, k] {
      const auto p = dir / std::string("t").append(std::to_string(k)).append(".h5");
      {
        File f = File::create(p);
        Dataset s = f.create_series<double>("x", 0, "1");
        for (int i = 0; i < 200; ++i) s.append(k * 1000.0 + i);
      }
      File f = File::open(p);
      const auto a = f.read<double>("x");
      ok[k] = a.data.size() == 200 && a.data[199] == k * 1000.0 + 199;
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(ok, (std::vector<int>{1, 1, 1, 1}));
}

}  // namespace
}  // namespace boxdem::io
