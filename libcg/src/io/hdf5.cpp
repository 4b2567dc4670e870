#include "cg/io/hdf5.hpp"

#include <algorithm>
#include <cstdio>
#include <numeric>

#include "cg/core/error.hpp"
#include "cg/core/memory.hpp"

namespace cg::h5 {
namespace {

[[noreturn]] void fail(const std::string& where, const std::string& what) { throw Error(where + ": " + what); }

hsize_t product(const std::vector<hsize_t>& d) {
  return std::accumulate(d.begin(), d.end(), hsize_t{1}, std::multiplies<>());
}

Id string_type() {
  Id t(H5Tcopy(H5T_C_S1));
  H5Tset_size(t.get(), H5T_VARIABLE);
  H5Tset_cset(t.get(), H5T_CSET_UTF8);
  return t;
}

// Transfer properties for variable-length string data: HDF5 converts it through a type-conversion
// and a background buffer of H5Pset_buffer's size (1 MiB each by default), allocated zeroed on
// every H5Dread/H5Dwrite; that cost ~1 ms of page faults per string dataset. 32 bytes per
// element hold the larger of the memory (char*) and the file (heap id) element.
Id string_xfer(hsize_t n) {
  Id p(H5Pcreate(H5P_DATASET_XFER));
  H5Pset_buffer(p.get(), std::max<hsize_t>(n, 1) * 32 + 64, nullptr, nullptr);
  return p;
}

// A dataset's claimed size is not trusted for allocation: a file (hand-made, corrupt or hostile)
// can declare 1e11 atoms in a few hundred bytes. Reads larger than this machine's memory are
// refused; whole-dataset reads of unfiltered data also need the bytes to be stored (an
// unwritten chunked dataset reads back as fill values without costing the file any space).
void check_claim(hid_t ds, const std::vector<hsize_t>& dims, hsize_t wanted, std::size_t elem, const std::string& where,
                 bool whole) {
  std::string shape;
  for (auto d : dims) shape += (shape.empty() ? "" : ",") + std::to_string(d);
  check_fits_in_memory(static_cast<double>(wanted) * static_cast<double>(elem), where,
                       "the dataset's claimed shape [" + shape + "]");
  if (!whole || wanted == 0) return;
  Id dcpl(H5Dget_create_plist(ds));
  if (H5Pget_nfilters(dcpl.get()) != 0) return;  // compressed: stored bytes say nothing
  Id type(H5Dget_type(ds));
  const double stored = static_cast<double>(H5Dget_storage_size(ds));
  const double claimed = static_cast<double>(wanted) * static_cast<double>(H5Tget_size(type.get()));
  if (H5Pget_layout(dcpl.get()) != H5D_COMPACT && stored < claimed)
    fail(where, "claims [" + shape + "] values but the file stores " + std::to_string(static_cast<long long>(stored)) +
                    " of their " + std::to_string(static_cast<long long>(claimed)) +
                    " bytes (unwritten or truncated data)");
}

std::string join(const std::string& a, const std::string& b) {
  if (a.empty() || a == "/") return "/" + b;
  return a + "/" + b;
}

// The object an attribute lives on: this group or a child.
Id open_object(const Group& g, const std::string& obj) {
  hid_t id = obj.empty() ? H5Oopen(g.id(), ".", H5P_DEFAULT) : H5Oopen(g.id(), obj.c_str(), H5P_DEFAULT);
  if (id < 0) fail(g.where(obj), "no such object");
  return Id(id);
}

Id create_attr(const Group& g, const std::string& obj, const std::string& name, hid_t type,
               const std::vector<hsize_t>& dims) {
  Id o = open_object(g, obj);
  if (H5Aexists(o.get(), name.c_str()) > 0) H5Adelete(o.get(), name.c_str());
  Id space(dims.empty() ? H5Screate(H5S_SCALAR)
                        : H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr));
  Id a(H5Acreate2(o.get(), name.c_str(), type, space.get(), H5P_DEFAULT, H5P_DEFAULT));
  if (!a.valid()) fail(g.where(obj), "cannot create attribute '" + name + "'");
  return a;
}

Id open_attr(const Group& g, const std::string& obj, const std::string& name) {
  Id o = open_object(g, obj);
  if (H5Aexists(o.get(), name.c_str()) <= 0) fail(g.where(obj), "missing attribute '" + name + "'");
  return Id(H5Aopen(o.get(), name.c_str(), H5P_DEFAULT));
}

hsize_t attr_len(hid_t a) {
  Id space(H5Aget_space(a));
  const int nd = H5Sget_simple_extent_ndims(space.get());
  if (nd <= 0) return 1;
  std::vector<hsize_t> d(nd);
  H5Sget_simple_extent_dims(space.get(), d.data(), nullptr);
  return product(d);
}

std::vector<std::string> read_string_values(hid_t obj, bool is_attr, const std::string& where) {
  Id ftype(is_attr ? H5Aget_type(obj) : H5Dget_type(obj));
  if (H5Tget_class(ftype.get()) != H5T_STRING) fail(where, "expected string data");
  Id space(is_attr ? H5Aget_space(obj) : H5Dget_space(obj));
  const int nd = H5Sget_simple_extent_ndims(space.get());
  hsize_t n = 1;
  if (nd > 0) {
    std::vector<hsize_t> d(nd);
    H5Sget_simple_extent_dims(space.get(), d.data(), nullptr);
    n = product(d);
  }
  std::vector<std::string> out;
  if (H5Tis_variable_str(ftype.get()) > 0) {
    Id mem = string_type();
    std::vector<char*> buf(n, nullptr);
    herr_t st = is_attr ? H5Aread(obj, mem.get(), buf.data())
                        : H5Dread(obj, mem.get(), H5S_ALL, H5S_ALL, string_xfer(n).get(), buf.data());
    if (st < 0) fail(where, "cannot read strings");
    for (auto* p : buf) out.emplace_back(p ? p : "");
    H5Dvlen_reclaim(mem.get(), space.get(), H5P_DEFAULT, buf.data());
  } else {
    const std::size_t len = H5Tget_size(ftype.get());
    Id mem(H5Tcopy(H5T_C_S1));
    H5Tset_size(mem.get(), len);
    std::vector<char> buf(n * len);
    herr_t st = is_attr ? H5Aread(obj, mem.get(), buf.data())
                        : H5Dread(obj, mem.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data());
    if (st < 0) fail(where, "cannot read strings");
    for (hsize_t i = 0; i < n; ++i) {
      std::string s(buf.data() + i * len, len);
      s.erase(s.find_last_not_of('\0') + 1);
      out.push_back(s);
    }
  }
  return out;
}

}  // namespace

void quiet_hdf5_errors() {
  static bool done = false;
  if (!done) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    done = true;
  }
}

bool is_hdf5(const std::filesystem::path& path) {
  quiet_hdf5_errors();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return false;
  return H5Fis_hdf5(path.c_str()) > 0;
}

void Id::reset() {
  if (id_ < 0) return;
  switch (H5Iget_type(id_)) {
    case H5I_FILE:
      H5Fclose(id_);
      break;
    case H5I_GROUP:
      H5Gclose(id_);
      break;
    case H5I_DATASET:
      H5Dclose(id_);
      break;
    case H5I_DATASPACE:
      H5Sclose(id_);
      break;
    case H5I_DATATYPE:
      H5Tclose(id_);
      break;
    case H5I_ATTR:
      H5Aclose(id_);
      break;
    case H5I_GENPROP_LST:
      H5Pclose(id_);
      break;
    default:
      H5Oclose(id_);
      break;
  }
  id_ = H5I_INVALID_HID;
}

std::string Group::where(const std::string& name) const {
  return file_ + ":" + (name.empty() ? (path_.empty() ? "/" : path_) : join(path_, name));
}

bool Group::exists(const std::string& name) const {
  // Check each component so that missing intermediate groups are not an error.
  std::string partial;
  std::size_t pos = 0;
  while (true) {
    const auto next = name.find('/', pos);
    partial = name.substr(0, next);
    if (H5Lexists(id_.get(), partial.c_str(), H5P_DEFAULT) <= 0) return false;
    if (next == std::string::npos) return true;
    pos = next + 1;
  }
}

bool Group::is_group(const std::string& name) const {
  if (!exists(name)) return false;
  H5O_info_t info;
  if (H5Oget_info_by_name(id_.get(), name.c_str(), &info, H5P_DEFAULT) < 0) return false;
  return info.type == H5O_TYPE_GROUP;
}

Group Group::open(const std::string& name) const {
  if (!is_group(name)) fail(where(name), "missing group");
  return Group(Id(H5Gopen2(id_.get(), name.c_str(), H5P_DEFAULT)), file_, join(path_, name));
}

Group Group::create(const std::string& name) const {
  Id lcpl(H5Pcreate(H5P_LINK_CREATE));
  H5Pset_create_intermediate_group(lcpl.get(), 1);
  hid_t g = H5Gcreate2(id_.get(), name.c_str(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT);
  if (g < 0) fail(where(name), "cannot create group");
  return Group(Id(g), file_, join(path_, name));
}

Group Group::require(const std::string& name) const { return exists(name) ? open(name) : create(name); }

std::vector<std::string> Group::children() const {
  std::vector<std::string> out;
  H5Literate(
      id_.get(), H5_INDEX_NAME, H5_ITER_INC, nullptr,
      [](hid_t, const char* n, const H5L_info_t*, void* data) -> herr_t {
        static_cast<std::vector<std::string>*>(data)->emplace_back(n);
        return 0;
      },
      &out);
  return out;
}

template <class T>
void Group::write(const std::string& name, std::span<const T> data, const std::vector<hsize_t>& dims,
                  const std::string& unit) const {
  if (product(dims) != data.size()) fail(where(name), "internal error: data size does not match shape");
  Id space(dims.empty() ? H5Screate(H5S_SCALAR)
                        : H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr));
  Id dcpl(H5Pcreate(H5P_DATASET_CREATE));
  if (!dims.empty() && product(dims) > 4096) {
    // Chunk by leading rows, ~1 MiB (no filter: h5py reads it transparently, nothing to decode).
    std::vector<hsize_t> chunk = dims;
    const hsize_t row = product(dims) / dims[0];
    chunk[0] = std::max<hsize_t>(1, std::min<hsize_t>(dims[0], (1u << 17) / std::max<hsize_t>(row, 1)));
    H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data());
  }
  Id lcpl(H5Pcreate(H5P_LINK_CREATE));
  H5Pset_create_intermediate_group(lcpl.get(), 1);
  Id ds(H5Dcreate2(id_.get(), name.c_str(), native_type<T>(), space.get(), lcpl.get(), dcpl.get(), H5P_DEFAULT));
  if (!ds.valid()) fail(where(name), "cannot create dataset");
  if (!data.empty() && H5Dwrite(ds.get(), native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()) < 0)
    fail(where(name), "cannot write dataset");
  if (!unit.empty()) set_attr("unit", unit, name);
}

template <class T>
void Group::write_scalar(const std::string& name, T value, const std::string& unit) const {
  write(name, std::vector<T>{value}, {}, unit);
}

void Group::write_string(const std::string& name, const std::string& value) const {
  Id t = string_type();
  Id space(H5Screate(H5S_SCALAR));
  Id lcpl(H5Pcreate(H5P_LINK_CREATE));
  H5Pset_create_intermediate_group(lcpl.get(), 1);
  Id ds(H5Dcreate2(id_.get(), name.c_str(), t.get(), space.get(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT));
  if (!ds.valid()) fail(where(name), "cannot create dataset");
  const char* p = value.c_str();
  if (H5Dwrite(ds.get(), t.get(), H5S_ALL, H5S_ALL, string_xfer(1).get(), &p) < 0) fail(where(name), "cannot write");
}

void Group::write_strings(const std::string& name, const std::vector<std::string>& values) const {
  Id t = string_type();
  const hsize_t n = values.size();
  Id space(H5Screate_simple(1, &n, nullptr));
  Id lcpl(H5Pcreate(H5P_LINK_CREATE));
  H5Pset_create_intermediate_group(lcpl.get(), 1);
  Id ds(H5Dcreate2(id_.get(), name.c_str(), t.get(), space.get(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT));
  if (!ds.valid()) fail(where(name), "cannot create dataset");
  std::vector<const char*> p;
  for (const auto& s : values) p.push_back(s.c_str());
  if (n && H5Dwrite(ds.get(), t.get(), H5S_ALL, H5S_ALL, string_xfer(n).get(), p.data()) < 0)
    fail(where(name), "cannot write");
}

DataInfo Group::info(const std::string& name) const {
  if (!exists(name) || is_group(name)) fail(where(name), "missing dataset");
  Id ds(H5Dopen2(id_.get(), name.c_str(), H5P_DEFAULT));
  if (!ds.valid()) fail(where(name), "cannot open dataset");
  Id space(H5Dget_space(ds.get()));
  DataInfo info;
  const int nd = H5Sget_simple_extent_ndims(space.get());
  info.dims.resize(std::max(nd, 0));
  if (nd > 0) H5Sget_simple_extent_dims(space.get(), info.dims.data(), nullptr);
  Id type(H5Dget_type(ds.get()));
  info.type_class = H5Tget_class(type.get());
  info.type_size = H5Tget_size(type.get());
  return info;
}

template <class T>
std::vector<T> Group::read(const std::string& name, std::vector<hsize_t>* dims) const {
  const DataInfo inf = info(name);
  if (inf.type_class != H5T_INTEGER && inf.type_class != H5T_FLOAT) fail(where(name), "expected numeric data");
  Id ds(H5Dopen2(id_.get(), name.c_str(), H5P_DEFAULT));
  check_claim(ds.get(), inf.dims, product(inf.dims), sizeof(T), where(name), true);
  std::vector<T> out(product(inf.dims));
  if (!out.empty() && H5Dread(ds.get(), native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
    fail(where(name), "cannot read dataset (truncated or corrupt file?)");
  if (dims) *dims = inf.dims;
  return out;
}

void Group::check_stored(const std::string& name) const {
  const DataInfo inf = info(name);
  Id ds(H5Dopen2(id_.get(), name.c_str(), H5P_DEFAULT));
  check_claim(ds.get(), inf.dims, product(inf.dims), std::max<std::size_t>(inf.type_size, 1), where(name), true);
}

template <class T>
T Group::read_scalar(const std::string& name) const {
  auto v = read<T>(name);
  if (v.size() != 1) fail(where(name), "expected a scalar");
  return v[0];
}

template <class T>
std::vector<T> Group::read_rows(const std::string& name, hsize_t first, hsize_t count) const {
  std::vector<T> out;
  read_rows_into(name, first, count, out);
  return out;
}

template <class T>
void Group::read_rows_into(const std::string& name, hsize_t first, hsize_t count, std::vector<T>& out) const {
  const DataInfo inf = info(name);
  if (inf.dims.empty() || first + count > inf.dims[0]) fail(where(name), "row range out of bounds");
  Id ds(H5Dopen2(id_.get(), name.c_str(), H5P_DEFAULT));
  Id fspace(H5Dget_space(ds.get()));
  std::vector<hsize_t> start(inf.dims.size(), 0), cnt = inf.dims;
  start[0] = first;
  cnt[0] = count;
  check_claim(ds.get(), inf.dims, product(cnt), sizeof(T), where(name), false);
  H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start.data(), nullptr, cnt.data(), nullptr);
  Id mspace(H5Screate_simple(static_cast<int>(cnt.size()), cnt.data(), nullptr));
  out.resize(product(cnt));
  if (!out.empty() && H5Dread(ds.get(), native_type<T>(), mspace.get(), fspace.get(), H5P_DEFAULT, out.data()) < 0)
    fail(where(name), "cannot read rows (truncated or corrupt file?)");
}

std::string Group::read_string(const std::string& name) const {
  auto v = read_strings(name);
  if (v.size() != 1) fail(where(name), "expected one string");
  return v[0];
}

std::vector<std::string> Group::read_strings(const std::string& name) const {
  if (!exists(name) || is_group(name)) fail(where(name), "missing dataset");
  Id ds(H5Dopen2(id_.get(), name.c_str(), H5P_DEFAULT));
  return read_string_values(ds.get(), false, where(name));
}

void Group::set_attr(const std::string& name, const std::string& value, const std::string& obj) const {
  Id t = string_type();
  Id a = create_attr(*this, obj, name, t.get(), {});
  const char* p = value.c_str();
  H5Awrite(a.get(), t.get(), &p);
}
void Group::set_attr(const std::string& name, double value, const std::string& obj) const {
  Id a = create_attr(*this, obj, name, H5T_NATIVE_DOUBLE, {});
  H5Awrite(a.get(), H5T_NATIVE_DOUBLE, &value);
}
void Group::set_attr(const std::string& name, std::int64_t value, const std::string& obj) const {
  Id a = create_attr(*this, obj, name, H5T_NATIVE_INT64, {});
  H5Awrite(a.get(), H5T_NATIVE_INT64, &value);
}
void Group::set_attr(const std::string& name, const std::vector<std::int64_t>& v, const std::string& obj) const {
  Id a = create_attr(*this, obj, name, H5T_NATIVE_INT64, {v.size()});
  H5Awrite(a.get(), H5T_NATIVE_INT64, v.data());
}
void Group::set_attr(const std::string& name, const std::vector<double>& v, const std::string& obj) const {
  Id a = create_attr(*this, obj, name, H5T_NATIVE_DOUBLE, {v.size()});
  H5Awrite(a.get(), H5T_NATIVE_DOUBLE, v.data());
}
void Group::set_attr(const std::string& name, const std::vector<std::string>& v, const std::string& obj) const {
  Id t = string_type();
  Id a = create_attr(*this, obj, name, t.get(), {v.size()});
  std::vector<const char*> p;
  for (const auto& s : v) p.push_back(s.c_str());
  H5Awrite(a.get(), t.get(), p.data());
}

bool Group::has_attr(const std::string& name, const std::string& obj) const {
  if (!obj.empty() && !exists(obj)) return false;
  Id o = open_object(*this, obj);
  return H5Aexists(o.get(), name.c_str()) > 0;
}
std::string Group::attr_string(const std::string& name, const std::string& obj) const {
  auto v = attr_strings(name, obj);
  if (v.size() != 1) fail(where(obj), "attribute '" + name + "' is not one string");
  return v[0];
}
std::vector<std::string> Group::attr_strings(const std::string& name, const std::string& obj) const {
  Id a = open_attr(*this, obj, name);
  return read_string_values(a.get(), true, where(obj) + "@" + name);
}
double Group::attr_double(const std::string& name, const std::string& obj) const {
  auto v = attr_doubles(name, obj);
  if (v.size() != 1) fail(where(obj), "attribute '" + name + "' is not a scalar");
  return v[0];
}
std::int64_t Group::attr_int(const std::string& name, const std::string& obj) const {
  auto v = attr_ints(name, obj);
  if (v.size() != 1) fail(where(obj), "attribute '" + name + "' is not a scalar");
  return v[0];
}
std::vector<std::int64_t> Group::attr_ints(const std::string& name, const std::string& obj) const {
  Id a = open_attr(*this, obj, name);
  std::vector<std::int64_t> v(attr_len(a.get()));
  if (H5Aread(a.get(), H5T_NATIVE_INT64, v.data()) < 0) fail(where(obj), "cannot read attribute '" + name + "'");
  return v;
}
std::vector<double> Group::attr_doubles(const std::string& name, const std::string& obj) const {
  Id a = open_attr(*this, obj, name);
  std::vector<double> v(attr_len(a.get()));
  if (H5Aread(a.get(), H5T_NATIVE_DOUBLE, v.data()) < 0) fail(where(obj), "cannot read attribute '" + name + "'");
  return v;
}

File File::create(const std::filesystem::path& path) {
  quiet_hdf5_errors();
  File f;
  f.path_ = path.string();
  Id fapl(H5Pcreate(H5P_FILE_ACCESS));
  // The HDF5 1.8 object format (readable by every HDF5 since 2008, h5py and MDAnalysis
  // included): groups store links in their object header instead of a symbol-table B-tree and
  // local heap, so creating the ~40 datasets of an H5MD file costs ~20% less.
  H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_LATEST);
  // close() closes the file for real even while a Group or dataset handle is still alive (the
  // default "weak" degree defers it to the last handle): an AtomicOutput commits (fsync,
  // rename) after close(), so the superblock must be final by then. A stale handle then fails
  // loudly instead of writing into a committed file.
  H5Pset_fclose_degree(fapl.get(), H5F_CLOSE_STRONG);
  f.id_ = Id(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()));
  if (!f.id_.valid()) fail(f.path_, "cannot create HDF5 file");
  f.root_ = Group(Id(H5Gopen2(f.id_.get(), "/", H5P_DEFAULT)), f.path_, "/");
  return f;
}

File File::open_mode(const std::filesystem::path& path, unsigned mode) {
  quiet_hdf5_errors();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw Error(path.string() + ": no such file");
  if (H5Fis_hdf5(path.c_str()) <= 0) throw Error(path.string() + ": not an HDF5 file (or truncated)");
  File f;
  f.path_ = path.string();
  f.id_ = Id(H5Fopen(path.c_str(), mode, H5P_DEFAULT));
  if (!f.id_.valid()) throw Error(f.path_ + ": cannot open HDF5 file (truncated or corrupt?)");
  f.root_ = Group(Id(H5Gopen2(f.id_.get(), "/", H5P_DEFAULT)), f.path_, "/");
  return f;
}

File File::open_read(const std::filesystem::path& path) { return open_mode(path, H5F_ACC_RDONLY); }
File File::open_rw(const std::filesystem::path& path) { return open_mode(path, H5F_ACC_RDWR); }

void File::flush() const {
  if (id_.valid() && H5Fflush(id_.get(), H5F_SCOPE_GLOBAL) < 0) fail(path_, "cannot flush");
}

void File::close() {
  if (!id_.valid()) return;
  flush();
  root_ = Group();
  id_.reset();
}

template <class T>
Appendable<T>::Appendable(const Group& g, const std::string& name, std::vector<hsize_t> frame_shape,
                          const std::string& unit, hsize_t chunk_frames)
    : shape_(std::move(frame_shape)), where_(g.where(name)) {
  std::vector<hsize_t> dims{0}, maxdims{H5S_UNLIMITED}, chunk{1};
  for (auto d : shape_) {
    dims.push_back(d);
    maxdims.push_back(d);
    chunk.push_back(std::max<hsize_t>(d, 1));
  }
  const hsize_t frame = std::max<hsize_t>(product(shape_), 1);
  chunk[0] = chunk_frames ? chunk_frames : std::max<hsize_t>(1, std::min<hsize_t>(1024, (1u << 14) / frame));
  Id space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), maxdims.data()));
  Id dcpl(H5Pcreate(H5P_DATASET_CREATE));
  H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data());
  Id lcpl(H5Pcreate(H5P_LINK_CREATE));
  H5Pset_create_intermediate_group(lcpl.get(), 1);
  ds_ = Id(H5Dcreate2(g.id(), name.c_str(), native_type<T>(), space.get(), lcpl.get(), dcpl.get(), H5P_DEFAULT));
  if (!ds_.valid()) fail(where_, "cannot create dataset");
  if (!unit.empty()) g.set_attr("unit", unit, name);
}

template <class T>
void Appendable<T>::append(const T* frame) {
  std::vector<hsize_t> dims{n_ + 1}, start{n_}, count{1};
  for (auto d : shape_) {
    dims.push_back(d);
    start.push_back(0);
    count.push_back(d);
  }
  if (H5Dset_extent(ds_.get(), dims.data()) < 0) fail(where_, "cannot extend dataset");
  Id fspace(H5Dget_space(ds_.get()));
  H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
  Id mspace(H5Screate_simple(static_cast<int>(count.size()), count.data(), nullptr));
  if (H5Dwrite(ds_.get(), native_type<T>(), mspace.get(), fspace.get(), H5P_DEFAULT, frame) < 0)
    fail(where_, "cannot write frame");
  ++n_;
}

template <class T>
void Appendable<T>::append(const std::vector<T>& frame) {
  if (frame.size() != product(shape_)) fail(where_, "internal error: frame size does not match shape");
  append(frame.data());
}

#define CG_H5_INSTANTIATE(T)                                                                           \
  template void Group::write<T>(const std::string&, std::span<const T>, const std::vector<hsize_t>&,   \
                                const std::string&) const;                                             \
  template void Group::write_scalar<T>(const std::string&, T, const std::string&) const;               \
  template std::vector<T> Group::read<T>(const std::string&, std::vector<hsize_t>*) const;             \
  template T Group::read_scalar<T>(const std::string&) const;                                          \
  template std::vector<T> Group::read_rows<T>(const std::string&, hsize_t, hsize_t) const;             \
  template void Group::read_rows_into<T>(const std::string&, hsize_t, hsize_t, std::vector<T>&) const; \
  template class Appendable<T>;
CG_H5_INSTANTIATE(double)
CG_H5_INSTANTIATE(float)
CG_H5_INSTANTIATE(std::int32_t)
CG_H5_INSTANTIATE(std::int64_t)
CG_H5_INSTANTIATE(std::uint8_t)
#undef CG_H5_INSTANTIATE

}  // namespace cg::h5
