#include "cg/pd/body.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <numeric>
#include <sstream>
#include <string_view>
#include <unordered_set>

#include "cg/core/error.hpp"
#include "cg/core/units.hpp"
#include "cg/io/hdf5.hpp"
#include "memory.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

namespace cg::pd {

namespace {

// s without its comment and surrounding blanks, as a view into s (no copy: one call per line).
std::string_view trim_comment(std::string_view s) {
  const auto h = s.find('#');
  if (h != std::string_view::npos) s = s.substr(0, h);
  const auto a = s.find_first_not_of(" \t\r");
  if (a == std::string_view::npos) return {};
  return s.substr(a, s.find_last_not_of(" \t\r") - a + 1);
}

// Whitespace-separated numbers of one line, parsed with std::from_chars (an istringstream per
// line cost ~2 us; data files have one line per node). A token must be a whole number.
struct Tokens {
  const char* p;
  const char* end;
  explicit Tokens(std::string_view s) : p(s.data()), end(s.data() + s.size()) {}
  template <class T>
  bool next(T& v) {
    while (p < end && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
    if (p < end && *p == '+') ++p;  // from_chars takes no leading '+'
    const auto r = std::from_chars(p, end, v);
    if (r.ec != std::errc() || (r.ptr < end && *r.ptr != ' ' && *r.ptr != '\t' && *r.ptr != '\r')) return false;
    p = r.ptr;
    return true;
  }
};
}  // namespace

namespace {

// A file's bytes: mapped read-only (the page cache's pages, no copy), or read whole where a file
// cannot be mapped (an empty file, a pipe).
class FileText {
 public:
  explicit FileText(const std::filesystem::path& path);
  ~FileText();
  FileText(const FileText&) = delete;
  FileText& operator=(const FileText&) = delete;
  std::string_view text() const { return map_ != nullptr ? std::string_view(map_, size_) : std::string_view(copy_); }

 private:
  const char* map_ = nullptr;
  std::size_t size_ = 0;
  std::string copy_;
};

FileText::FileText(const std::filesystem::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw Error(path.string() + ": cannot open the LAMMPS data file");
  struct stat st {};
  if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0) {
    void* p = ::mmap(nullptr, static_cast<std::size_t>(st.st_size), PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
    if (p != MAP_FAILED) {
      map_ = static_cast<const char*>(p);
      size_ = static_cast<std::size_t>(st.st_size);
      ::madvise(p, size_, MADV_SEQUENTIAL);
    }
  }
  ::close(fd);
  if (map_ != nullptr) return;
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  if (!in && !in.eof()) throw Error(path.string() + ": cannot read the LAMMPS data file");
  copy_ = std::move(ss).str();
}

FileText::~FileText() {
  if (map_ != nullptr) ::munmap(const_cast<char*>(map_), size_);
}

// A LAMMPS data file of atom_style peri: the header (atom count, box bounds), then
// the Atoms (id type volume density x y z), Velocities (id vx vy vz) and Masses sections.
class PeriDataParser {
 public:
  PeriDataParser(std::string file, Body& b) : file_(std::move(file)), b_(b) {}
  // The header and section lines in order; the Atoms and Velocities lines are gathered in
  // blocks of consecutive lines and parsed afterwards in parallel, each into its own place
  // (parse_data). The first bad line of the file is the one reported, as a line-by-line reading
  // would report it.
  void parse(std::string_view text);
  void finish();

 private:
  // Lines [begin, end) of the text holding `count` data lines of one section, the first at
  // `lineno` and the section's index `first`.
  struct Block {
    std::size_t begin = 0, end = 0;
    long lineno = 0;
    std::size_t first = 0, count = 0;
    int section = 0;  // which section (section_count_) the lines are in
  };
  static constexpr std::size_t kBlockLines = 8192;
  [[noreturn]] void fail(const std::string& what) const {
    throw Error(file_ + ":" + std::to_string(lineno_) + ": " + what);
  }
  void line(std::string_view raw, std::size_t at, long lineno) {
    lineno_ = lineno;
    if (!section_.empty()) {  // a section's lines: told apart by their first non-blank character
      std::size_t p = 0;
      while (p < raw.size() && (raw[p] == ' ' || raw[p] == '\t' || raw[p] == '\r')) ++p;
      if (p == raw.size() || raw[p] == '#') return;  // blank or comment
      if (!std::isalpha(static_cast<unsigned char>(raw[p]))) {
        if (in_atoms_) add(atom_blocks_, atoms_, at, at + raw.size(), lineno);
        if (in_vels_) add(vel_blocks_, vels_, at, at + raw.size(), lineno);
        return;
      }
    }
    const std::string_view t = trim_comment(raw);
    if (t.empty()) return;
    if (std::isalpha(static_cast<unsigned char>(t[0])))
      section_line(std::string(raw), std::string(t));
    else
      header_line(std::string(t));
  }
  void add(std::vector<Block>& blocks, std::size_t& total, std::size_t begin, std::size_t end, long lineno) {
    if (blocks.empty() || blocks.back().count == kBlockLines || blocks.back().section != section_count_)
      blocks.push_back({begin, end, lineno, total, 0, section_count_});
    blocks.back().end = end;
    ++blocks.back().count;
    ++total;
  }
  void section_line(const std::string& raw, const std::string& t);
  void reserve();
  void header_line(const std::string& t);
  void parse_data(std::string_view text);
  std::string atom_line(std::string_view t, std::size_t k);      // the error, or empty
  std::string velocity_line(std::string_view t, std::size_t k);  // the error, or empty

  std::string file_;
  Body& b_;
  long lineno_ = 1;
  std::int64_t natoms_ = -1;
  std::string section_;
  bool in_atoms_ = false, in_vels_ = false;  // section_ is Atoms, Velocities
  int section_count_ = 0;
  std::vector<Block> atom_blocks_, vel_blocks_;
  std::size_t atoms_ = 0, vels_ = 0;  // data lines seen
  std::vector<double> vel_;           // matched to the atoms by id in finish()
  std::vector<std::int64_t> vel_id_;
};

void PeriDataParser::section_line(const std::string& raw, const std::string& t) {
  ++section_count_;
  section_ = t.substr(0, t.find_first_of(" \t"));
  in_atoms_ = section_ == "Atoms";
  in_vels_ = section_ == "Velocities";
  if (section_ != "Atoms" && section_ != "Velocities" && section_ != "Masses")
    fail("unsupported section '" + section_ + "' (atom_style peri data files have Atoms and Velocities)");
  if (section_ != "Atoms") return;
  const auto h = raw.find('#');
  if (h != std::string::npos && !trim_comment(std::string_view(raw).substr(h + 1)).empty()) {  // "Atoms # style"
    std::string style = raw.substr(h + 1);
    style.erase(0, style.find_first_not_of(" \t"));
    style = style.substr(0, style.find_first_of(" \t\r"));
    if (!style.empty() && style != "peri") fail("Atoms section is atom_style '" + style + "', expected 'peri'");
  }
}

// The arrays of the header's atom count, and the heap for the run (memory.hpp), at once instead
// of growing: at most one atom per 14 bytes of the file (its shortest Atoms line), so a wrong
// count allocates no more than the file could hold.
void PeriDataParser::reserve() {
  std::error_code ec;
  const std::uintmax_t bytes = std::filesystem::file_size(file_, ec);
  const auto n =
      static_cast<std::size_t>(std::min<std::uintmax_t>(static_cast<std::uintmax_t>(natoms_), ec ? 0 : bytes / 14));
  reserve_node_heap(n, NodeHeap::body);
  b_.id.reserve(n);
  b_.species.reserve(n);
  b_.volume.reserve(n);
  b_.mass.reserve(n);
  b_.x.reserve(3 * n);
}

void PeriDataParser::header_line(const std::string& t) {
  std::istringstream ss(t);
  if (t.find("atom types") != std::string::npos) return;
  if (t.find("atoms") != std::string::npos) {
    Tokens tk(t);
    std::string rest;
    if (!tk.next(natoms_) || !(ss >> rest >> rest) || rest != "atoms" || natoms_ <= 0)
      fail("bad atom count (expected 'N atoms' with an integer N >= 1)");
    reserve();
    return;
  }
  double a = 0, z = 0;
  std::string k1, k2;
  ss >> a >> z >> k1 >> k2;
  const int d = k1 == "xlo" ? 0 : k1 == "ylo" ? 1 : k1 == "zlo" ? 2 : -1;
  if (d >= 0 && ss) {
    Tokens tk(t);  // istream reads "nan" as a failure, from_chars as the value: name it
    if (!tk.next(a) || !tk.next(z) || !std::isfinite(a) || !std::isfinite(z) || !(z > a))
      fail(k1 + " " + k2 + ": bounds must be finite with hi > lo");
    b_.box.lo[static_cast<std::size_t>(d)] = a;
    b_.box.len[static_cast<std::size_t>(d)] = z - a;
  } else if (t.find("xlo") != std::string::npos || t.find("ylo") != std::string::npos ||
             t.find("zlo") != std::string::npos) {
    fail("bad box bounds line '" + t.substr(0, 80) + "' (expected 'lo hi xlo xhi' with finite numbers)");
  }
}

// Atom k of the Atoms section from its line: the error, or empty.
std::string PeriDataParser::atom_line(std::string_view t, std::size_t k) {
  std::int64_t id = 0;
  int type = 0;
  double vol = 0, rho = 0, x = 0, y = 0, zz = 0;
  Tokens tk(t);
  if (!(tk.next(id) && tk.next(type) && tk.next(vol) && tk.next(rho) && tk.next(x) && tk.next(y) && tk.next(zz)))
    return "expected 'id type volume density x y z' (atom_style peri)";
  auto atom = [id] { return "atom " + std::to_string(id); };  // for the messages only
  if (id < 1) return atom() + ": ids must be >= 1";
  if (type < 1) return atom() + ": type " + std::to_string(type) + " must be >= 1";
  if (!(vol > 0) || !std::isfinite(vol))
    return atom() + ": volume must be positive and finite (got " + format_value(vol) + ")";
  if (!(rho > 0) || !std::isfinite(rho))
    return atom() + ": density must be positive and finite (got " + format_value(rho) + ")";
  for (const double c : {x, y, zz})
    if (!std::isfinite(c)) return atom() + ": position is not finite (" + format_value(c) + ")";
  b_.id[k] = id;
  b_.species[k] = type;
  b_.volume[k] = vol;
  b_.mass[k] = rho * vol;
  b_.x[3 * k] = x;
  b_.x[3 * k + 1] = y;
  b_.x[3 * k + 2] = zz;
  return {};
}

// Velocity k of the Velocities section from its line: the error, or empty.
std::string PeriDataParser::velocity_line(std::string_view t, std::size_t k) {
  std::int64_t id = 0;
  double vx = 0, vy = 0, vz = 0;
  Tokens tk(t);
  if (!(tk.next(id) && tk.next(vx) && tk.next(vy) && tk.next(vz))) return "expected 'id vx vy vz'";
  for (const double c : {vx, vy, vz})
    if (!std::isfinite(c)) return "atom " + std::to_string(id) + ": velocity is not finite (" + format_value(c) + ")";
  vel_id_[k] = id;
  vel_[3 * k] = vx;
  vel_[3 * k + 1] = vy;
  vel_[3 * k + 2] = vz;
  return {};
}

// The gathered blocks in parallel, each line into its place. Atoms past the header's count are an
// error at the first of them (after that line's own error): only one past it is parsed. Throws
// the error of the first bad line in the file.
void PeriDataParser::parse_data(std::string_view text) {
  const std::size_t keep = natoms_ > 0 ? std::min(atoms_, static_cast<std::size_t>(natoms_)) : atoms_;
  const std::size_t parsed = std::min(atoms_, keep + 1);
  b_.id.resize(parsed);
  b_.species.resize(parsed);
  b_.volume.resize(parsed);
  b_.mass.resize(parsed);
  b_.x.resize(3 * parsed);
  vel_id_.resize(vels_);
  vel_.resize(3 * vels_);
  constexpr long kNone = std::numeric_limits<long>::max();
  const std::size_t na = atom_blocks_.size(), nb = na + vel_blocks_.size();
  std::vector<long> bad(nb, kNone);  // per block: its first bad line
  std::vector<std::string> what(nb);
  long excess = kNone;  // the line of atom `keep` when there are more atoms than the header's
#pragma omp parallel for schedule(dynamic) if (atoms_ + vels_ >= 2 * kBlockLines)
  for (std::size_t q = 0; q < nb; ++q) {
    const bool atoms = q < na;
    const Block& bl = atoms ? atom_blocks_[q] : vel_blocks_[q - na];
    std::size_t k = bl.first;
    long ln = bl.lineno;
    for (std::size_t a = bl.begin; a < bl.end; ++ln) {
      const std::size_t e = std::min(text.find('\n', a), bl.end);
      const std::string_view t = trim_comment(text.substr(a, e - a));
      a = e + 1;
      if (t.empty()) continue;
      if (atoms && k >= parsed) break;
      std::string err = atoms ? atom_line(t, k) : velocity_line(t, k);
      if (!err.empty()) {
        bad[q] = ln;
        what[q] = std::move(err);
        break;
      }
      if (atoms && k == keep) excess = ln;  // one block holds atom `keep`
      ++k;
    }
  }
  const auto first = static_cast<std::size_t>(std::min_element(bad.begin(), bad.end()) - bad.begin());
  if (first < nb && bad[first] < excess) {
    lineno_ = bad[first];
    fail(what[first]);
  }
  if (excess != kNone) {
    lineno_ = excess;
    fail("more atoms than the header's " + std::to_string(natoms_));
  }
}

void PeriDataParser::parse(std::string_view text) {
  long lineno = 0;
  try {
    for (std::size_t a = 0; a < text.size();) {
      const std::size_t e = std::min(text.find('\n', a), text.size());
      if (++lineno > 1) line(text.substr(a, e - a), a, lineno);  // line 1: the title
      a = e + 1;
    }
  } catch (const Error&) {
    parse_data(text);  // an earlier data line's error comes first
    throw;
  }
  parse_data(text);
}

void PeriDataParser::finish() {
  if (natoms_ < 0) throw Error(file_ + ": no 'atoms' count in the header");
  if (static_cast<std::int64_t>(b_.id.size()) != natoms_)
    throw Error(file_ + ": header says " + std::to_string(natoms_) + " atoms, Atoms section has " +
                std::to_string(b_.id.size()));
  b_.velocity.assign(3 * b_.id.size(), 0.0);
  b_.no_fail.assign(b_.id.size(), 0);
  if (vel_id_.empty()) return;
  // LAMMPS' write_data lists the velocities in the order of the atoms: then they go straight in.
  if (vel_id_.size() == b_.id.size() && std::equal(vel_id_.begin(), vel_id_.end(), b_.id.begin())) {
    b_.velocity = vel_;
    return;
  }
  std::vector<std::size_t> order(b_.id.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](auto p, auto q) { return b_.id[p] < b_.id[q]; });
  for (std::size_t k = 0; k < vel_id_.size(); ++k) {
    auto it = std::lower_bound(order.begin(), order.end(), vel_id_[k],
                               [&](std::size_t p, std::int64_t v) { return b_.id[p] < v; });
    if (it == order.end() || b_.id[*it] != vel_id_[k])
      throw Error(file_ + ": Velocities: unknown atom id " + std::to_string(vel_id_[k]));
    for (int d = 0; d < 3; ++d) b_.velocity[3 * *it + d] = vel_[3 * k + d];
  }
}

}  // namespace

Body read_lammps_peri_data(const std::filesystem::path& path, const std::string& unit_style) {
  const FileText file(path);
  Body b;
  b.units = unit_style;
  b.source = "lammps-data:" + path.string();
  b.kind = "lammps_peri";
  b.box.periodic = {false, false, false};
  PeriDataParser parser(path.string(), b);
  parser.parse(file.text());
  parser.finish();
  return b;
}

namespace {

// The region a lattice body fills: its bounding box [lo, hi] (periodic along `per`) and the test.
struct LatticeRegion {
  std::string shape;  // block | cylinder | sphere
  std::array<double, 3> lo{}, hi{};
  std::array<bool, 3> per{false, false, false};
  std::vector<double> c3;  // sphere centre
  double radius = 0, alo = 0, ahi = 0;
  int axis = 0;
  std::array<double, 2> c2{};  // cylinder centre (the two other coordinates)

  bool inside(const std::array<double, 3>& x, double eps) const;
};

bool LatticeRegion::inside(const std::array<double, 3>& x, double eps) const {
  if (shape == "block") {
    for (std::size_t d = 0; d < 3; ++d) {
      if (x[d] < lo[d] - eps) return false;
      if (per[d] ? x[d] >= hi[d] - eps : x[d] > hi[d] + eps) return false;
    }
    return true;
  }
  double r2 = 0;
  if (shape == "cylinder") {
    const auto ax = static_cast<std::size_t>(axis);
    if (x[ax] < alo - eps || x[ax] > ahi + eps) return false;
    int k = 0;
    for (std::size_t d = 0; d < 3; ++d)
      if (d != ax) {
        const double q = x[d] - c2[static_cast<std::size_t>(k++)];
        r2 += q * q;
      }
    return r2 <= radius * radius * (1 + 1e-12);
  }
  for (std::size_t d = 0; d < 3; ++d) {
    const double q = x[d] - c3[d];
    r2 += q * q;
  }
  return r2 <= radius * radius * (1 + 1e-12);
}

void read_block(const Config& cfg, const std::string& t, LatticeRegion& r) {
  const auto l = cfg.get_doubles(t + ".lo"), h = cfg.get_doubles(t + ".hi");
  if (l.size() != 3) cfg.fail(t + ".lo", "expected 3 numbers");
  if (h.size() != 3) cfg.fail(t + ".hi", "expected 3 numbers");
  for (std::size_t d = 0; d < 3; ++d) {
    r.lo[d] = l[d];
    r.hi[d] = h[d];
    if (!(r.hi[d] > r.lo[d])) cfg.fail(t + ".hi", "must exceed lo in every direction");
  }
  // periodic = "xyz" (any subset): the block is a periodic cell along those directions.
  const std::string p = cfg.get_string(t + ".periodic", "");
  for (char ch : p) {
    if (ch < 'x' || ch > 'z') cfg.fail(t + ".periodic", "expected letters from 'xyz', got '" + p + "'");
    r.per[static_cast<std::size_t>(ch - 'x')] = true;
  }
}

void read_cylinder(const Config& cfg, const std::string& t, LatticeRegion& r) {
  const std::string ax = cfg.get_choice(t + ".axis", {"x", "y", "z"});
  r.axis = ax == "x" ? 0 : ax == "y" ? 1 : 2;
  const auto c = cfg.get_doubles(t + ".center");
  if (c.size() != 2) cfg.fail(t + ".center", "expected 2 numbers (the two coordinates other than the axis)");
  r.c2 = {c[0], c[1]};
  r.radius = cfg.get_double(t + ".radius", Range::positive());
  r.alo = cfg.get_double(t + ".lo");
  r.ahi = cfg.get_double(t + ".hi");
  if (!(r.ahi > r.alo)) cfg.fail(t + ".hi", "must exceed lo");
  int k = 0;
  for (int d = 0; d < 3; ++d) {
    const auto du = static_cast<std::size_t>(d);
    if (d == r.axis) {
      r.lo[du] = r.alo;
      r.hi[du] = r.ahi;
    } else {
      r.lo[du] = r.c2[static_cast<std::size_t>(k)] - r.radius;
      r.hi[du] = r.c2[static_cast<std::size_t>(k)] + r.radius;
      ++k;
    }
  }
}

LatticeRegion read_region(const Config& cfg, const std::string& t) {
  LatticeRegion r;
  r.shape = cfg.get_choice(t + ".region", {"block", "cylinder", "sphere"});
  if (r.shape == "block") {
    read_block(cfg, t, r);
  } else if (r.shape == "cylinder") {
    read_cylinder(cfg, t, r);
  } else {
    r.c3 = cfg.get_doubles(t + ".center");
    if (r.c3.size() != 3) cfg.fail(t + ".center", "expected 3 numbers");
    r.radius = cfg.get_double(t + ".radius", Range::positive());
    for (std::size_t d = 0; d < 3; ++d) {
      r.lo[d] = r.c3[d] - r.radius;
      r.hi[d] = r.c3[d] + r.radius;
    }
  }
  return r;
}

// The lattice indices [i0, i1] per direction that cover the region (one site of margin).
void site_range(const Config& cfg, const std::string& t, const LatticeRegion& r, const std::vector<double>& origin,
                double a, std::array<long, 3>& i0, std::array<long, 3>& i1) {
  double sites = 1;
  for (std::size_t d = 0; d < 3; ++d) {
    const double f0 = std::floor((r.lo[d] - origin[d]) / a) - 1, f1 = std::ceil((r.hi[d] - origin[d]) / a) + 1;
    sites *= f1 - f0 + 1;
    if (!(sites < 2147483647.0) || !(std::abs(f0) < 1e15) || !(std::abs(f1) < 1e15))  // node indices are 32-bit
      cfg.fail(t + ".spacing", "the region spans " + format_value(sites) + " lattice sites along the first " +
                                   std::to_string(d + 1) +
                                   " axes (more than 2^31 - 1 nodes): spacing too small or region too large");
    i0[d] = static_cast<long>(f0);
    i1[d] = static_cast<long>(f1);
  }
}

std::vector<double> vec3_or_zero(const Config& cfg, const std::string& key) {
  std::vector<double> v = cfg.has(key) ? cfg.get_doubles(key) : std::vector<double>{0, 0, 0};
  if (v.size() != 3) cfg.fail(key, "expected 3 numbers");
  return v;
}

}  // namespace

Body lattice_body(const Config& cfg, const std::string& t, const std::string& unit_style) {
  Body b;
  b.units = unit_style;
  const double a = cfg.get_double(t + ".spacing", Range::positive());
  const LatticeRegion r = read_region(cfg, t);
  const double rho = cfg.get_double(t + ".density", Range::positive());
  const double vol = cfg.get_double(t + ".volume", a * a * a, Range::positive());
  const std::vector<double> origin = vec3_or_zero(cfg, t + ".origin");
  const std::vector<double> vel = vec3_or_zero(cfg, t + ".velocity");
  b.lattice_spacing = a;
  b.source = "lattice:" + r.shape;
  b.kind = "lattice";
  b.box.periodic = r.per;
  std::array<long, 3> i0{}, i1{};
  site_range(cfg, t, r, origin, a, i0, i1);
  const double eps = 1e-9 * a;
  std::int64_t id = 1;
  for (long k = i0[2]; k <= i1[2]; ++k)
    for (long j = i0[1]; j <= i1[1]; ++j)
      for (long i = i0[0]; i <= i1[0]; ++i) {
        const std::array<double, 3> x{origin[0] + static_cast<double>(i) * a, origin[1] + static_cast<double>(j) * a,
                                      origin[2] + static_cast<double>(k) * a};
        if (!r.inside(x, eps)) continue;
        b.id.push_back(id++);
        b.species.push_back(1);
        b.x.insert(b.x.end(), x.begin(), x.end());
        b.velocity.insert(b.velocity.end(), vel.begin(), vel.end());
        b.volume.push_back(vol);
        b.mass.push_back(rho * vol);
      }
  b.no_fail.assign(b.id.size(), 0);
  for (std::size_t d = 0; d < 3; ++d) {
    b.box.lo[d] = r.lo[d];
    b.box.len[d] = r.hi[d] - r.lo[d];
  }
  body::validate(b, cfg.where(t + ".region"));
  return b;
}

namespace {
std::uint64_t spread3(std::uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}
}  // namespace

void complete_for_engine(Body& b) {
  const std::size_t n = b.nodes();
  if (b.id.empty()) {
    b.id.resize(n);
    std::iota(b.id.begin(), b.id.end(), 1);
  }
  if (b.species.empty()) b.species.assign(n, 1);
  if (b.velocity.empty()) b.velocity.assign(3 * n, 0.0);
  if (b.no_fail.empty()) b.no_fail.assign(n, 0);
  if (!(b.lattice_spacing > 0)) b.lattice_spacing = b.spacing();
}

std::vector<std::size_t> sort_morton(Body& b) {
  complete_for_engine(b);  // ids name the nodes as given, before they are reordered
  const std::size_t n = b.nodes();
  std::array<double, 3> mn{1e300, 1e300, 1e300};
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t d = 0; d < 3; ++d) mn[d] = std::min(mn[d], b.x[3 * i + d]);
  const double cell = b.spacing() > 0 ? b.spacing() : 1.0;
  std::vector<std::uint64_t> code(n);
  for (std::size_t i = 0; i < n; ++i) {
    std::uint64_t c = 0;
    for (std::size_t d = 0; d < 3; ++d) {
      // Cell index clamped to the code's 21 bits per axis before the conversion (a body
      // spanning more cells, e.g. one coordinate 1e94, only shares the last code: locality,
      // not correctness; converting an out-of-range double to an integer is undefined).
      const double q = std::floor((b.x[3 * i + d] - mn[d]) / cell + 0.5);
      c |= spread3(static_cast<std::uint64_t>(std::clamp(q, 0.0, 2097151.0))) << d;
    }
    code[i] = c;
  }
  std::vector<std::size_t> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  std::stable_sort(perm.begin(), perm.end(), [&](auto p, auto q) { return code[p] < code[q]; });
  body::permute_nodes(b, perm);
  return perm;
}

}  // namespace cg::pd
