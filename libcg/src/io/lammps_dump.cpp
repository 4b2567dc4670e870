#include "cg/io/lammps_dump.hpp"

#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <numeric>
#include <sstream>

#include "cg/core/error.hpp"

namespace cg::io {
namespace {

// Image flags beyond this are refused (they would overflow the int32 flags of traj.h5 when
// counted from a far unwrapped position).
constexpr long long kMaxImage = 1 << 30;

// Text of a line as messages quote it: 40 characters, bytes other than printable ASCII as '?'
// (a binary file must not put control characters or a second line into the error).
std::string shown(const std::string& s) {
  std::string q = s.substr(0, 40);
  for (char& c : q)
    if (static_cast<unsigned char>(c) < 32 || static_cast<unsigned char>(c) > 126) c = '?';
  return "'" + q + "'";
}

std::vector<std::string> words(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> w;
  std::string s;
  while (in >> s) w.push_back(s);
  return w;
}

}  // namespace

struct DumpReader::Impl {
  std::string path;
  gzFile gz = nullptr;
  std::size_t line_no = 0;
  std::vector<char> buf = std::vector<char>(1 << 16);
  std::optional<std::size_t> natoms_first;
  std::int64_t step = 0;  // of the frame being read (named in messages)

  bool getline(std::string& out) {
    out.clear();
    while (true) {
      if (!gzgets(gz, buf.data(), static_cast<int>(buf.size()))) {
        if (out.empty()) return false;
        break;
      }
      out += buf.data();
      if (!out.empty() && out.back() == '\n') break;
      if (out.size() > (std::size_t{1} << 24)) fail("a line longer than 16 MiB (not a LAMMPS dump?)");
    }
    ++line_no;
    while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
    return true;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw Error(path + ":" + std::to_string(line_no) + ": " + what);
  }
  [[noreturn]] void fail_atom(std::int64_t id, const std::string& what) const {
    fail("step " + std::to_string(step) + ": atom id " + std::to_string(id) + ": " + what);
  }
  std::string expect_line(const std::string& what) {
    std::string l;
    if (!getline(l)) fail("unexpected end of file, expected " + what);
    return l;
  }
  // The first word of the next line.
  std::string expect_word(const std::string& what) {
    const auto w = words(expect_line(what));
    if (w.empty()) fail("empty line, expected " + what);
    return w[0];
  }
  double to_double(const std::string& s) const {
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (end == s.c_str() || *end != '\0') fail(shown(s) + " is not a number");
    return v;
  }
  long long to_int(const std::string& s) const {
    char* end = nullptr;
    errno = 0;
    const long long v = std::strtoll(s.c_str(), &end, 10);
    if (end == s.c_str() || *end != '\0') fail(shown(s) + " is not an integer");
    if (errno == ERANGE) fail(shown(s) + " is out of the 64-bit integer range");
    return v;
  }
};

namespace {

// The columns a dump frame provides (indices into a row; -1 when absent).
struct Columns {
  std::size_t count = 0;
  int id = -1, type = -1;
  int x[3] = {-1, -1, -1};
  int mode = -1;  // 0 wrapped, 1 unwrapped, 2 scaled, 3 scaled unwrapped
  int v[3] = {-1, -1, -1};
  int f[3] = {-1, -1, -1};  // forces fx fy fz
  int img[3] = {-1, -1, -1};
  bool has_v = false, has_f = false, has_img = false;
};

Columns parse_columns(const std::string& header, const DumpReader::Impl& m) {
  const auto cols = words(header);
  auto col = [&](const std::string& name) -> int {
    auto it = std::find(cols.begin(), cols.end(), name);
    return it == cols.end() ? -1 : static_cast<int>(it - cols.begin());
  };
  Columns c;
  c.count = cols.size();
  c.id = col("id");
  c.type = col("type");
  if (c.id < 0) m.fail("dump has no 'id' column (columns: " + shown(header) + ")");
  if (c.type < 0) m.fail("dump has no 'type' column (columns: " + shown(header) + ")");
  const char* sets[4][3] = {{"x", "y", "z"}, {"xu", "yu", "zu"}, {"xs", "ys", "zs"}, {"xsu", "ysu", "zsu"}};
  for (int s = 0; s < 4 && c.mode < 0; ++s) {
    const int k[3] = {col(sets[s][0]), col(sets[s][1]), col(sets[s][2])};
    if (k[0] >= 0 && k[1] >= 0 && k[2] >= 0) {
      c.mode = s;
      std::copy(k, k + 3, c.x);
    }
  }
  if (c.mode < 0) m.fail("dump has no complete position columns (x y z, xu yu zu, xs ys zs or xsu ysu zsu)");
  const int v[3] = {col("vx"), col("vy"), col("vz")}, im[3] = {col("ix"), col("iy"), col("iz")};
  c.has_v = v[0] >= 0 && v[1] >= 0 && v[2] >= 0;
  const int fc[3] = {col("fx"), col("fy"), col("fz")};
  c.has_f = fc[0] >= 0 && fc[1] >= 0 && fc[2] >= 0;
  std::copy(fc, fc + 3, c.f);
  c.has_img = im[0] >= 0 && im[1] >= 0 && im[2] >= 0;
  std::copy(v, v + 3, c.v);
  std::copy(im, im + 3, c.img);
  return c;
}

// ITEM: BOX BOUNDS and its three lines into f.box (the triclinic bounding box undone).
void parse_box(const std::string& item, DumpReader::Impl& m, Frame& f) {
  auto bw = words(item.substr(16));
  const bool tri = !bw.empty() && bw[0] == "xy";
  if (tri) bw.erase(bw.begin(), bw.begin() + std::min<std::ptrdiff_t>(3, static_cast<std::ptrdiff_t>(bw.size())));
  for (std::size_t d = 0; d < 3; ++d) f.box.periodic[d] = d < bw.size() ? bw[d] == "pp" : true;
  double lo[3], hi[3], tilt[3] = {0, 0, 0};
  for (int d = 0; d < 3; ++d) {
    const auto w = words(m.expect_line("box bounds"));
    if (w.size() < (tri ? 3u : 2u)) m.fail("box bounds line needs " + std::string(tri ? "3" : "2") + " numbers");
    lo[d] = m.to_double(w[0]);
    hi[d] = m.to_double(w[1]);
    if (tri) tilt[d] = m.to_double(w[2]);
    for (double b : {lo[d], hi[d], tilt[d]})
      if (!std::isfinite(b))
        m.fail("step " + std::to_string(m.step) + ": box bound is not finite (" + format_value(b) + ")");
  }
  if (tri) {  // bounding box -> box (LAMMPS Howto triclinic)
    const double xy = tilt[0], xz = tilt[1], yz = tilt[2];
    lo[0] -= std::min({0.0, xy, xz, xy + xz});
    hi[0] -= std::max({0.0, xy, xz, xy + xz});
    lo[1] -= std::min(0.0, yz);
    hi[1] -= std::max(0.0, yz);
    f.box.xy = xy;
    f.box.xz = xz;
    f.box.yz = yz;
  }
  for (int d = 0; d < 3; ++d) {
    f.box.lo[d] = lo[d];
    f.box.len[d] = hi[d] - lo[d];
    if (!(f.box.len[d] > 0) || !std::isfinite(f.box.len[d]))
      m.fail("step " + std::to_string(m.step) + ": box length along " + std::string(1, "xyz"[d]) +
             " is not positive and finite (" + format_value(f.box.len[d]) + ")");
  }
}

// One atom row as read (unsorted).
struct Rows {
  std::vector<std::int64_t> id;
  std::vector<std::int32_t> type;
  std::vector<double> x, v, f;
  std::vector<std::int32_t> img;
};

void read_row(const std::string& line, const Columns& c, DumpReader::Impl& m, Rows& r) {
  const auto w = words(line);
  if (w.size() != c.count)
    m.fail("expected " + std::to_string(c.count) + " columns, found " + std::to_string(w.size()));
  const long long id = m.to_int(w[static_cast<std::size_t>(c.id)]);
  if (id < 1)
    m.fail("step " + std::to_string(m.step) + ": atom id " + std::to_string(id) +
           " is not positive (LAMMPS ids start at 1)");
  const long long t = m.to_int(w[static_cast<std::size_t>(c.type)]);
  if (t < 1 || t > std::numeric_limits<std::int32_t>::max())
    m.fail_atom(id, "atom type " + std::to_string(t) + " is not a LAMMPS type (1.." +
                        std::to_string(std::numeric_limits<std::int32_t>::max()) + ")");
  r.id.push_back(id);
  r.type.push_back(static_cast<std::int32_t>(t));
  for (int d = 0; d < 3; ++d) {
    const double x = m.to_double(w[static_cast<std::size_t>(c.x[d])]);
    if (!std::isfinite(x))
      m.fail_atom(id, "position " + std::string(1, "xyz"[d]) + " is not finite (" + format_value(x) + ")");
    r.x.push_back(x);
    if (c.has_v) {
      const double v = m.to_double(w[static_cast<std::size_t>(c.v[d])]);
      if (!std::isfinite(v))
        m.fail_atom(id, "velocity v" + std::string(1, "xyz"[d]) + " is not finite (" + format_value(v) + ")");
      r.v.push_back(v);
    }
    if (c.has_f) {
      const double fv = m.to_double(w[static_cast<std::size_t>(c.f[d])]);
      if (!std::isfinite(fv))
        m.fail_atom(id, "force f" + std::string(1, "xyz"[d]) + " is not finite (" + format_value(fv) + ")");
      r.f.push_back(fv);
    }
    if (c.has_img) {
      const long long i = m.to_int(w[static_cast<std::size_t>(c.img[d])]);
      if (std::llabs(i) > kMaxImage)
        m.fail_atom(id, "image flag i" + std::string(1, "xyz"[d]) + " = " + std::to_string(i) + " is beyond +-" +
                            std::to_string(kMaxImage));
      r.img.push_back(static_cast<std::int32_t>(i));
    }
  }
}

// Sorted by id, wrapped into the box with image flags (LAMMPS' flags kept for wrapped columns).
void assemble(const Rows& r, const Columns& c, DumpReader::Impl& m, DumpFrame& df) {
  Frame& f = df.frame;
  const std::size_t n = r.id.size();
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return r.id[a] < r.id[b]; });
  for (std::size_t k = 1; k < n; ++k)
    if (r.id[order[k]] == r.id[order[k - 1]])
      m.fail("step " + std::to_string(m.step) + ": atom id " + std::to_string(r.id[order[k]]) + " appears twice");
  df.id.resize(n);
  df.species.resize(n);
  f.x.resize(3 * n);
  f.image.resize(3 * n);
  if (c.has_v) f.v.resize(3 * n);
  if (c.has_f)
    f.f.resize(3 * n);
  else
    f.f.clear();
  const bool scaled = c.mode >= 2, unwrapped = c.mode == 1 || c.mode == 3, keep_flags = c.has_img && !unwrapped;
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = order[k];
    df.id[k] = r.id[i];
    df.species[k] = r.type[i];
    Eigen::Vector3d p(r.x[3 * i], r.x[3 * i + 1], r.x[3 * i + 2]);
    Eigen::Vector3d s = scaled ? p : f.box.to_fractional(p);
    Eigen::Vector3i im = Eigen::Vector3i::Zero();
    if (keep_flags) {
      im = Eigen::Vector3i(r.img[3 * i], r.img[3 * i + 1], r.img[3 * i + 2]);  // trust LAMMPS' flags
    } else {
      // Unwrapped coordinates, or no image flags: fold into the box and count the images.
      for (int d = 0; d < 3; ++d) {
        if (!f.box.periodic[d]) continue;
        const double fl = std::floor(s[d]);
        if (!(std::abs(fl) <= kMaxImage))
          m.fail_atom(r.id[i], "position is " + format_value(fl) + " box lengths outside the box along " +
                                   std::string(1, "xyz"[d]));
        s[d] -= fl;
        im[d] = static_cast<int>(fl);
      }
    }
    if (scaled || !keep_flags) p = f.box.from_fractional(s);
    for (int d = 0; d < 3; ++d) {
      if (!std::isfinite(p[d]))
        m.fail_atom(r.id[i],
                    "position " + std::string(1, "xyz"[d]) + " is not finite in the box (" + format_value(p[d]) + ")");
      f.x[3 * k + d] = p[d];
      f.image[3 * k + d] = im[d];
      if (c.has_v) f.v[3 * k + d] = r.v[3 * i + d];
      if (c.has_f) f.f[3 * k + d] = r.f[3 * i + d];
    }
  }
}

}  // namespace

DumpReader::DumpReader(const std::filesystem::path& path) : impl_(std::make_unique<Impl>()) {
  impl_->path = path.string();
  impl_->gz = gzopen(path.c_str(), "rb");
  if (!impl_->gz) throw Error(impl_->path + ": cannot open dump file");
}

DumpReader::~DumpReader() {
  if (impl_->gz) gzclose(impl_->gz);
}

std::optional<DumpFrame> DumpReader::next() {
  auto& m = *impl_;
  std::string line;
  do {
    if (!m.getline(line)) return std::nullopt;
  } while (line.find_first_not_of(" \t") == std::string::npos);
  if (line.rfind("ITEM: TIMESTEP", 0) != 0) m.fail("expected 'ITEM: TIMESTEP', found " + shown(line));
  DumpFrame df;
  Frame& f = df.frame;
  f.step = m.step = m.to_int(m.expect_word("the timestep"));
  line = m.expect_line("ITEM: NUMBER OF ATOMS");
  if (line.rfind("ITEM: NUMBER OF ATOMS", 0) != 0) m.fail("expected 'ITEM: NUMBER OF ATOMS'");
  const auto n_ll = m.to_int(m.expect_word("the number of atoms"));
  if (n_ll <= 0) m.fail("step " + std::to_string(m.step) + ": the frame has " + std::to_string(n_ll) + " atoms");
  const auto n = static_cast<std::size_t>(n_ll);
  if (m.natoms_first && *m.natoms_first != n)
    m.fail("the atom count changes between frames (" + std::to_string(*m.natoms_first) + " then " + std::to_string(n) +
           "); a trajectory needs a fixed set of atoms");
  m.natoms_first = n;
  line = m.expect_line("ITEM: BOX BOUNDS");
  if (line.rfind("ITEM: BOX BOUNDS", 0) != 0) m.fail("expected 'ITEM: BOX BOUNDS'");
  parse_box(line, m, f);
  line = m.expect_line("ITEM: ATOMS");
  if (line.rfind("ITEM: ATOMS", 0) != 0) m.fail("expected 'ITEM: ATOMS'");
  const Columns c = parse_columns(line.substr(11), m);
  // The claimed count is not trusted for allocation: rows grow as they are read, so a header
  // claiming 1e11 atoms fails at the end of the file, not in malloc.
  Rows r;
  const std::size_t reserve = std::min<std::size_t>(n, 1 << 16);
  r.id.reserve(reserve);
  r.type.reserve(reserve);
  r.x.reserve(3 * reserve);
  for (std::size_t i = 0; i < n; ++i) {
    if (!m.getline(line)) m.fail("the frame ends after " + std::to_string(i) + " of " + std::to_string(n) + " atoms");
    read_row(line, c, m, r);
  }
  assemble(r, c, m, df);
  return df;
}

namespace {
struct GzFile {
  gzFile gz;
  ~GzFile() { gzclose(gz); }
};
}  // namespace

DataFileInfo read_data_masses(const std::filesystem::path& path) {
  GzFile in{gzopen(path.c_str(), "rb")};
  if (!in.gz) throw Error(path.string() + ": cannot open data file");
  DataFileInfo info;
  std::vector<char> buf(1 << 16);
  std::size_t line_no = 0;
  bool in_masses = false;
  auto fail = [&](const std::string& what) {
    throw Error(path.string() + ":" + std::to_string(line_no) + ": " + what);
  };
  while (gzgets(in.gz, buf.data(), static_cast<int>(buf.size()))) {
    ++line_no;
    std::string line(buf.data());
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    const auto w = words(line);
    if (in_masses) {
      if (w.empty()) {
        if (info.masses.empty()) continue;  // the blank line after the header
        break;                              // the blank line after the entries
      }
      char* end = nullptr;
      errno = 0;
      const long long t = std::strtoll(w[0].c_str(), &end, 10);
      if (*end != '\0' || end == w[0].c_str() || errno == ERANGE || w.size() < 2)
        fail("bad Masses line (expected 'type mass')");
      const double mass = std::strtod(w[1].c_str(), &end);
      if (*end != '\0' || end == w[1].c_str()) fail("bad Masses line: mass " + shown(w[1]) + " is not a number");
      // Without an 'atom types' line the bound is what a type can be (an int: 2^31 - 1).
      const long long hi = info.ntypes > 0 ? info.ntypes : std::numeric_limits<std::int32_t>::max();
      if (t < 1 || t > hi)
        fail("Masses: type " + std::to_string(t) + " is outside 1.." + std::to_string(hi) +
             (info.ntypes > 0 ? " (atom types)" : ""));
      if (!(mass > 0) || !std::isfinite(mass))
        fail("Masses: type " + std::to_string(t) + ": mass must be positive and finite (got " + format_value(mass) +
             ")");
      if (!info.masses.emplace(static_cast<int>(t), mass).second)
        fail("Masses: type " + std::to_string(t) + " is given twice");
      continue;
    }
    if (w.size() >= 3 && w[1] == "atom" && w[2] == "types") {
      char* end = nullptr;
      errno = 0;
      const long long nt = std::strtoll(w[0].c_str(), &end, 10);
      if (*end != '\0' || end == w[0].c_str() || errno == ERANGE || nt < 1 || nt > (1 << 20))
        fail("'atom types' must be an integer in 1..1048576 (got " + shown(w[0]) + ")");
      info.ntypes = static_cast<int>(nt);
    }
    if (!w.empty() && w[0] == "Masses") in_masses = true;
  }
  if (info.masses.empty()) throw Error(path.string() + ": no Masses section");
  for (int t = 1; t <= info.ntypes; ++t)
    if (!info.masses.count(t)) throw Error(path.string() + ": Masses section lacks type " + std::to_string(t));
  return info;
}

}  // namespace cg::io
