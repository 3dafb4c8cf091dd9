// Implementation of the HDF5 layer (h5.hpp) on the HDF5 1.10 C API. Every public entry point
// holds a Quiet guard, checks every HDF5 status, and turns a failure into an H5Error that names
// the file and object path plus the innermost message of HDF5's error stack.
#include "solver/io/h5.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <optional>

namespace boxdem::io {

static_assert(std::is_same_v<hid_t, detail::hid>, "HDF5 >= 1.10 uses 64-bit identifiers");
static_assert(std::is_same_v<herr_t, int>);
static_assert(std::is_same_v<hsize_t, unsigned long long> && sizeof(hsize_t) == 8);

namespace {

// Suppresses HDF5's automatic error-stack printing for the lifetime of the guard and restores
// whatever was installed before. In Debian's thread-safe build the automatic-printing setting
// belongs to the calling thread's default error stack, so this neither races with nor silences
// other threads, and no process-wide switch has to be flipped once and left that way.
class Quiet {
 public:
  Quiet() {
    if (H5Eget_auto2(H5E_DEFAULT, &func_, &data_) < 0) func_ = nullptr;
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  Quiet(const Quiet&) = delete;
  Quiet& operator=(const Quiet&) = delete;
  ~Quiet() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

struct StackText {
  std::string outer_func;
  std::string inner_desc;
};

herr_t walk_stack(unsigned n, const H5E_error2_t* err, void* data) {
  auto* st = static_cast<StackText*>(data);
  if (n == 0 && err->func_name) st->outer_func = err->func_name;
  if (err->desc) st->inner_desc = err->desc;
  return 0;
}

// Must run before any other HDF5 call: each API call clears the stack on entry.
std::string take_error_stack() {
  StackText st;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, walk_stack, &st);
  H5Eclear2(H5E_DEFAULT);
  if (st.inner_desc.empty()) return {};
  return st.inner_desc + (st.outer_func.empty() ? "" : " (in " + st.outer_func + ")");
}

std::string object_name(hid_t id) {
  const ssize_t n = H5Iget_name(id, nullptr, 0);
  if (n <= 0) return {};
  std::string s(static_cast<std::size_t>(n) + 1, '\0');
  H5Iget_name(id, s.data(), s.size());
  s.resize(static_cast<std::size_t>(n));
  return s;
}

std::string file_name_of(hid_t id) {
  const ssize_t n = H5Fget_name(id, nullptr, 0);
  if (n <= 0) return {};
  std::string s(static_cast<std::size_t>(n) + 1, '\0');
  H5Fget_name(id, s.data(), s.size());
  s.resize(static_cast<std::size_t>(n));
  return s;
}

std::string join_path(const std::string& base, std::string_view name) {
  if (name.empty()) return base.empty() ? "/" : base;
  if (name.front() == '/') return std::string(name);
  if (name.front() == '@') return (base.empty() ? "/" : base) + std::string(name);  // attribute
  if (base.empty() || base == "/") return "/" + std::string(name);
  return base + "/" + std::string(name);
}

// "file.h5:/group/name" for messages; best effort, since the object may be half broken.
std::string describe(hid_t loc, std::string_view name) {
  if (loc < 0) return std::string(name);
  std::string file = file_name_of(loc);
  std::string where = join_path(object_name(loc), name);
  H5Eclear2(H5E_DEFAULT);
  return (file.empty() ? "?" : file) + ":" + where;
}

[[noreturn]] void fail_path(const std::string& what, const std::string& where) {
  const std::string detail = take_error_stack();
  throw H5Error(what + " '" + where + "'" + (detail.empty() ? "" : ": " + detail));
}

[[noreturn]] void fail_at(const std::string& what, hid_t loc, std::string_view name) {
  const std::string detail = take_error_stack();
  const std::string where = describe(loc, name);
  throw H5Error(what + " '" + where + "'" + (detail.empty() ? "" : ": " + detail));
}

// A failure this layer detects itself (no HDF5 stack to report).
[[noreturn]] void fail_logic(const std::string& what, hid_t loc, std::string_view name) {
  H5Eclear2(H5E_DEFAULT);
  throw H5Error(what + " '" + describe(loc, name) + "'");
}

template <class Id>
Id check(Id r, const char* what, hid_t loc, std::string_view name) {
  if (r < 0) fail_at(what, loc, name);
  return r;
}

detail::Handle own(hid_t id, herr_t (*closer)(hid_t)) {
  return detail::Handle(id, closer);
}

detail::Handle make_dataspace(std::span<const hsize_t> dims, const hsize_t* maxdims, hid_t loc,
                              std::string_view name) {
  const hid_t s = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), maxdims);
  return own(check(s, "cannot create dataspace for", loc, name), H5Sclose);
}

detail::Handle make_scalar_space(hid_t loc, std::string_view name) {
  return own(check(H5Screate(H5S_SCALAR), "cannot create dataspace for", loc, name), H5Sclose);
}

detail::Handle make_plist(hid_t cls, hid_t loc, std::string_view name) {
  return own(check(H5Pcreate(cls), "cannot create property list for", loc, name), H5Pclose);
}

// Creating "a/b/c" creates a and a/b when missing, like mkdir -p.
detail::Handle make_lcpl(hid_t loc, std::string_view name) {
  detail::Handle lcpl = make_plist(H5P_LINK_CREATE, loc, name);
  check(H5Pset_create_intermediate_group(lcpl.get(), 1), "cannot configure link creation for", loc,
        name);
  return lcpl;
}

detail::Handle utf8_string_type(hid_t loc, std::string_view name) {
  detail::Handle t =
      own(check(H5Tcopy(H5T_C_S1), "cannot create string type for", loc, name), H5Tclose);
  check(H5Tset_size(t.get(), H5T_VARIABLE), "cannot create string type for", loc, name);
  check(H5Tset_cset(t.get(), H5T_CSET_UTF8), "cannot create string type for", loc, name);
  return t;
}

hid_t memory_type(DType t) {
  switch (t) {
    case DType::kFloat64:
      return H5T_NATIVE_DOUBLE;
    case DType::kInt32:
      return H5T_NATIVE_INT32;
    case DType::kInt64:
      return H5T_NATIVE_INT64;
    case DType::kUInt8:
      return H5T_NATIVE_UINT8;
    case DType::kUInt64:
      return H5T_NATIVE_UINT64;
  }
  return -1;
}

// Explicit little-endian file types, so files are the same bytes whatever machine wrote them.
hid_t file_type(DType t) {
  switch (t) {
    case DType::kFloat64:
      return H5T_IEEE_F64LE;
    case DType::kInt32:
      return H5T_STD_I32LE;
    case DType::kInt64:
      return H5T_STD_I64LE;
    case DType::kUInt8:
      return H5T_STD_U8LE;
    case DType::kUInt64:
      return H5T_STD_U64LE;
  }
  return -1;
}

std::size_t element_size(DType t) {
  switch (t) {
    case DType::kFloat64:
      return 8;
    case DType::kInt32:
      return 4;
    case DType::kInt64:
      return 8;
    case DType::kUInt8:
      return 1;
    case DType::kUInt64:
      return 8;
  }
  return 8;
}

struct TypeInfo {
  H5T_class_t cls = H5T_NO_CLASS;
  std::size_t size = 0;
  bool is_signed = false;
  bool variable_string = false;

  std::string name() const {
    switch (cls) {
      case H5T_FLOAT:
        return "float" + std::to_string(size * 8);
      case H5T_INTEGER:
        return (is_signed ? "int" : "uint") + std::to_string(size * 8);
      case H5T_STRING:
        return "string";
      default:
        return "an unsupported type";
    }
  }
};

TypeInfo type_info(hid_t type) {
  TypeInfo ti;
  ti.cls = H5Tget_class(type);
  ti.size = H5Tget_size(type);
  if (ti.cls == H5T_INTEGER) ti.is_signed = H5Tget_sign(type) == H5T_SGN_2;
  if (ti.cls == H5T_STRING) ti.variable_string = H5Tis_variable_str(type) > 0;
  return ti;
}

bool holds_without_loss(const TypeInfo& stored, DType target) {
  if (target == DType::kFloat64) return stored.cls == H5T_FLOAT && stored.size <= 8;
  if (stored.cls != H5T_INTEGER) return false;
  const std::size_t size = element_size(target);
  const bool target_signed = target == DType::kInt32 || target == DType::kInt64;
  if (stored.is_signed == target_signed) return stored.size <= size;
  return !stored.is_signed && target_signed && stored.size < size;
}

std::optional<DType> exact_dtype(const TypeInfo& ti) {
  if (ti.cls == H5T_FLOAT && ti.size == 8) return DType::kFloat64;
  if (ti.cls != H5T_INTEGER) return std::nullopt;
  if (ti.is_signed && ti.size == 4) return DType::kInt32;
  if (ti.is_signed && ti.size == 8) return DType::kInt64;
  if (!ti.is_signed && ti.size == 1) return DType::kUInt8;
  if (!ti.is_signed && ti.size == 8) return DType::kUInt64;
  return std::nullopt;
}

std::vector<hsize_t> extent(hid_t space) {
  const int rank = H5Sget_simple_extent_ndims(space);
  if (rank <= 0) return {};
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  return dims;
}

// Reads a scalar string from an attribute or a dataset, fixed or variable length (h5py and
// other writers use either).
template <class ReadFn>
std::string read_string_value(hid_t obj, hid_t stored_type, hid_t space, ReadFn read,
                              std::string_view name) {
  const TypeInfo ti = type_info(stored_type);
  if (ti.cls != H5T_STRING) fail_logic("expected a string, found " + ti.name() + ", at", obj, name);
  if (H5Sget_simple_extent_npoints(space) != 1) {
    fail_logic("expected a single string, found an array, at", obj, name);
  }
  detail::Handle mem = own(check(H5Tcopy(stored_type), "cannot read", obj, name), H5Tclose);
  if (ti.variable_string) {
    char* p = nullptr;
    check(read(mem.get(), &p), "cannot read", obj, name);
    std::string s = p ? std::string(p) : std::string();
    H5Dvlen_reclaim(mem.get(), space, H5P_DEFAULT, &p);
    return s;
  }
  std::string s(ti.size, '\0');
  check(read(mem.get(), s.data()), "cannot read", obj, name);
  s.resize(std::strlen(s.c_str()));
  // Space-padded fixed strings (Fortran style) carry their padding as part of the value.
  if (H5Tget_strpad(stored_type) == H5T_STR_SPACEPAD) {
    s.erase(s.find_last_not_of(' ') + 1);
  }
  return s;
}

// A named attribute opened for reading, with its type and dataspace.
struct OpenAttr {
  detail::Handle attr, type, space;
  hsize_t npoints = 0;
};

OpenAttr open_attr(hid_t obj, std::string_view name) {
  const std::string n(name);
  OpenAttr a;
  a.attr = own(check(H5Aopen(obj, n.c_str(), H5P_DEFAULT), "cannot open attribute", obj, "@" + n),
               H5Aclose);
  a.type = own(check(H5Aget_type(a.attr.get()), "cannot read attribute", obj, "@" + n), H5Tclose);
  a.space = own(check(H5Aget_space(a.attr.get()), "cannot read attribute", obj, "@" + n), H5Sclose);
  a.npoints = static_cast<hsize_t>(H5Sget_simple_extent_npoints(a.space.get()));
  return a;
}

void require_unit(std::string_view unit, hid_t loc, std::string_view path) {
  if (unit.empty()) {
    // A programming error, reported as such; every dataset must say what its numbers are.
    throw std::invalid_argument("empty unit for dataset '" + describe(loc, path) +
                                "' (use \"1\" for dimensionless)");
  }
}

hsize_t default_chunk_rows(std::size_t row_bytes) {
  constexpr std::size_t kTargetChunkBytes = 64 * 1024;
  return std::max<hsize_t>(1, kTargetChunkBytes / std::max<std::size_t>(1, row_bytes));
}

void set_chunking(hid_t dcpl, std::span<const hsize_t> chunk, const Storage& storage, hid_t loc,
                  std::string_view name) {
  check(H5Pset_chunk(dcpl, static_cast<int>(chunk.size()), chunk.data()), "cannot chunk", loc,
        name);
  if (storage.gzip > 0) {
    if (storage.gzip > 9) {
      throw std::invalid_argument("gzip level must be 0..9 for '" + describe(loc, name) + "'");
    }
    if (H5Zfilter_avail(H5Z_FILTER_DEFLATE) <= 0)
      fail_logic("gzip is not available for", loc, name);
    check(H5Pset_shuffle(dcpl), "cannot set shuffle filter for", loc, name);
    check(H5Pset_deflate(dcpl, static_cast<unsigned>(storage.gzip)), "cannot set gzip for", loc,
          name);
  }
}

std::string checked_name(std::string_view name, hid_t loc) {
  if (name.empty()) throw std::invalid_argument("empty name under '" + describe(loc, "") + "'");
  return std::string(name);
}

}  // namespace

std::string_view dtype_name(DType t) {
  switch (t) {
    case DType::kFloat64:
      return "float64";
    case DType::kInt32:
      return "int32";
    case DType::kInt64:
      return "int64";
    case DType::kUInt8:
      return "uint8";
    case DType::kUInt64:
      return "uint64";
  }
  return "?";
}

// ---- Handle

namespace detail {

Handle& Handle::operator=(Handle&& o) noexcept {
  if (this != &o) {
    reset();
    id_ = o.id_;
    closer_ = o.closer_;
    o.id_ = -1;
  }
  return *this;
}

int Handle::close() noexcept {
  if (id_ < 0) return 0;
  const Quiet q;
  // The identifier may already be gone (its file was closed, which closes everything in it);
  // that failure is expected and harmless.
  const int r = closer_ ? closer_(id_) : 0;
  id_ = -1;
  if (r < 0) H5Eclear2(H5E_DEFAULT);
  return r;
}

}  // namespace detail

// ---- Object

void Object::set_attr(std::string_view name, std::string_view value) {
  const Quiet q;
  const std::string n = checked_name(name, h_.get());
  if (value.find('\0') != std::string_view::npos) {
    throw std::invalid_argument("attribute '" + n + "' contains a NUL character");
  }
  const std::string v(value);
  if (check(H5Aexists(h_.get(), n.c_str()), "cannot check attribute", h_.get(), "@" + n) > 0) {
    check(H5Adelete(h_.get(), n.c_str()), "cannot replace attribute", h_.get(), "@" + n);
  }
  detail::Handle type = utf8_string_type(h_.get(), n);
  detail::Handle space = make_scalar_space(h_.get(), n);
  detail::Handle attr =
      own(check(H5Acreate2(h_.get(), n.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
                "cannot create attribute", h_.get(), "@" + n),
          H5Aclose);
  const char* p = v.c_str();
  check(H5Awrite(attr.get(), type.get(), &p), "cannot write attribute", h_.get(), "@" + n);
}

namespace {
void write_numeric_attr(hid_t obj, std::string_view name, hid_t ftype, hid_t mtype,
                        const void* data, std::size_t n, bool scalar) {
  const std::string nm = checked_name(name, obj);
  if (check(H5Aexists(obj, nm.c_str()), "cannot check attribute", obj, "@" + nm) > 0) {
    check(H5Adelete(obj, nm.c_str()), "cannot replace attribute", obj, "@" + nm);
  }
  const hsize_t dims[1] = {n};
  detail::Handle space =
      scalar ? make_scalar_space(obj, nm) : make_dataspace(dims, nullptr, obj, nm);
  detail::Handle attr =
      own(check(H5Acreate2(obj, nm.c_str(), ftype, space.get(), H5P_DEFAULT, H5P_DEFAULT),
                "cannot create attribute", obj, "@" + nm),
          H5Aclose);
  if (n > 0) check(H5Awrite(attr.get(), mtype, data), "cannot write attribute", obj, "@" + nm);
}
}  // namespace

void Object::set_attr(std::string_view name, double value) {
  const Quiet q;
  write_numeric_attr(h_.get(), name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &value, 1, true);
}

void Object::set_attr(std::string_view name, std::span<const double> values) {
  const Quiet q;
  write_numeric_attr(h_.get(), name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, values.data(),
                     values.size(), false);
}

void Object::set_int64_attr(std::string_view name, std::int64_t value) {
  const Quiet q;
  write_numeric_attr(h_.get(), name, H5T_STD_I64LE, H5T_NATIVE_INT64, &value, 1, true);
}

bool Object::has_attr(std::string_view name) const {
  const Quiet q;
  const std::string n = checked_name(name, h_.get());
  return check(H5Aexists(h_.get(), n.c_str()), "cannot check attribute", h_.get(), "@" + n) > 0;
}

std::string Object::attr_string(std::string_view name) const {
  const Quiet q;
  OpenAttr a = open_attr(h_.get(), name);
  const hid_t attr = a.attr.get();
  return read_string_value(
      h_.get(), a.type.get(), a.space.get(),
      [attr](hid_t mem, void* buf) { return H5Aread(attr, mem, buf); },
      std::string("@").append(name));  // appended: GCC 12 -Wrestrict false positive on "@" + s
}

double Object::attr_double(std::string_view name) const {
  const Quiet q;
  OpenAttr a = open_attr(h_.get(), name);
  const std::string at = "@" + std::string(name);
  const TypeInfo ti = type_info(a.type.get());
  if (ti.cls != H5T_FLOAT || a.npoints != 1) {
    fail_logic("expected one floating-point value, found " + ti.name() + " x " +
                   std::to_string(a.npoints) + ", at",
               h_.get(), at);
  }
  double v = 0;
  check(H5Aread(a.attr.get(), H5T_NATIVE_DOUBLE, &v), "cannot read attribute", h_.get(), at);
  return v;
}

std::int64_t Object::attr_int64(std::string_view name) const {
  const Quiet q;
  OpenAttr a = open_attr(h_.get(), name);
  const std::string at = "@" + std::string(name);
  const TypeInfo ti = type_info(a.type.get());
  if (!holds_without_loss(ti, DType::kInt64) || a.npoints != 1) {
    fail_logic("expected one integer (fitting int64), found " + ti.name() + " x " +
                   std::to_string(a.npoints) + ", at",
               h_.get(), at);
  }
  std::int64_t v = 0;
  check(H5Aread(a.attr.get(), H5T_NATIVE_INT64, &v), "cannot read attribute", h_.get(), at);
  return v;
}

std::vector<double> Object::attr_doubles(std::string_view name) const {
  const Quiet q;
  OpenAttr a = open_attr(h_.get(), name);
  const std::string at = "@" + std::string(name);
  const TypeInfo ti = type_info(a.type.get());
  if (ti.cls != H5T_FLOAT) {
    fail_logic("expected floating-point values, found " + ti.name() + ", at", h_.get(), at);
  }
  std::vector<double> v(a.npoints);
  if (!v.empty()) {
    check(H5Aread(a.attr.get(), H5T_NATIVE_DOUBLE, v.data()), "cannot read attribute", h_.get(),
          at);
  }
  return v;
}

namespace {
herr_t collect_attr_name(hid_t, const char* name, const H5A_info_t*, void* data) {
  try {
    static_cast<std::vector<std::string>*>(data)->emplace_back(name);
    return 0;
  } catch (...) {
    return -1;  // exceptions must not cross HDF5's C frames
  }
}
}  // namespace

std::vector<std::string> Object::attr_names() const {
  const Quiet q;
  std::vector<std::string> names;
  hsize_t idx = 0;
  check(H5Aiterate2(h_.get(), H5_INDEX_NAME, H5_ITER_INC, &idx, collect_attr_name, &names),
        "cannot list attributes of", h_.get(), "");
  std::sort(names.begin(), names.end());
  return names;
}

std::string Object::path() const {
  const Quiet q;
  return object_name(h_.get());
}

std::string Object::file_name() const {
  const Quiet q;
  return file_name_of(h_.get());
}

// ---- Dataset

std::vector<std::uint64_t> Dataset::shape() const {
  const Quiet q;
  detail::Handle space =
      own(check(H5Dget_space(h_.get()), "cannot read shape of", h_.get(), ""), H5Sclose);
  const std::vector<hsize_t> dims = extent(space.get());
  return {dims.begin(), dims.end()};
}

std::uint64_t Dataset::rows() const {
  const std::vector<std::uint64_t> s = shape();
  return s.empty() ? 1 : s[0];
}

bool Dataset::is_string() const {
  const Quiet q;
  detail::Handle type =
      own(check(H5Dget_type(h_.get()), "cannot read type of", h_.get(), ""), H5Tclose);
  return H5Tget_class(type.get()) == H5T_STRING;
}

DType Dataset::dtype() const {
  const Quiet q;
  detail::Handle type =
      own(check(H5Dget_type(h_.get()), "cannot read type of", h_.get(), ""), H5Tclose);
  const TypeInfo ti = type_info(type.get());
  const std::optional<DType> t = exact_dtype(ti);
  if (!t) fail_logic("dataset holds " + ti.name() + ", not a boxdem element type:", h_.get(), "");
  return *t;
}

bool Dataset::extendable() const {
  const Quiet q;
  detail::Handle space =
      own(check(H5Dget_space(h_.get()), "cannot read shape of", h_.get(), ""), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank <= 0) return false;
  std::vector<hsize_t> maxdims(static_cast<std::size_t>(rank));
  H5Sget_simple_extent_dims(space.get(), nullptr, maxdims.data());
  return maxdims[0] == H5S_UNLIMITED;
}

void Dataset::read_into(DType t, void* out, std::size_t n) const {
  const Quiet q;
  detail::Handle type =
      own(check(H5Dget_type(h_.get()), "cannot read type of", h_.get(), ""), H5Tclose);
  const TypeInfo ti = type_info(type.get());
  if (!holds_without_loss(ti, t)) {
    fail_logic("cannot read " + ti.name() + " as " + std::string(dtype_name(t)) + " from", h_.get(),
               "");
  }
  detail::Handle space =
      own(check(H5Dget_space(h_.get()), "cannot read shape of", h_.get(), ""), H5Sclose);
  if (static_cast<std::size_t>(H5Sget_simple_extent_npoints(space.get())) != n) {
    fail_logic("dataset changed size while being read:", h_.get(), "");
  }
  if (n == 0) return;
  check(H5Dread(h_.get(), memory_type(t), H5S_ALL, H5S_ALL, H5P_DEFAULT, out), "cannot read",
        h_.get(), "");
}

std::string Dataset::read_string() const {
  const Quiet q;
  detail::Handle type =
      own(check(H5Dget_type(h_.get()), "cannot read type of", h_.get(), ""), H5Tclose);
  detail::Handle space =
      own(check(H5Dget_space(h_.get()), "cannot read shape of", h_.get(), ""), H5Sclose);
  const hid_t ds = h_.get();
  return read_string_value(
      ds, type.get(), space.get(),
      [ds](hid_t mem, void* buf) { return H5Dread(ds, mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf); },
      "");
}

void Dataset::append_raw(DType t, const void* data, std::size_t n) {
  const Quiet q;
  const hid_t ds = h_.get();
  detail::Handle type = own(check(H5Dget_type(ds), "cannot read type of", ds, ""), H5Tclose);
  const TypeInfo ti = type_info(type.get());
  const std::optional<DType> stored = exact_dtype(ti);
  if (!stored || *stored != t) {
    fail_logic(
        "cannot append " + std::string(dtype_name(t)) + " to a dataset of " + ti.name() + ":", ds,
        "");
  }
  detail::Handle space = own(check(H5Dget_space(ds), "cannot read shape of", ds, ""), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 1 || rank > 2) fail_logic("can only append to 1-D or 2-D datasets:", ds, "");
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank)), maxdims(dims.size());
  H5Sget_simple_extent_dims(space.get(), dims.data(), maxdims.data());
  if (maxdims[0] != H5S_UNLIMITED) fail_logic("dataset is not extendable:", ds, "");
  const hsize_t cols = rank == 2 ? dims[1] : 1;
  if (cols == 0 || n % cols != 0) {
    fail_logic(
        "cannot append " + std::to_string(n) + " values as rows of " + std::to_string(cols) + " to",
        ds, "");
  }
  if (n == 0) return;
  const hsize_t new_rows = n / cols;
  std::vector<hsize_t> grown = dims;
  grown[0] += new_rows;
  check(H5Dset_extent(ds, grown.data()), "cannot extend", ds, "");
  detail::Handle fspace = own(check(H5Dget_space(ds), "cannot read shape of", ds, ""), H5Sclose);
  const hsize_t start[2] = {dims[0], 0};
  const hsize_t count[2] = {new_rows, cols};
  check(H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start, nullptr, count, nullptr),
        "cannot select rows of", ds, "");
  detail::Handle mspace =
      make_dataspace(std::span<const hsize_t>(count, dims.size()), nullptr, ds, "");
  check(H5Dwrite(ds, memory_type(t), mspace.get(), fspace.get(), H5P_DEFAULT, data),
        "cannot append to", ds, "");
}

void Dataset::flush() {
  const Quiet q;
  check(H5Dflush(h_.get()), "cannot flush", h_.get(), "");
}

// ---- Group

Group Group::create_group(std::string_view path) {
  const Quiet q;
  const std::string p = checked_name(path, h_.get());
  detail::Handle lcpl = make_lcpl(h_.get(), p);
  const hid_t g = H5Gcreate2(h_.get(), p.c_str(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT);
  return Group(own(check(g, "cannot create group", h_.get(), p), H5Gclose));
}

Group Group::require_group(std::string_view path) {
  const Quiet q;
  if (!exists(path)) return create_group(path);
  if (!is_group(path)) fail_logic("exists but is not a group:", h_.get(), path);
  return open_group(path);
}

Group Group::open_group(std::string_view path) const {
  const Quiet q;
  const std::string p = checked_name(path, h_.get());
  const hid_t g = H5Gopen2(h_.get(), p.c_str(), H5P_DEFAULT);
  return Group(own(check(g, "cannot open group", h_.get(), p), H5Gclose));
}

Dataset Group::open_dataset(std::string_view path) const {
  const Quiet q;
  const std::string p = checked_name(path, h_.get());
  const hid_t d = H5Dopen2(h_.get(), p.c_str(), H5P_DEFAULT);
  return Dataset(own(check(d, "cannot open dataset", h_.get(), p), H5Dclose));
}

bool Group::exists(std::string_view path) const {
  const Quiet q;
  if (path.empty()) return false;
  // H5Lexists answers only for the last component and fails when a parent is missing, so walk
  // the path one link at a time.
  std::string prefix = path.front() == '/' ? "/" : "";
  std::size_t pos = 0;
  bool any = false;
  while (pos <= path.size()) {
    std::size_t end = path.find('/', pos);
    if (end == std::string_view::npos) end = path.size();
    const std::string_view comp = path.substr(pos, end - pos);
    pos = end + 1;
    if (comp.empty() || comp == ".") continue;
    if (!prefix.empty() && prefix.back() != '/') prefix += '/';
    prefix += comp;
    any = true;
    if (H5Lexists(h_.get(), prefix.c_str(), H5P_DEFAULT) <= 0) {
      H5Eclear2(H5E_DEFAULT);
      return false;
    }
  }
  if (!any) return true;  // "/" or "." name an existing group
  const htri_t r = H5Oexists_by_name(h_.get(), prefix.c_str(), H5P_DEFAULT);
  H5Eclear2(H5E_DEFAULT);
  return r > 0;
}

namespace {
H5I_type_t object_type(hid_t loc, const std::string& path) {
  const hid_t o = H5Oopen(loc, path.c_str(), H5P_DEFAULT);
  if (o < 0) {
    H5Eclear2(H5E_DEFAULT);
    return H5I_BADID;
  }
  const H5I_type_t t = H5Iget_type(o);
  H5Oclose(o);
  return t;
}
}  // namespace

bool Group::is_group(std::string_view path) const {
  const Quiet q;
  return exists(path) && object_type(h_.get(), std::string(path)) == H5I_GROUP;
}

bool Group::is_dataset(std::string_view path) const {
  const Quiet q;
  return exists(path) && object_type(h_.get(), std::string(path)) == H5I_DATASET;
}

std::vector<std::string> Group::members() const {
  const Quiet q;
  H5G_info_t info;
  check(H5Gget_info(h_.get(), &info), "cannot list", h_.get(), "");
  std::vector<std::string> names;
  names.reserve(info.nlinks);
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    const ssize_t n = check(
        H5Lget_name_by_idx(h_.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT),
        "cannot list", h_.get(), "");
    std::string s(static_cast<std::size_t>(n) + 1, '\0');
    check(H5Lget_name_by_idx(h_.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i, s.data(), s.size(),
                             H5P_DEFAULT),
          "cannot list", h_.get(), "");
    s.resize(static_cast<std::size_t>(n));
    names.push_back(std::move(s));
  }
  return names;
}

void Group::bad_shape(std::string_view path, std::size_t n, std::size_t cols) const {
  throw std::invalid_argument(std::to_string(n) + " values do not make rows of " +
                              std::to_string(cols) + " for '" + describe(h_.get(), path) + "'");
}

Dataset Group::write_raw(std::string_view path, DType t, const void* data,
                         std::span<const std::uint64_t> dims_in, std::string_view unit,
                         const Storage& storage) {
  const Quiet q;
  const hid_t loc = h_.get();
  const std::string p = checked_name(path, loc);
  require_unit(unit, loc, p);
  const std::vector<hsize_t> dims(dims_in.begin(), dims_in.end());
  hsize_t total = 1;
  for (hsize_t d : dims) total *= d;
  detail::Handle space = make_dataspace(dims, nullptr, loc, p);
  detail::Handle lcpl = make_lcpl(loc, p);
  detail::Handle dcpl = make_plist(H5P_DATASET_CREATE, loc, p);
  if (storage.gzip > 0 && total > 0) {
    // Chunks may not exceed a fixed dimension; one chunk spans whole rows.
    const hsize_t cols = dims.size() == 2 ? dims[1] : 1;
    hsize_t rows =
        storage.chunk_rows ? storage.chunk_rows : default_chunk_rows(cols * element_size(t));
    rows = std::min(rows, dims[0]);
    std::vector<hsize_t> chunk = dims;
    chunk[0] = rows;
    set_chunking(dcpl.get(), chunk, storage, loc, p);
  }
  const hid_t d =
      H5Dcreate2(loc, p.c_str(), file_type(t), space.get(), lcpl.get(), dcpl.get(), H5P_DEFAULT);
  Dataset ds(own(check(d, "cannot create dataset", loc, p), H5Dclose));
  if (total > 0) {
    check(H5Dwrite(ds.id(), memory_type(t), H5S_ALL, H5S_ALL, H5P_DEFAULT, data),
          "cannot write dataset", loc, p);
  }
  ds.set_attr("unit", unit);
  return ds;
}

Dataset Group::create_series_raw(std::string_view path, DType t, std::size_t cols,
                                 std::string_view unit, const Storage& storage) {
  const Quiet q;
  const hid_t loc = h_.get();
  const std::string p = checked_name(path, loc);
  require_unit(unit, loc, p);
  const std::size_t rank = cols == 0 ? 1 : 2;
  const hsize_t dims[2] = {0, cols};
  const hsize_t maxdims[2] = {H5S_UNLIMITED, cols};
  detail::Handle space = make_dataspace(std::span<const hsize_t>(dims, rank), maxdims, loc, p);
  detail::Handle lcpl = make_lcpl(loc, p);
  detail::Handle dcpl = make_plist(H5P_DATASET_CREATE, loc, p);
  const hsize_t chunk[2] = {
      storage.chunk_rows ? storage.chunk_rows
                         : default_chunk_rows(std::max<std::size_t>(1, cols) * element_size(t)),
      cols};
  set_chunking(dcpl.get(), std::span<const hsize_t>(chunk, rank), storage, loc, p);
  const hid_t d =
      H5Dcreate2(loc, p.c_str(), file_type(t), space.get(), lcpl.get(), dcpl.get(), H5P_DEFAULT);
  Dataset ds(own(check(d, "cannot create dataset", loc, p), H5Dclose));
  ds.set_attr("unit", unit);
  return ds;
}

Dataset Group::write_string(std::string_view path, std::string_view text) {
  const Quiet q;
  const hid_t loc = h_.get();
  const std::string p = checked_name(path, loc);
  if (text.find('\0') != std::string_view::npos) {
    throw std::invalid_argument("string for '" + describe(loc, p) + "' contains a NUL character");
  }
  const std::string v(text);
  detail::Handle type = utf8_string_type(loc, p);
  detail::Handle space = make_scalar_space(loc, p);
  detail::Handle lcpl = make_lcpl(loc, p);
  const hid_t d =
      H5Dcreate2(loc, p.c_str(), type.get(), space.get(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT);
  Dataset ds(own(check(d, "cannot create dataset", loc, p), H5Dclose));
  const char* ptr = v.c_str();
  check(H5Dwrite(ds.id(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &ptr), "cannot write dataset",
        loc, p);
  return ds;
}

// ---- File

namespace {
// H5F_CLOSE_STRONG: closing the file closes whatever is still open in it, so that close() and
// AtomicFile::commit() really finish the file instead of leaving it open behind a forgotten
// Dataset handle (the default, "weak", would keep the file open and un-flushed).
detail::Handle file_access_plist(const std::string& where) {
  const hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  if (fapl < 0) fail_path("cannot create file access properties for", where);
  detail::Handle h = own(fapl, H5Pclose);
  if (H5Pset_fclose_degree(fapl, H5F_CLOSE_STRONG) < 0) {
    fail_path("cannot set file close degree for", where);
  }
  return h;
}
}  // namespace

File::File(detail::Handle file, detail::Handle root, std::filesystem::path name)
    : Group(std::move(root)), file_(std::move(file)), filename_(std::move(name)) {}

File& File::operator=(File&& o) noexcept {
  if (this != &o) {
    h_.reset();
    file_.reset();
    h_ = std::move(o.h_);
    file_ = std::move(o.file_);
    filename_ = std::move(o.filename_);
  }
  return *this;
}

File::~File() {
  // The root group first: the file identifier is the last thing to go.
  h_.reset();
  file_.reset();
}

File File::create(const std::filesystem::path& path, Create mode) {
  const Quiet q;
  const std::string where = path.string();
  detail::Handle fapl = file_access_plist(where);
  const unsigned flags = mode == Create::kExclusive ? H5F_ACC_EXCL : H5F_ACC_TRUNC;
  const hid_t f = H5Fcreate(where.c_str(), flags, H5P_DEFAULT, fapl.get());
  if (f < 0) fail_path("cannot create HDF5 file", where);
  detail::Handle file = own(f, H5Fclose);
  const hid_t root = H5Gopen2(f, "/", H5P_DEFAULT);
  if (root < 0) fail_path("cannot open root group of", where);
  return File(std::move(file), own(root, H5Gclose), path);
}

File File::open(const std::filesystem::path& path, Access access) {
  const Quiet q;
  const std::string where = path.string();
  detail::Handle fapl = file_access_plist(where);
  const unsigned flags = access == Access::kReadWrite ? H5F_ACC_RDWR : H5F_ACC_RDONLY;
  const hid_t f = H5Fopen(where.c_str(), flags, fapl.get());
  if (f < 0) fail_path("cannot open HDF5 file", where);
  detail::Handle file = own(f, H5Fclose);
  const hid_t root = H5Gopen2(f, "/", H5P_DEFAULT);
  if (root < 0) fail_path("cannot open root group of", where);
  return File(std::move(file), own(root, H5Gclose), path);
}

void File::flush() {
  const Quiet q;
  if (!file_.valid()) throw H5Error("flush of a closed file '" + filename_.string() + "'");
  if (H5Fflush(file_.get(), H5F_SCOPE_LOCAL) < 0) fail_path("cannot flush", filename_.string());
}

void File::close() {
  if (!file_.valid()) return;
  const Quiet q;
  h_.reset();
  if (file_.close() < 0) fail_path("cannot close", filename_.string());
}

// ---- AtomicFile

AtomicFile::AtomicFile(std::filesystem::path target)
    : temp_(std::move(target)), file_(File::create(temp_.path(), File::Create::kTruncate)) {}

// Members go in reverse order: file_ closes first, then temp_ removes the unpublished temporary.
AtomicFile::~AtomicFile() = default;

void AtomicFile::commit() {
  if (temp_.published()) return;
  file_.close();
  temp_.publish();
}

}  // namespace boxdem::io
