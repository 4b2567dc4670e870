#include "cg/dispersion/trajectory_modes.hpp"

#include <fftw3.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include "cg/core/error.hpp"
#include "cg/core/progress.hpp"
#include "cg/core/units.hpp"
#include "cg/io/h5md.hpp"

namespace cg::dispersion {
namespace {
using V3 = Eigen::Vector3d;
using cplx = std::complex<double>;
constexpr double kTwoPi = 2 * std::numbers::pi;

// One complex 3D FFT of the cell grid, reused for every field and frame.
class GridFft {
 public:
  explicit GridFft(const std::array<int, 3>& n) : size_(static_cast<std::size_t>(n[0]) * n[1] * n[2]) {
    in_ = fftw_alloc_complex(size_);
    out_ = fftw_alloc_complex(size_);
    plan_ = fftw_plan_dft_3d(n[0], n[1], n[2], in_, out_, FFTW_FORWARD, FFTW_ESTIMATE);
    if (!plan_) throw Error("FFTW could not plan a " + std::to_string(size_) + "-point transform");
  }
  ~GridFft() {
    fftw_destroy_plan(plan_);
    fftw_free(in_);
    fftw_free(out_);
  }
  GridFft(const GridFft&) = delete;
  GridFft& operator=(const GridFft&) = delete;
  void set(std::size_t i, double v) {
    in_[i][0] = v;
    in_[i][1] = 0;
  }
  void run() { fftw_execute(plan_); }
  cplx out(std::size_t i) const { return {out_[i][0], out_[i][1]}; }

 private:
  std::size_t size_;
  fftw_complex *in_ = nullptr, *out_ = nullptr;
  fftw_plan plan_ = nullptr;
};

struct Selection {
  std::vector<std::size_t> frames;
};

// Sequential access to the selected frames, read in contiguous ranges of up to ~48 MB.
class FrameStream {
 public:
  FrameStream(const io::H5mdReader& rd, const std::vector<std::size_t>& frames, std::size_t natoms)
      : rd_(rd), frames_(frames), cap_(std::clamp<std::size_t>((std::size_t{6} << 20) / (6 * natoms + 1), 1, 4096)) {}
  const Frame& get(std::size_t k) {
    if (k < first_ || k >= first_ + count_) {
      std::size_t m = 1;
      while (k + m < frames_.size() && frames_[k + m] - frames_[k] < cap_) ++m;
      const std::size_t span = frames_[k + m - 1] - frames_[k] + 1;
      rd_.frames_into(frames_[k], span, buf_);
      pos_.assign(m, 0);
      for (std::size_t j = 0; j < m; ++j) pos_[j] = frames_[k + j] - frames_[k];
      first_ = k;
      count_ = m;
    }
    return buf_[pos_[k - first_]];
  }

 private:
  const io::H5mdReader& rd_;
  const std::vector<std::size_t>& frames_;
  std::size_t cap_, first_ = 0, count_ = 0;
  std::vector<Frame> buf_;
  std::vector<std::size_t> pos_;
};

Selection select_frames(const TrajectoryOptions& opt, std::size_t NF) {
  if (opt.first >= NF)
    throw UsageError(opt.where + ".first_frame: " + std::to_string(opt.first) + " is beyond the last frame (" +
                     std::to_string(NF) + " frames)");
  Selection s;
  for (std::size_t i = opt.first; i < NF && (opt.count == 0 || s.frames.size() < opt.count); i += opt.stride)
    s.frames.push_back(i);
  if (s.frames.size() < 2) throw UsageError(opt.where + ": fewer than 2 frames selected");
  return s;
}

bool same_box(const Box& a, const Box& b) {
  const double tol = 1e-9 * std::max({a.len[0], a.len[1], a.len[2]});
  for (int j = 0; j < 3; ++j)
    if (std::abs(a.len[j] - b.len[j]) > tol) return false;
  return std::abs(a.xy - b.xy) <= tol && std::abs(a.xz - b.xz) <= tol && std::abs(a.yz - b.yz) <= tol;
}

V3 centre_of_mass(const Frame& f, const std::vector<double>& m) {
  V3 c = V3::Zero();
  double M = 0;
  for (std::size_t i = 0; i < m.size(); ++i) {
    c += m[i] * f.unwrapped(i);
    M += m[i];
  }
  return c / M;
}
}  // namespace

namespace {
struct MeanPass {
  std::vector<double> mean;  // 3N unwrapped mean positions, centre-of-mass drift removed [L]
  Box box;
  V3 com0 = V3::Zero();  // centre of mass of the first frame
  double dt = 0;         // time between the frames used
};

// Pass 1: mean positions; the box must stay fixed and the frames equally spaced in time.
MeanPass mean_positions(const io::H5mdReader& rd, const Selection& sel, const std::string& file) {
  const auto& m = rd.meta().mass;
  const std::size_t N = m.size();
  FrameStream stream(rd, sel.frames, N);
  MeanPass mp;
  mp.mean.assign(3 * N, 0.0);
  std::vector<double> times;
  for (std::size_t k = 0; k < sel.frames.size(); ++k) {
    const Frame& f = stream.get(k);
    for (double v : f.x)
      if (!std::isfinite(v))
        throw Error(file + ": frame " + std::to_string(sel.frames[k]) + " has non-finite positions");
    if (k == 0)
      mp.box = f.box, mp.com0 = centre_of_mass(f, m);
    else if (!same_box(f.box, mp.box))
      throw UsageError(file + ": the box changes at frame " + std::to_string(sel.frames[k]) +
                       "; phonons from a trajectory need a fixed box (NVE, NVT or Langevin, not NPT/NPH)");
    const V3 shift = centre_of_mass(f, m) - mp.com0;
    for (std::size_t i = 0; i < N; ++i) {
      const V3 x = f.unwrapped(i) - shift;
      for (int c = 0; c < 3; ++c) mp.mean[3 * i + static_cast<std::size_t>(c)] += x[c];
    }
    times.push_back(f.time);
  }
  for (double& v : mp.mean) v /= static_cast<double>(sel.frames.size());
  mp.dt = times[1] - times[0];
  for (std::size_t k = 1; k < times.size(); ++k)
    if (std::abs(times[k] - times[k - 1] - mp.dt) > 1e-6 * std::abs(mp.dt))
      throw UsageError(file + ": frames are not equally spaced in time (frame " + std::to_string(sel.frames[k]) + ")");
  if (!(mp.dt > 0)) throw Error(file + ": frame times do not increase");
  return mp;
}

// Path points commensurate with the box and their grid frequencies, without q = 0 and the
// reciprocal lattice vectors of the crystal (no fluctuation there).
void commensurate_points(const BrillouinPath& path, const Box& box, const Crystal& cr, const CellGrid& grid,
                         std::vector<KPoint>& pts, std::vector<std::size_t>& gidx, const std::string& file) {
  const int d = cr.dimension;
  const Eigen::Matrix3d Pt = cr.cell.transpose();
  for (const auto& p : path.commensurate(box.h(), d)) {
    const V3 r = Pt * p.q / kTwoPi;
    bool lattice_vector = true;
    for (int j = 0; j < d; ++j) lattice_vector = lattice_vector && std::abs(r[j] - std::round(r[j])) < 1e-7;
    std::size_t idx = 0;
    if (lattice_vector || !grid.frequency(p.q, idx)) continue;
    pts.push_back(p);
    gidx.push_back(idx);
  }
  if (pts.empty())
    throw UsageError(file +
                     ": no wave vector of the path (other than q = 0) is commensurate with the box; use a larger box");
}

// A per-atom field (3N, mass-weighted) to its normal coordinates at the chosen points:
// out[p][b d + alpha] = Nc^-1/2 sum_R f_{R b alpha} e^{-i q_p.(R + tau_b)}, one FFT per (b, alpha).
class ModeTransform {
 public:
  ModeTransform(const LatticeMap& map, const CellGrid& grid, const std::vector<KPoint>& pts,
                std::vector<std::size_t> gidx)
      : map_(map), fft_(grid.shape()), gidx_(std::move(gidx)), cell_(map.cell.size()) {
    const Crystal& cr = map.crystal;
    const double norm = 1.0 / std::sqrt(static_cast<double>(grid.size()));
    phase_.assign(pts.size(), std::vector<cplx>(cr.nbasis()));
    for (std::size_t p = 0; p < pts.size(); ++p)
      for (std::size_t b = 0; b < cr.nbasis(); ++b) phase_[p][b] = std::polar(norm, -pts[p].q.dot(cr.tau[b]));
    for (std::size_t i = 0; i < cell_.size(); ++i) cell_[i] = grid.index(map.cell[i]);
  }
  void operator()(const std::vector<double>& field, std::vector<Eigen::VectorXcd>& out) {
    const int d = map_.crystal.dimension;
    for (std::size_t b = 0; b < map_.crystal.nbasis(); ++b)
      for (int a = 0; a < d; ++a) {
        for (std::size_t i = 0; i < cell_.size(); ++i)
          if (static_cast<std::size_t>(map_.basis[i]) == b)
            fft_.set(cell_[i], field[3 * i + static_cast<std::size_t>(a)]);
        fft_.run();
        for (std::size_t p = 0; p < gidx_.size(); ++p)
          out[p][static_cast<Eigen::Index>(b * static_cast<std::size_t>(d)) + a] = fft_.out(gidx_[p]) * phase_[p][b];
      }
  }

 private:
  const LatticeMap& map_;
  GridFft fft_;
  std::vector<std::size_t> gidx_, cell_;
  std::vector<std::vector<cplx>> phase_;
};
}  // namespace

namespace {

void check_masses(const TrajectoryMeta& meta, const std::string& file) {
  const std::size_t N = meta.natoms();
  if (N == 0) throw Error(file + ": the trajectory has no particles");
  if (meta.mass.size() != N) throw Error(file + ": no per-particle masses");
  for (double m : meta.mass)
    if (!(m > 0) || !std::isfinite(m)) throw Error(file + ": non-positive or non-finite particle mass");
}

// The lattice of the sites: the mean positions, or the first frame's.
LatticeMap lattice_of(io::H5mdReader& rd, const MeanPass& mp, const TrajectoryOptions& opt, const std::string& file) {
  const auto& meta = rd.meta();
  const std::size_t N = meta.natoms();
  LatticeInput in;
  in.box = mp.box;
  in.dimension = meta.dimension;
  std::vector<double> first;
  if (opt.sites == "first_frame") {
    const Frame f0 = rd.frame(0);
    first.resize(3 * N);
    for (std::size_t i = 0; i < N; ++i) {
      const Eigen::Vector3d x = f0.unwrapped(i);
      for (int c = 0; c < 3; ++c) first[3 * i + static_cast<std::size_t>(c)] = x[c];
    }
  } else if (opt.sites != "mean") {
    throw UsageError(opt.where + ": sites must be \"mean\" or \"first_frame\" (got \"" + opt.sites + "\")");
  }
  in.x = opt.sites == "first_frame" ? &first : &mp.mean;
  in.cls.assign(meta.species.begin(), meta.species.end());
  in.species = in.cls;
  in.mass = meta.mass;
  in.tol = opt.tolerance > 0 ? opt.tolerance : default_tolerance(mp.box, meta.dimension, N);
  in.where = file;
  return find_lattice(in);
}

// Pass 2: the normal coordinates of every frame, outer products summed per block of frames
// (tm.G, tm.K), the velocity series when kept; returns sum m v^2 over the used dimensions.
double accumulate_modes(io::H5mdReader& rd, const Selection& sel, const MeanPass& mp, ModeTransform& transform,
                        bool vel, bool keep_series, const std::string& file, TrajectoryModes& tm) {
  const auto& meta = rd.meta();
  const std::size_t N = meta.natoms(), F = sel.frames.size(), P = tm.points.size();
  const int d = meta.dimension;
  const std::size_t nd = tm.map.crystal.nbasis() * static_cast<std::size_t>(d);
  const auto B = tm.G.size();
  const auto ndi = static_cast<Eigen::Index>(nd);
  std::vector<Eigen::VectorXcd> w(P, Eigen::VectorXcd(ndi)), wd = w;
  std::vector<double> field(3 * N);
  double kinetic = 0;
  Progress bar("trajectory modes", F);
  rd.set_read_parts(vel, false);
  FrameStream stream(rd, sel.frames, N);
  for (std::size_t k = 0; k < F; ++k) {
    const Frame& f = stream.get(k);
    const std::size_t blk = k * B / F;
    const V3 shift = centre_of_mass(f, meta.mass) - mp.com0;
    for (std::size_t i = 0; i < N; ++i) {
      const V3 u = f.unwrapped(i) - shift - V3(mp.mean[3 * i], mp.mean[3 * i + 1], mp.mean[3 * i + 2]);
      for (int c = 0; c < 3; ++c) field[3 * i + static_cast<std::size_t>(c)] = std::sqrt(meta.mass[i]) * u[c];
    }
    transform(field, w);
    if (vel) {
      for (std::size_t i = 0; i < 3 * N; ++i) {
        if (!std::isfinite(f.v[i]))
          throw Error(file + ": frame " + std::to_string(sel.frames[k]) + " has non-finite velocities");
        field[i] = std::sqrt(meta.mass[i / 3]) * f.v[i];
        if (static_cast<int>(i % 3) < d) kinetic += field[i] * field[i];
      }
      transform(field, wd);
    }
    for (std::size_t p = 0; p < P; ++p) {
      tm.G[blk][p] += w[p] * w[p].adjoint();
      if (vel) tm.K[blk][p] += wd[p] * wd[p].adjoint();
      if (keep_series)
        std::copy(wd[p].data(), wd[p].data() + nd, tm.wdot[p].begin() + static_cast<std::ptrdiff_t>(k * nd));
    }
    ++tm.block_frames[blk];
    bar.tick();
  }
  bar.done();
  return kinetic;
}

}  // namespace

TrajectoryModes trajectory_modes(const std::string& file, const BrillouinPath& path, const TrajectoryOptions& opt,
                                 bool keep_series) {
  io::H5mdReader rd(file);
  const auto& meta = rd.meta();
  check_masses(meta, file);
  const std::size_t N = meta.natoms();
  const bool vel = opt.velocities && rd.has_velocity();
  if (keep_series && !vel) throw UsageError(file + ": the spectral energy density needs velocities in the trajectory");
  const Selection sel = select_frames(opt, rd.frames());
  const std::size_t F = sel.frames.size();
  const int d = meta.dimension;
  TrajectoryModes tm;
  tm.units = meta.units;
  tm.frames = F;
  rd.set_read_parts(false, false);  // pass 1 needs positions only
  const MeanPass mp = mean_positions(rd, sel, file);
  tm.sample_dt = mp.dt;
  // Fluctuations are averages over frames: fewer than 4 per jackknife block are noise, not a curve.
  if (F < 4 * static_cast<std::size_t>(std::max(1, opt.blocks)))
    throw UsageError(file + ": " + std::to_string(F) +
                     " frames selected; the fluctuation and SED estimates need at least " +
                     std::to_string(4 * std::max(1, opt.blocks)) +
                     " (4 per jackknife block, blocks = " + std::to_string(opt.blocks) +
                     "): write frames more often (cg-md run.sample_every, cg-pd run.dump_every)");
  tm.map = lattice_of(rd, mp, opt, file);
  const CellGrid grid(tm.map);
  std::vector<std::size_t> gidx;
  commensurate_points(path, mp.box, tm.map.crystal, grid, tm.points, gidx, file);
  const std::size_t P = tm.points.size(), nd = tm.map.crystal.nbasis() * static_cast<std::size_t>(d);
  ModeTransform transform(tm.map, grid, tm.points, gidx);
  const auto B = static_cast<std::size_t>(std::max(1, std::min<int>(opt.blocks, static_cast<int>(F))));
  const auto ndi = static_cast<Eigen::Index>(nd);
  tm.G.assign(B, std::vector<Eigen::MatrixXcd>(P, Eigen::MatrixXcd::Zero(ndi, ndi)));
  tm.K = tm.G;
  tm.block_frames.assign(B, 0);
  if (keep_series) tm.wdot.assign(P, std::vector<cplx>(F * nd));
  const double kinetic = accumulate_modes(rd, sel, mp, transform, vel, keep_series, file, tm);
  if (vel) tm.kT = kinetic * cg::units(meta.units).mvv2e / (static_cast<double>(F) * d * static_cast<double>(N - 1));
  std::ostringstream o;
  o << file << ": " << F << " frames every " << tm.sample_dt << " time units, " << N << " particles on " << grid.size()
    << " cells x " << tm.map.crystal.nbasis() << " sites (lattice found from "
    << (opt.sites == "first_frame" ? "the first frame" : "mean positions") << "), " << P << " commensurate path points";
  if (vel) o << ", kinetic k_B T = " << tm.kT;
  tm.notes.push_back(o.str());
  return tm;
}

}  // namespace cg::dispersion
