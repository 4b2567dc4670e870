#include "cg/io/lammps_dump.hpp"

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "cg/core/error.hpp"

namespace cg::io {
namespace {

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

  bool getline(std::string& out) {
    out.clear();
    while (true) {
      if (!gzgets(gz, buf.data(), static_cast<int>(buf.size()))) {
        if (out.empty()) return false;
        break;
      }
      out += buf.data();
      if (!out.empty() && out.back() == '\n') break;
    }
    ++line_no;
    while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
    return true;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw Error(path + ":" + std::to_string(line_no) + ": " + what);
  }
  std::string expect_line(const std::string& what) {
    std::string l;
    if (!getline(l)) fail("unexpected end of file, expected " + what);
    return l;
  }
  double to_double(const std::string& s) const {
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (end == s.c_str() || *end != '\0') fail("'" + s + "' is not a number");
    return v;
  }
  long long to_int(const std::string& s) const {
    char* end = nullptr;
    const long long v = std::strtoll(s.c_str(), &end, 10);
    if (end == s.c_str() || *end != '\0') fail("'" + s + "' is not an integer");
    return v;
  }
};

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
  if (line.rfind("ITEM: TIMESTEP", 0) != 0) m.fail("expected 'ITEM: TIMESTEP', found '" + line.substr(0, 40) + "'");
  DumpFrame df;
  Frame& f = df.frame;
  f.step = m.to_int(words(m.expect_line("the timestep")).at(0));
  line = m.expect_line("ITEM: NUMBER OF ATOMS");
  if (line.rfind("ITEM: NUMBER OF ATOMS", 0) != 0) m.fail("expected 'ITEM: NUMBER OF ATOMS'");
  const auto n_ll = m.to_int(words(m.expect_line("the number of atoms")).at(0));
  if (n_ll <= 0) m.fail("the frame has zero atoms");
  const auto n = static_cast<std::size_t>(n_ll);
  if (m.natoms_first && *m.natoms_first != n)
    m.fail("the atom count changes between frames (" + std::to_string(*m.natoms_first) + " then " + std::to_string(n) +
           "); a trajectory needs a fixed set of atoms");
  m.natoms_first = n;
  line = m.expect_line("ITEM: BOX BOUNDS");
  if (line.rfind("ITEM: BOX BOUNDS", 0) != 0) m.fail("expected 'ITEM: BOX BOUNDS'");
  auto bw = words(line.substr(16));
  const bool tri = !bw.empty() && bw[0] == "xy";
  if (tri) bw.erase(bw.begin(), bw.begin() + 3);
  for (std::size_t d = 0; d < 3; ++d) f.box.periodic[d] = d < bw.size() ? bw[d] == "pp" : true;
  double lo[3], hi[3], tilt[3] = {0, 0, 0};
  for (int d = 0; d < 3; ++d) {
    const auto w = words(m.expect_line("box bounds"));
    if (w.size() < (tri ? 3u : 2u)) m.fail("box bounds line needs " + std::string(tri ? "3" : "2") + " numbers");
    lo[d] = m.to_double(w[0]);
    hi[d] = m.to_double(w[1]);
    if (tri) tilt[d] = m.to_double(w[2]);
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
    if (!(f.box.len[d] > 0)) m.fail("box length along " + std::string(1, "xyz"[d]) + " is not positive");
  }
  line = m.expect_line("ITEM: ATOMS");
  if (line.rfind("ITEM: ATOMS", 0) != 0) m.fail("expected 'ITEM: ATOMS'");
  const auto cols = words(line.substr(11));
  auto col = [&](const std::string& name) -> int {
    auto it = std::find(cols.begin(), cols.end(), name);
    return it == cols.end() ? -1 : static_cast<int>(it - cols.begin());
  };
  const int cid = col("id"), ctype = col("type");
  if (cid < 0) m.fail("dump has no 'id' column (columns: " + line.substr(11) + ")");
  if (ctype < 0) m.fail("dump has no 'type' column (columns: " + line.substr(11) + ")");
  int cx[3] = {-1, -1, -1};
  int mode = -1;  // 0 wrapped, 1 unwrapped, 2 scaled, 3 scaled unwrapped
  const char* sets[4][3] = {{"x", "y", "z"}, {"xu", "yu", "zu"}, {"xs", "ys", "zs"}, {"xsu", "ysu", "zsu"}};
  for (int s = 0; s < 4 && mode < 0; ++s) {
    int c[3] = {col(sets[s][0]), col(sets[s][1]), col(sets[s][2])};
    if (c[0] >= 0 && c[1] >= 0 && c[2] >= 0) {
      mode = s;
      std::copy(c, c + 3, cx);
    }
  }
  if (mode < 0) m.fail("dump has no complete position columns (x y z, xu yu zu, xs ys zs or xsu ysu zsu)");
  const int cv[3] = {col("vx"), col("vy"), col("vz")};
  const bool has_v = cv[0] >= 0 && cv[1] >= 0 && cv[2] >= 0;
  const int cf[3] = {col("fx"), col("fy"), col("fz")};
  const bool has_f = cf[0] >= 0 && cf[1] >= 0 && cf[2] >= 0;
  const int ci[3] = {col("ix"), col("iy"), col("iz")};
  const bool has_i = ci[0] >= 0 && ci[1] >= 0 && ci[2] >= 0;

  std::vector<std::int64_t> ids(n);
  std::vector<std::int32_t> types(n);
  std::vector<double> x(3 * n), v(has_v ? 3 * n : 0), fo(has_f ? 3 * n : 0);
  std::vector<std::int32_t> img(3 * n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!m.getline(line)) m.fail("the frame ends after " + std::to_string(i) + " of " + std::to_string(n) + " atoms");
    const auto w = words(line);
    if (w.size() != cols.size())
      m.fail("expected " + std::to_string(cols.size()) + " columns, found " + std::to_string(w.size()));
    ids[i] = m.to_int(w[cid]);
    types[i] = static_cast<std::int32_t>(m.to_int(w[ctype]));
    for (int d = 0; d < 3; ++d) {
      x[3 * i + d] = m.to_double(w[cx[d]]);
      if (has_v) v[3 * i + d] = m.to_double(w[cv[d]]);
      if (has_f) fo[3 * i + d] = m.to_double(w[cf[d]]);
      if (has_i) img[3 * i + d] = static_cast<std::int32_t>(m.to_int(w[ci[d]]));
    }
  }
  // Sort by id.
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return ids[a] < ids[b]; });
  for (std::size_t k = 1; k < n; ++k)
    if (ids[order[k]] == ids[order[k - 1]]) m.fail("atom id " + std::to_string(ids[order[k]]) + " appears twice");
  df.id.resize(n);
  df.species.resize(n);
  f.x.resize(3 * n);
  f.image.resize(3 * n);
  if (has_v) f.v.resize(3 * n);
  if (has_f) f.f.resize(3 * n);
  else f.f.clear();
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = order[k];
    df.id[k] = ids[i];
    df.species[k] = types[i];
    Eigen::Vector3d p(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
    const bool scaled = mode >= 2, unwrapped = mode == 1 || mode == 3;
    Eigen::Vector3d s = scaled ? p : f.box.to_fractional(p);
    Eigen::Vector3i im = Eigen::Vector3i::Zero();
    if (has_i && !unwrapped) {
      im = Eigen::Vector3i(img[3 * i], img[3 * i + 1], img[3 * i + 2]);  // trust LAMMPS' flags
    } else {
      // Unwrapped coordinates, or no image flags: fold into the box and count the images.
      for (int d = 0; d < 3; ++d) {
        if (!f.box.periodic[d]) continue;
        const double fl = std::floor(s[d]);
        s[d] -= fl;
        im[d] = static_cast<int>(fl);
      }
    }
    if (scaled || !(has_i && !unwrapped)) p = f.box.from_fractional(s);
    for (int d = 0; d < 3; ++d) {
      f.x[3 * k + d] = p[d];
      f.image[3 * k + d] = im[d];
      if (has_v) f.v[3 * k + d] = v[3 * i + d];
      if (has_f) f.f[3 * k + d] = fo[3 * i + d];
    }
  }
  return df;
}

DataFileInfo read_data_masses(const std::filesystem::path& path) {
  gzFile gz = gzopen(path.c_str(), "rb");
  if (!gz) throw Error(path.string() + ": cannot open data file");
  DataFileInfo info;
  std::vector<char> buf(1 << 16);
  std::size_t line_no = 0;
  bool in_masses = false;
  while (gzgets(gz, buf.data(), static_cast<int>(buf.size()))) {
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
      const long t = std::strtol(w[0].c_str(), &end, 10);
      const double mass = w.size() >= 2 ? std::strtod(w[1].c_str(), nullptr) : 0.0;
      if (w.size() < 2 || *end != '\0' || t < 1 || !(mass > 0)) {
        gzclose(gz);
        throw Error(path.string() + ":" + std::to_string(line_no) + ": bad Masses line (expected 'type mass')");
      }
      info.masses[static_cast<int>(t)] = mass;
      continue;
    }
    if (w.size() >= 3 && w[1] == "atom" && w[2] == "types") info.ntypes = std::atoi(w[0].c_str());
    if (!w.empty() && w[0] == "Masses") in_masses = true;
  }
  gzclose(gz);
  if (info.masses.empty()) throw Error(path.string() + ": no Masses section");
  for (int t = 1; t <= info.ntypes; ++t)
    if (!info.masses.count(t)) throw Error(path.string() + ": Masses section lacks type " + std::to_string(t));
  return info;
}

}  // namespace cg::io
