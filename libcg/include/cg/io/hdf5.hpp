#pragma once
// A small RAII layer over the HDF5 C API: files, groups, typed datasets and attributes,
// and datasets that grow one frame at a time (chunked, unlimited first dimension), so
// trajectories stream to disk with memory independent of the number of frames.
// Failures throw cg::Error naming the file and the object. Reads never trust a dataset's
// claimed shape for allocation: more than the machine's memory, or (whole unfiltered datasets)
// more bytes than the file stores, is refused before allocating.
#include <hdf5.h>

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace cg::h5 {

template <class T>
hid_t native_type();
template <>
inline hid_t native_type<double>() {
  return H5T_NATIVE_DOUBLE;
}
template <>
inline hid_t native_type<float>() {
  return H5T_NATIVE_FLOAT;
}
template <>
inline hid_t native_type<std::int32_t>() {
  return H5T_NATIVE_INT32;
}
template <>
inline hid_t native_type<std::int64_t>() {
  return H5T_NATIVE_INT64;
}
template <>
inline hid_t native_type<std::uint8_t>() {
  return H5T_NATIVE_UINT8;
}

// Owns one hid_t and closes it with the right H5*close.
class Id {
 public:
  Id() = default;
  explicit Id(hid_t id) : id_(id) {}
  ~Id() { reset(); }
  Id(Id&& o) noexcept : id_(o.id_) { o.id_ = H5I_INVALID_HID; }
  Id& operator=(Id&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = o.id_;
      o.id_ = H5I_INVALID_HID;
    }
    return *this;
  }
  Id(const Id&) = delete;
  Id& operator=(const Id&) = delete;
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }
  void reset();

 private:
  hid_t id_ = H5I_INVALID_HID;
};

struct DataInfo {
  std::vector<hsize_t> dims;
  H5T_class_t type_class = H5T_NO_CLASS;
  std::size_t type_size = 0;
};

// A group (or the file's root group). Paths are relative to this group ("a/b" allowed).
class Group {
 public:
  Group() = default;
  Group(Id id, std::string file, std::string path)
      : id_(std::move(id)), file_(std::move(file)), path_(std::move(path)) {}

  bool exists(const std::string& name) const;
  Group open(const std::string& name) const;
  Group create(const std::string& name) const;   // creates intermediate groups
  Group require(const std::string& name) const;  // open or create
  bool is_group(const std::string& name) const;
  std::vector<std::string> children() const;

  template <class T>
  void write(const std::string& name, std::span<const T> data, const std::vector<hsize_t>& dims,
             const std::string& unit = "") const;
  template <class T>
  void write(const std::string& name, const std::vector<T>& data, const std::vector<hsize_t>& dims,
             const std::string& unit = "") const {
    write(name, std::span<const T>(data), dims, unit);
  }
  template <class T>
  void write(const std::string& name, const std::vector<T>& data) const {
    write(name, data, {static_cast<hsize_t>(data.size())});
  }
  template <class T>
  void write_scalar(const std::string& name, T value, const std::string& unit = "") const;
  void write_string(const std::string& name, const std::string& value) const;
  void write_strings(const std::string& name, const std::vector<std::string>& values) const;

  DataInfo info(const std::string& name) const;
  template <class T>
  std::vector<T> read(const std::string& name, std::vector<hsize_t>* dims = nullptr) const;
  template <class T>
  T read_scalar(const std::string& name) const;
  std::string read_string(const std::string& name) const;
  std::vector<std::string> read_strings(const std::string& name) const;
  // Read rows [first, first+count) along dimension 0 of an N-d dataset.
  template <class T>
  std::vector<T> read_rows(const std::string& name, hsize_t first, hsize_t count) const;
  // The same into `out` (resized; its memory is reused, so streaming frames does not allocate).
  template <class T>
  void read_rows_into(const std::string& name, hsize_t first, hsize_t count, std::vector<T>& out) const;
  // Throws unless the file stores the bytes the dataset's shape claims (unfiltered data; read()
  // checks this itself, read_rows* only that the rows fit in memory: readers that stream call
  // this once per dataset at open).
  void check_stored(const std::string& name) const;

  // Attributes on this group (obj = "") or on a child object.
  void set_attr(const std::string& name, const std::string& value, const std::string& obj = "") const;
  void set_attr(const std::string& name, double value, const std::string& obj = "") const;
  void set_attr(const std::string& name, std::int64_t value, const std::string& obj = "") const;
  void set_attr(const std::string& name, const std::vector<std::int64_t>& v, const std::string& obj = "") const;
  void set_attr(const std::string& name, const std::vector<double>& v, const std::string& obj = "") const;
  void set_attr(const std::string& name, const std::vector<std::string>& v, const std::string& obj = "") const;
  bool has_attr(const std::string& name, const std::string& obj = "") const;
  std::string attr_string(const std::string& name, const std::string& obj = "") const;
  std::vector<std::string> attr_strings(const std::string& name, const std::string& obj = "") const;
  double attr_double(const std::string& name, const std::string& obj = "") const;
  std::int64_t attr_int(const std::string& name, const std::string& obj = "") const;
  std::vector<std::int64_t> attr_ints(const std::string& name, const std::string& obj = "") const;
  std::vector<double> attr_doubles(const std::string& name, const std::string& obj = "") const;

  hid_t id() const { return id_.get(); }
  const std::string& file() const { return file_; }
  const std::string& path() const { return path_; }
  std::string where(const std::string& name = "") const;  // "file:/path/name"

 private:
  Id id_;
  std::string file_;
  std::string path_;
};

class File {
 public:
  static File create(const std::filesystem::path& path);  // truncates
  static File open_read(const std::filesystem::path& path);
  static File open_rw(const std::filesystem::path& path);
  const Group& root() const { return root_; }
  void flush() const;
  void close();
  const std::string& path() const { return path_; }

 private:
  static File open_mode(const std::filesystem::path& path, unsigned mode);
  Id id_;
  Group root_;
  std::string path_;
};

// A dataset of shape (n, frame...) growing along its first dimension.
template <class T>
class Appendable {
 public:
  Appendable() = default;
  Appendable(const Group& g, const std::string& name, std::vector<hsize_t> frame_shape, const std::string& unit = "",
             hsize_t chunk_frames = 0);
  void append(const T* frame);  // writes one frame of prod(frame_shape) values
  void append(const std::vector<T>& frame);
  hsize_t size() const { return n_; }

 private:
  Id ds_;
  std::vector<hsize_t> shape_;
  hsize_t n_ = 0;
  std::string where_;
};

// Silence HDF5's own error stack printing; we throw instead. Called by File.
void quiet_hdf5_errors();
// True when `path` is an HDF5 file (by signature).
bool is_hdf5(const std::filesystem::path& path);

}  // namespace cg::h5
