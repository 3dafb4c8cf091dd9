// XDMF 2 sidecar generation (xdmf.hpp). Plain string building: the documents are small and flat,
// and an XML library would add a dependency for nothing.
#include "solver/io/xdmf.hpp"

#include <charconv>
#include <cmath>
#include <set>
#include <stdexcept>

namespace boxdem::io {
namespace {

std::string format_double(double v) {
  // Shortest text that reads back as the same double, so ParaView's time values match the file.
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string absolute_h5_path(std::string_view p) {
  if (!p.empty() && p.front() == '/') return std::string(p);
  std::string out = "/";  // appended: see dimensions() below on GCC 12's -Wrestrict
  return out.append(p);
}

// What the XML needs to know about one referenced dataset.
struct ArrayInfo {
  std::string path;  // absolute HDF5 path
  std::vector<std::uint64_t> shape;
  DType dtype = DType::kFloat64;

  std::uint64_t rows() const { return shape.empty() ? 1 : shape[0]; }
  std::uint64_t cols() const { return shape.size() < 2 ? 1 : shape[1]; }
};

ArrayInfo inspect(const Group& h5, const std::string& dataset, const std::string& role) {
  if (dataset.empty()) throw std::invalid_argument("XDMF " + role + ": no dataset given");
  ArrayInfo a;
  a.path = absolute_h5_path(dataset);
  if (!h5.is_dataset(a.path)) {
    throw H5Error("XDMF " + role + ": no dataset '" + h5.file_name() + ":" + a.path + "'");
  }
  const Dataset ds = h5.open_dataset(a.path);
  a.shape = ds.shape();
  a.dtype = ds.dtype();
  if (a.shape.empty() || a.shape.size() > 2) {
    throw H5Error("XDMF " + role + ": '" + h5.file_name() + ":" + a.path + "' must be 1-D or 2-D");
  }
  return a;
}

[[noreturn]] void bad_shape(const Group& h5, const ArrayInfo& a, const std::string& role,
                            const std::string& expected) {
  std::string got;
  for (std::size_t i = 0; i < a.shape.size(); ++i) {
    got += (i ? " x " : "") + std::to_string(a.shape[i]);
  }
  throw H5Error("XDMF " + role + ": '" + h5.file_name() + ":" + a.path + "' is " + got +
                ", expected " + expected);
}

// XDMF 2 number types. uint64 (ids, counts) is declared as Int 8: the legacy reader has no
// 64-bit unsigned type, and HDF5 converts on read, exact below 2^63.
std::string number_type(DType t) {
  switch (t) {
    case DType::kFloat64:
      return R"(NumberType="Float" Precision="8")";
    case DType::kInt32:
      return R"(NumberType="Int" Precision="4")";
    case DType::kInt64:
      return R"(NumberType="Int" Precision="8")";
    case DType::kUInt8:
      return R"(NumberType="UChar" Precision="1")";
    case DType::kUInt64:
      return R"(NumberType="Int" Precision="8")";
  }
  return {};
}

std::string dimensions(const ArrayInfo& a) {
  std::string d = std::to_string(a.shape[0]);
  // Appended rather than concatenated: GCC 12 at -O3 warns falsely (-Wrestrict, GCC bug 105329)
  // on " " + std::to_string(...).
  if (a.shape.size() == 2) d.append(" ").append(std::to_string(a.shape[1]));
  return d;
}

class Writer {
 public:
  Writer(const Group& h5, std::string_view ref) : h5_(h5), ref_(xml_escape(ref)) {}

  void data_item(const ArrayInfo& a, int indent) {
    line(indent, "<DataItem Dimensions=\"" + dimensions(a) + "\" " + number_type(a.dtype) +
                     " Format=\"HDF\">" + ref_ + ":" + xml_escape(a.path) + "</DataItem>");
  }

  void attribute(const std::string& name, const ArrayInfo& a, std::uint64_t n, const char* center,
                 const std::string& role, int indent) {
    if (a.rows() != n) bad_shape(h5_, a, role, std::to_string(n) + " rows");
    const char* type = nullptr;
    switch (a.cols()) {
      case 1:
        type = "Scalar";
        break;
      case 3:
        type = "Vector";
        break;
      case 6:
        type = "Tensor6";
        break;
      case 9:
        type = "Tensor";
        break;
      default:
        bad_shape(h5_, a, role, std::to_string(n) + " x 1, 3, 6 or 9");
    }
    line(indent, "<Attribute Name=\"" + xml_escape(name) + "\" AttributeType=\"" + type +
                     "\" Center=\"" + center + "\">");
    data_item(a, indent + 1);
    line(indent, "</Attribute>");
  }

  void fields(const std::vector<XdmfField>& fs, std::uint64_t n, const char* center,
              std::set<std::string> names, const std::string& role, int indent) {
    for (const XdmfField& f : fs) {
      if (f.name.empty()) throw std::invalid_argument("XDMF " + role + ": a field has no name");
      if (!names.insert(f.name).second) {
        throw std::invalid_argument("XDMF " + role + ": field name '" + f.name + "' repeats");
      }
      const std::string frole = role + " field '" + f.name + "'";
      attribute(f.name, inspect(h5_, f.dataset, frole), n, center, frole, indent);
    }
  }

  void particles(const ParticleSnapshot& s, std::size_t index, int indent) {
    const std::string role = "particle snapshot " + std::to_string(index);
    const ArrayInfo pos = inspect(h5_, s.positions, role + " positions");
    if (pos.shape.size() != 2 || pos.cols() != 3 || pos.dtype != DType::kFloat64) {
      bad_shape(h5_, pos, role + " positions", "n x 3 float64");
    }
    const ArrayInfo radii = inspect(h5_, s.radii, role + " radii");
    if (radii.cols() != 1 || radii.dtype != DType::kFloat64) {
      bad_shape(h5_, radii, role + " radii", "n float64");
    }
    const std::uint64_t n = pos.rows();
    line(indent, "<Grid Name=\"particles_" + std::to_string(index) + "\" GridType=\"Uniform\">");
    line(indent + 1, "<Time Value=\"" + format_double(s.time) + "\"/>");
    // No connectivity DataItem: for Polyvertex the reader numbers the points 0..n-1 itself.
    line(indent + 1, "<Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" +
                         std::to_string(n) + "\" NodesPerElement=\"1\"/>");
    line(indent + 1, "<Geometry GeometryType=\"XYZ\">");
    data_item(pos, indent + 2);
    line(indent + 1, "</Geometry>");
    attribute("radius", radii, n, "Node", role + " radii", indent + 1);
    fields(s.fields, n, "Node", {"radius"}, role, indent + 1);
    line(indent, "</Grid>");
  }

  void contacts(const ContactSnapshot& s, std::size_t index, int indent) {
    const std::string role = "contact snapshot " + std::to_string(index);
    const ArrayInfo pts = inspect(h5_, s.points, role + " points");
    if (pts.shape.size() != 2 || pts.cols() != 3 || pts.dtype != DType::kFloat64) {
      bad_shape(h5_, pts, role + " points", "m x 3 float64");
    }
    const ArrayInfo conn = inspect(h5_, s.connectivity, role + " connectivity");
    if (conn.shape.size() != 2 || conn.cols() != 2 ||
        (conn.dtype != DType::kInt32 && conn.dtype != DType::kInt64)) {
      bad_shape(h5_, conn, role + " connectivity", "l x 2 int32 or int64");
    }
    const ArrayInfo force = inspect(h5_, s.force_magnitude, role + " force_magnitude");
    if (force.cols() != 1 || force.dtype != DType::kFloat64) {
      bad_shape(h5_, force, role + " force_magnitude", "l float64");
    }
    const std::uint64_t l = conn.rows();
    line(indent, "<Grid Name=\"contacts_" + std::to_string(index) + "\" GridType=\"Uniform\">");
    line(indent + 1, "<Time Value=\"" + format_double(s.time) + "\"/>");
    line(indent + 1, "<Topology TopologyType=\"Polyline\" NumberOfElements=\"" + std::to_string(l) +
                         "\" NodesPerElement=\"2\">");
    data_item(conn, indent + 2);
    line(indent + 1, "</Topology>");
    line(indent + 1, "<Geometry GeometryType=\"XYZ\">");
    data_item(pts, indent + 2);
    line(indent + 1, "</Geometry>");
    attribute("force_magnitude", force, l, "Cell", role + " force_magnitude", indent + 1);
    fields(s.fields, l, "Cell", {"force_magnitude"}, role, indent + 1);
    line(indent, "</Grid>");
  }

  // One hexahedron, corners in the XDMF/VTK order: the bottom face (z = lo) counter-clockwise
  // seen from above, then the top face above it.
  void cuboid(const std::string& name, const CuboidSnapshot& c, int indent) {
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(c.lo[k]) || !std::isfinite(c.hi[k]) || c.lo[k] > c.hi[k]) {
        throw std::invalid_argument("XDMF cuboid '" + name + "': corners not finite or lo > hi");
      }
    }
    std::string corners;
    for (const int iz : {0, 1}) {
      for (const auto& [ix, iy] : {std::pair{0, 0}, {1, 0}, {1, 1}, {0, 1}}) {
        if (!corners.empty()) corners += ' ';
        corners.append(format_double(ix ? c.hi[0] : c.lo[0])).append(" ");
        corners.append(format_double(iy ? c.hi[1] : c.lo[1])).append(" ");
        corners.append(format_double(iz ? c.hi[2] : c.lo[2]));
      }
    }
    line(indent, "<Grid Name=\"" + xml_escape(name) + "\" GridType=\"Uniform\">");
    if (c.time) line(indent + 1, "<Time Value=\"" + format_double(*c.time) + "\"/>");
    line(indent + 1,
         R"(<Topology TopologyType="Hexahedron" NumberOfElements="1" NodesPerElement="8">)");
    line(indent + 2, R"(<DataItem Dimensions="1 8" NumberType="Int" Precision="4" Format="XML">)"
                     "0 1 2 3 4 5 6 7</DataItem>");
    line(indent + 1, "</Topology>");
    line(indent + 1, "<Geometry GeometryType=\"XYZ\">");
    line(indent + 2,
         R"(<DataItem Dimensions="8 3" NumberType="Float" Precision="8" Format="XML">)" + corners +
             "</DataItem>");
    line(indent + 1, "</Geometry>");
    line(indent, "</Grid>");
  }

  void cuboids(const CuboidBlock& b, int indent) {
    if (b.snapshots.empty()) {
      throw std::invalid_argument("XDMF cuboid block '" + b.name + "' has no snapshots");
    }
    const bool timed = b.snapshots[0].time.has_value();
    for (const CuboidSnapshot& c : b.snapshots) {
      // A grid without a time is shown at every time, so it cannot share a block with others.
      if (c.time.has_value() != timed || (!timed && b.snapshots.size() != 1)) {
        throw std::invalid_argument("XDMF cuboid block '" + b.name +
                                    "': an untimed snapshot must be the only one");
      }
    }
    if (!timed) {
      cuboid(b.name, b.snapshots[0], indent);
      return;
    }
    line(indent, "<Grid Name=\"" + xml_escape(b.name) +
                     R"(" GridType="Collection" CollectionType="Temporal">)");
    for (std::size_t i = 0; i < b.snapshots.size(); ++i) {
      cuboid(b.name + "_" + std::to_string(i), b.snapshots[i], indent + 1);
    }
    line(indent, "</Grid>");
  }

  void line(int indent, const std::string& text) {
    out_.append(static_cast<std::size_t>(indent) * 2, ' ');
    out_ += text;
    out_ += '\n';
  }

  std::string take() { return std::move(out_); }

 private:
  const Group& h5_;
  std::string ref_;
  std::string out_;
};

}  // namespace

std::string xml_escape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        // Control characters other than tab/newline are not allowed in XML 1.0 at all.
        if (static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\n' && c != '\r') {
          throw std::invalid_argument("control character in XML text");
        }
        out += c;
    }
  }
  return out;
}

std::string xdmf_document(const Group& h5, std::string_view h5_reference,
                          const XdmfSeries& series) {
  if (h5_reference.empty() || h5_reference.find(':') != std::string_view::npos) {
    // XDMF splits "file:/path" at the colon; there is no escape for one in the file name.
    throw std::invalid_argument("XDMF cannot reference HDF5 file '" + std::string(h5_reference) +
                                "' (empty or contains ':')");
  }
  Writer w(h5, h5_reference);
  w.line(0, "<?xml version=\"1.0\" ?>");
  w.line(0, "<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>");
  w.line(0, "<Xdmf Version=\"2.0\">");
  w.line(1, "<Domain>");
  if (!series.particles.empty()) {
    w.line(2, R"(<Grid Name="particles" GridType="Collection" CollectionType="Temporal">)");
    for (std::size_t i = 0; i < series.particles.size(); ++i) {
      w.particles(series.particles[i], i, 3);
    }
    w.line(2, "</Grid>");
  }
  if (!series.contacts.empty()) {
    w.line(2, R"(<Grid Name="contacts" GridType="Collection" CollectionType="Temporal">)");
    for (std::size_t i = 0; i < series.contacts.size(); ++i) {
      w.contacts(series.contacts[i], i, 3);
    }
    w.line(2, "</Grid>");
  }
  std::set<std::string> names = {"particles", "contacts"};
  for (const CuboidBlock& b : series.cuboids) {
    if (b.name.empty() || !names.insert(b.name).second) {
      throw std::invalid_argument("XDMF cuboid block name '" + b.name + "' is empty or repeats");
    }
    w.cuboids(b, 2);
  }
  w.line(1, "</Domain>");
  w.line(0, "</Xdmf>");
  return w.take();
}

void write_xdmf(const std::filesystem::path& xdmf_path, const std::filesystem::path& h5_path,
                const XdmfSeries& series) {
  const File h5 = File::open(h5_path, File::Access::kReadOnly);
  std::filesystem::path dir = xdmf_path.parent_path();
  if (dir.empty()) dir = ".";
  // The reader resolves the reference against the sidecar's directory, so keep it relative:
  // the pair can then be moved or downloaded together.
  const std::filesystem::path ref = std::filesystem::relative(h5_path, dir);
  const std::string doc = xdmf_document(h5, ref.generic_string(), series);
  write_file_atomically(xdmf_path, doc);
}

}  // namespace boxdem::io
