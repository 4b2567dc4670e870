#include "cg/density/run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <future>
#include <limits>
#include <memory>
#include <span>
#include <sstream>

#include "cg/core/error.hpp"
#include "cg/core/memory.hpp"
#include "cg/core/progress.hpp"
#include "cg/core/units.hpp"
#include "cg/density/conformance.hpp"
#include "cg/density/fields.hpp"
#include "cg/density/kernel.hpp"
#include "cg/density/keys.hpp"
#include "cg/density/statistics.hpp"
#include "cg/io/atomic_file.hpp"
#include "cg/io/h5md.hpp"
#include "cg/io/hdf5.hpp"
#include "cg/parallel/mpi.hpp"
#include "cg/potential/potential.hpp"

namespace cg::density {

namespace fs = std::filesystem;

namespace {

// The run's keys, every one set by read_spec (defaults: config_keys(), cg/density/keys.hpp).
struct Spec {
  std::size_t first = 0, stride = 0, count = 0;
  bool per_frame = false, stress = false, drift = false, per_atom = false, kinetic = false;
  int blocks = 0, threads = 0;
  Normalization norm = Normalization::grid;
  std::string reference;
  int kde_n = 0;
  double kde_hw = 0, kde_b = 0;
  std::string mono;
  int mono_axis = -1, mono_q = 0;
};

std::vector<double> box_edges(const Box& b) {  // rows a, b, c
  const Eigen::Matrix3d h = b.h();
  std::vector<double> e(9);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) e[3 * r + c] = h(c, r);
  return e;
}

// f: the kept fields only, point-major (FieldComputer::derive_selected layout).
void write_fields(const h5::Group& g, const std::vector<double>& f, const std::vector<hsize_t>& lead,
                  const std::vector<bool>& keep, const UnitSystem& u) {
  const int C = FieldComputer::kept_components(keep);
  const std::size_t P = f.size() / C;
  int off = 0;
  const auto& defs = field_defs();
  for (std::size_t d = 0; d < defs.size(); ++d) {
    if (!keep[d]) continue;
    const int nc = defs[d].components;
    std::vector<double> v(P * nc);
    for (std::size_t p = 0; p < P; ++p)
      for (int c = 0; c < nc; ++c) v[p * nc + c] = f[p * C + off + c];
    std::vector<hsize_t> dims = lead;
    if (nc > 1) dims.push_back(static_cast<hsize_t>(nc));
    g.write(defs[d].name, v, dims, u.unit(defs[d].dim));
    off += nc;
  }
}

// The frames, fields and statistics keys (NF frames in the trajectory).
Spec read_spec(const Config& cfg, std::size_t NF) {
  Spec sp;
  sp.first = static_cast<std::size_t>(cfg.get_int("frames.first"));
  sp.stride = static_cast<std::size_t>(cfg.get_int("frames.stride"));
  if (sp.first >= NF) cfg.fail("frames.first", "is beyond the last frame (" + std::to_string(NF) + " frames)");
  const std::size_t avail = (NF - sp.first + sp.stride - 1) / sp.stride;
  sp.count =
      static_cast<std::size_t>(cfg.get_int("frames.count", static_cast<std::int64_t>(avail), Range::at_least(1)));
  if (sp.count > avail) cfg.fail("frames.count", "only " + std::to_string(avail) + " frames available");
  sp.per_frame = cfg.get_bool("fields.per_frame");
  sp.stress = cfg.get_bool("fields.stress");
  sp.kinetic = cfg.get_bool("fields.kinetic");
  sp.per_atom = cfg.get_bool("statistics.per_atom");
  sp.blocks = static_cast<int>(cfg.get_int("statistics.blocks"));
  sp.drift = cfg.get_bool("statistics.remove_drift");
  sp.kde_n = static_cast<int>(cfg.get_int("statistics.kde_points"));
  if (sp.kde_n > 0) {
    sp.kde_hw = cfg.get_double("statistics.kde_half_width", Range::positive());
    sp.kde_b = cfg.get_double("statistics.kde_bandwidth", 4 * sp.kde_hw / sp.kde_n, Range::positive());
    if (sp.kde_b < 2 * sp.kde_hw / sp.kde_n)
      cfg.fail("statistics.kde_bandwidth", "must be at least the kde grid spacing 2 kde_half_width / kde_points");
  }
  sp.threads = static_cast<int>(cfg.get_int("run.threads"));
  sp.norm = cfg.get_choice("grid.normalize") == "grid" ? Normalization::grid : Normalization::analytic;
  sp.reference = cfg.get_string("conformance.reference", "");
  sp.mono = cfg.get_choice("conformance.monotone_axis");
  sp.mono_axis = sp.mono == "none" ? -1 : sp.mono[0] - 'x';
  sp.mono_q = static_cast<int>(cfg.get_int("conformance.quantiles"));
  if (sp.mono_axis >= 0 && sp.reference.empty())
    cfg.fail("conformance.monotone_axis", "needs a reference trajectory (conformance.reference or --reference)");
  if (!sp.per_atom && sp.kde_n > 0)
    cfg.fail("statistics.kde_points", "needs the per-atom statistics (statistics.per_atom = false)");
  if (!sp.per_atom && !sp.reference.empty())
    cfg.fail("statistics.per_atom",
             "conformance needs the per-atom statistics; remove the reference or set per_atom = true");
  return sp;
}

// The sampling points: grid.points, grid.shape, or a regular grid of spacing ~ radius/2.
Sampling read_sampling(const Config& cfg, const Kernel& K, const Box& b0) {
  Sampling S;
  if (cfg.has("grid.points")) {
    if (cfg.has("grid.shape")) cfg.fail("grid.points", "give either grid.shape or grid.points, not both");
    const auto flat = cfg.get_doubles("grid.points");
    if (flat.empty() || flat.size() % 3 != 0)
      cfg.fail("grid.points", "expected a flat list x1, y1, z1, x2, ... [length]");
    for (std::size_t i = 0; i < flat.size(); i += 3) S.points.emplace_back(flat[i], flat[i + 1], flat[i + 2]);
  }
  if (cfg.has("grid.shape")) {
    const auto v = cfg.get_ints("grid.shape", Range::between(1, 4096));
    if (v.size() != 3) cfg.fail("grid.shape", "expected [nx, ny, nz]");
    S.shape = {static_cast<int>(v[0]), static_cast<int>(v[1]), static_cast<int>(v[2])};
  } else if (S.points.empty()) {
    const double h =
        K.type() == KernelType::cell ? std::min({K.lengths()[0], K.lengths()[1], K.lengths()[2]}) : K.radius() / 2;
    for (int k = 0; k < 3; ++k) S.shape[k] = std::max(1, static_cast<int>(std::ceil(b0.len[k] / h)));
  }
  // ~40 doubles per grid point (the fields and their accumulators).
  check_fits_in_memory(static_cast<double>(S.size()) * 40 * 8,
                       cfg.where(cfg.has("grid.shape") ? "grid.shape" : "kernel.radius"), "the field grid");
  return S;
}

// The conformance reference trajectory (null without one): the same atoms and units.
std::unique_ptr<io::H5mdReader> open_reference(const Config& cfg, const Spec& sp, const fs::path& input,
                                               const TrajectoryMeta& meta) {
  if (sp.reference.empty()) return nullptr;
  auto ref = std::make_unique<io::H5mdReader>(sp.reference);
  if (ref->meta().id != meta.id)
    throw UsageError(cfg.where("conformance.reference") + ": reference trajectory " + sp.reference +
                     " has a different atom set (ids) than " + input.string());
  if (ref->meta().units != meta.units)
    throw UsageError(sp.reference + ": units '" + ref->meta().units + "' differ from '" + meta.units + "'");
  if (ref->frames() == 0) throw Error(sp.reference + ": the reference trajectory has no frames");
  return ref;
}

// Which of field_defs() are computed: no velocity fields without velocities, no potential parts
// without stress.
std::vector<bool> kept_fields(bool have_v, bool stress) {
  std::vector<bool> keep;
  for (const auto& d : field_defs()) {
    const std::string n = d.name;
    bool k = true;
    if (!have_v && (n == "momentum_density" || n == "velocity" || n == "kinetic_energy_density" ||
                    n == "stress_kinetic" || n == "temperature"))
      k = false;
    if (!stress && (n == "stress_potential" || n == "potential_energy_density" || n == "stress")) k = false;
    keep.push_back(k);
  }
  return keep;
}

// The output file under construction (rank 0) and its per-frame field datasets.
struct Output {
  std::unique_ptr<io::AtomicOutput> out;
  std::unique_ptr<h5::File> file;
  std::vector<std::unique_ptr<h5::Appendable<double>>> per_frame;  // field_defs() order, null if not kept
};

void create_output(Output& o, const fs::path& output, const Spec& sp, const std::vector<hsize_t>& lead,
                   const std::vector<bool>& keep, const UnitSystem& u) {
  o.out = std::make_unique<io::AtomicOutput>(output);
  o.file = std::make_unique<h5::File>(h5::File::create(o.out->temp_path()));
  if (!sp.per_frame) return;
  const auto fr = o.file->root().create("frames/fields");
  for (std::size_t d = 0; d < field_defs().size(); ++d) {
    const auto& def = field_defs()[d];
    std::vector<hsize_t> shape = lead;
    if (def.components > 1) shape.push_back(static_cast<hsize_t>(def.components));
    o.per_frame.push_back(keep[d] ? std::make_unique<h5::Appendable<double>>(fr, def.name, shape, u.unit(def.dim))
                                  : nullptr);
  }
}

// One frame's kept fields (compact layout, P x C) appended to the per-frame datasets.
void append_frame_fields(Output& o, const std::vector<double>& fields, std::size_t P, int C) {
  int off = 0;
  for (std::size_t d = 0; d < field_defs().size(); ++d) {
    const int nc = field_defs()[d].components;
    if (o.per_frame[d]) {
      std::vector<double> v(P * nc);
      for (std::size_t p = 0; p < P; ++p)
        for (int c = 0; c < nc; ++c) v[p * nc + c] = fields[p * C + off + c];
      o.per_frame[d]->append(v);
      off += nc;  // compact layout: kept fields only
    }
  }
}

// Everything the frame loop and the writers share.
struct DensityRun {
  DensityRun(const fs::path& input_, io::H5mdReader& rd_, const Spec& sp_, const Kernel& K_, const Sampling& S_,
             const FieldComputer& fc_, const std::vector<bool>& keep_, const Frame& f0_)
      : input(input_),
        rd(rd_),
        meta(rd_.meta()),
        u(cg::units(rd_.meta().units)),
        sp(sp_),
        K(K_),
        S(S_),
        fc(fc_),
        keep(keep_),
        f0(f0_) {}
  const fs::path& input;
  io::H5mdReader& rd;
  const TrajectoryMeta& meta;
  const UnitSystem& u;
  const Spec& sp;
  const Kernel& K;
  const Sampling& S;
  const FieldComputer& fc;
  const std::vector<bool>& keep;
  const Frame& f0;
  std::vector<hsize_t> lead;  // leading dimensions of a field: grid shape or point count
  int rank = 0, size = 1;
  bool mpi_on = false, have_v = false;
  MPI_Comm comm = MPI_COMM_NULL;
  std::size_t N = 0, P = 0;
  int C = 0;  // kept components per point (compact layout)
  // Accumulated by the frame loop (rank 0 unless stated).
  std::vector<double> sum;  // time average of the kept fields, P x C
  Eigen::Matrix3d hsum = Eigen::Matrix3d::Zero();
  Eigen::Vector3d losum = Eigen::Vector3d::Zero();
  std::vector<std::int64_t> steps;
  std::vector<double> times;
  std::vector<std::vector<double>> mono_def;  // per atom, the positions along the monotone axis
  Counters cnt;                               // this rank's
  double field_seconds = 0;                   // time in FieldComputer::accumulate (stamping) on this rank
  std::vector<double> acc;                    // raw accumulators (the sum of all frames' on the linear path)
  bool linear = false;                        // see run_frames
  double mean_frame() const { return 1.0 / static_cast<double>(sp.count); }
  // Frame 0 as a velocity-free FieldComputer input: what the stamp's channels and threads follow.
  FrameInput first_frame_kind() const { return {&f0.box, &f0.x, nullptr, &meta.mass, &meta.species}; }
};

// Frame q's fields on its owner rank: stamped into r.acc, derived into `fields` (or added
// straight to r.sum on one rank), sent to rank 0 from other ranks.
void field_frame(DensityRun& r, std::size_t q, std::size_t fi, Frame& fr, std::vector<double>& x,
                 std::vector<double>& fields, bool direct) {
  r.K.check_fits(fr.box.h(), fr.box.periodic, r.input.string() + ": frame " + std::to_string(fi));
  FrameInput in{&fr.box, &x, r.have_v ? &fr.v : nullptr, &r.meta.mass, &r.meta.species};
  const auto c0 = std::chrono::steady_clock::now();
  if (!r.linear) std::fill(r.acc.begin(), r.acc.end(), 0.0);
  r.fc.accumulate(in, r.acc, &r.cnt);
  const auto c1 = std::chrono::steady_clock::now();
  r.field_seconds += std::chrono::duration<double>(c1 - c0).count();
  if (r.linear) return;
  if (direct)
    r.fc.derive_selected(r.acc, r.fc.raw_channels(in), r.keep, r.sum, true);  // serial time average
  else
    r.fc.derive_selected(r.acc, r.fc.raw_channels(in), r.keep, fields, false);
  if (r.rank != 0)
    MPI_Send(fields.data(), static_cast<int>(fields.size()), MPI_DOUBLE, 0, static_cast<int>(q % 30000), r.comm);
}

// Rank 0's part of frame q: receive and add its fields, the per-atom statistics, the mean box,
// the per-frame output.
void collect_frame(DensityRun& r, Output& o, AtomStatistics& stats, std::size_t q, int owner, Frame& fr,
                   std::vector<double>& x, std::vector<double>& fields, bool direct) {
  if (owner != 0 && !r.linear) {
    fields.resize(r.P * r.C);
    MPI_Recv(fields.data(), static_cast<int>(fields.size()), MPI_DOUBLE, owner, static_cast<int>(q % 30000), r.comm,
             MPI_STATUS_IGNORE);
  }
  if (!direct && !r.linear)
    for (std::size_t i = 0; i < r.sum.size(); ++i) r.sum[i] += fields[i];
  if (r.sp.per_atom)
    stats.add(fr, std::move(x));
  else
    x.swap(fr.x);
  if (r.sp.mono_axis >= 0)
    for (std::size_t k = 0; k < r.N; ++k) r.mono_def[k].push_back(stats.last_positions()[3 * k + r.sp.mono_axis]);
  r.hsum += fr.box.h();
  r.losum += Eigen::Vector3d(fr.box.lo[0], fr.box.lo[1], fr.box.lo[2]);
  r.steps.push_back(fr.step);
  r.times.push_back(fr.time);
  if (r.sp.per_frame) append_frame_fields(o, fields, r.P, r.C);
}

// The frame loop: frame q on rank q mod size, rank 0 collecting. Only mass and number density
// (no velocities, no stress): the fields are linear in the raw accumulators, so every frame is
// stamped straight into one accumulator (no per-frame clearing or derivation); with MPI each rank
// sums its frames and the ranks' sums are added at the end (equal to the serial result to
// round-off; the per-frame path is bitwise rank-independent).
void run_frames(DensityRun& r, Output& o, AtomStatistics& stats) {
  const Spec& sp = r.sp;
  r.linear = !r.have_v && !sp.stress && !sp.per_frame;
  const bool direct = r.size == 1 && !sp.per_frame;
  Progress prog("cg-density", sp.count);
  std::vector<double> fields;  // reused between frames
  Frame fr;                    // reused: streaming the frames does not allocate
  std::vector<double> x;       // unwrapped positions (owner and rank 0); as stored without statistics
  // When the stamping leaves a thread idle (one rank, no stress, a one-thread stamp such as a
  // histogram) and there is no per-frame output, frame q + 1 is read on a helper thread while
  // frame q is stamped: the loop body then makes no HDF5 call, so the library is never entered
  // twice. (Beside a multi-threaded stamp the reader only takes a core from it: measured 34%
  // slower for a quartic kernel on 2 cores.)
  const FrameInput kind = r.first_frame_kind();
  const bool prefetch =
      r.size == 1 && !sp.per_frame && !sp.stress && r.fc.threads() > 1 && r.fc.atom_threads(kind) == 1;
  Frame ahead;             // the frame being read (declared before `next`, which joins first)
  std::future<void> next;  // the read of `ahead`
  auto read_ahead = [&](std::size_t q) {
    next = std::async(std::launch::async, [&r, &ahead, fi = sp.first + q * sp.stride] { r.rd.frame_into(fi, ahead); });
  };
  try {
    if (prefetch && sp.count > 0) read_ahead(0);
    for (std::size_t q = 0; q < sp.count; ++q) {
      const std::size_t fi = sp.first + q * sp.stride;
      const int owner = static_cast<int>(q % static_cast<std::size_t>(r.size));
      if (r.rank == owner || r.rank == 0) {
        if (prefetch) {
          next.get();
          std::swap(fr, ahead);
          if (q + 1 < sp.count) read_ahead(q + 1);
        } else {
          r.rd.frame_into(fi, fr);
        }
        if (fr.x.size() != 3 * r.N)
          throw Error(r.input.string() + ": frame " + std::to_string(fi) + " has a different atom count");
        if (sp.per_atom)
          x = unwrapped_positions(fr);
        else
          x.swap(fr.x);  // the fields see periodic images either way (swapped back below)
      }
      if (r.rank == owner) field_frame(r, q, fi, fr, x, fields, direct);
      if (r.rank == 0) {
        collect_frame(r, o, stats, q, owner, fr, x, fields, direct);
        prog.tick();
      }
    }
  } catch (const std::exception& e) {
    // Ranks exchange frames point to point: a failure on one rank cannot be reported through a
    // collective, so end the whole job (temporary outputs are removed on the signal).
    if (r.mpi_on && r.size > 1) {
      std::fprintf(stderr, "cg-density: rank %d: %s\n", r.rank, e.what());
      MPI_Abort(r.comm, dynamic_cast<const UsageError*>(&e) ? 2 : 1);
    }
    throw;
  }
  prog.done();
}

// The linear path's end: the ranks' accumulators summed (ranks without frames contribute zeros)
// and derived once on rank 0.
void reduce_linear(DensityRun& r) {
  const FrameInput kind = r.first_frame_kind();
  const int nch = r.fc.raw_channels(kind);
  r.acc.resize(r.P * static_cast<std::size_t>(nch), 0.0);
  if (r.mpi_on && r.size > 1)
    MPI_Reduce(r.rank == 0 ? MPI_IN_PLACE : r.acc.data(), r.acc.data(), static_cast<int>(r.acc.size()), MPI_DOUBLE,
               MPI_SUM, 0, r.comm);
  if (r.rank == 0) r.fc.derive_selected(r.acc, nch, r.keep, r.sum, false);
}

void write_parameters(const DensityRun& r, const h5::Group& root) {
  const auto& meta = r.meta;
  const auto& u = r.u;
  const Spec& sp = r.sp;
  const auto par = root.create("parameters");
  par.write_string("units", meta.units);
  par.write_string("potential", meta.potential);
  par.write_string("kernel", r.K.describe());
  par.write_string("normalization", sp.norm == Normalization::grid ? "grid" : "analytic");
  par.write_string("source", fs::absolute(r.input).string());
  par.write_scalar<double>("timestep", meta.timestep, u.unit(Dim::time));
  par.write_scalar<std::int64_t>("dimension", meta.dimension);
  par.write_scalar<std::int64_t>("frames_used", static_cast<std::int64_t>(sp.count));
  // The mean of the frames' recorded temperatures (what the statistics describe; cg-body keeps it).
  if (r.rd.has_thermo()) {
    const auto T = r.rd.observable("temperature");
    double tsum = 0;
    std::size_t tn = 0;
    for (std::size_t q = 0; q < sp.count; ++q) {
      const std::size_t fi = sp.first + q * sp.stride;
      if (fi < T.size() && std::isfinite(T[fi])) {
        tsum += T[fi];
        ++tn;
      }
    }
    if (tn > 0) par.write_scalar<double>("temperature", tsum / static_cast<double>(tn), u.unit(Dim::temperature));
  }
  par.write_scalar<std::int64_t>("first_frame", static_cast<std::int64_t>(sp.first));
  par.write_scalar<std::int64_t>("frame_stride", static_cast<std::int64_t>(sp.stride));
}

void write_box(const DensityRun& r, const h5::Group& root, const Box& mean_box) {
  const auto bx = root.create("box");
  bx.write("edges", box_edges(mean_box), {3, 3}, r.u.unit(Dim::length));
  bx.write("offset", std::vector<double>(mean_box.lo.begin(), mean_box.lo.end()), {3}, r.u.unit(Dim::length));
  const auto& p = r.f0.box.periodic;
  std::vector<std::uint8_t> per = {p[0], p[1], p[2]};
  bx.write("periodic", per, {3});
}

void write_atoms(const DensityRun& r, const h5::Group& root, const AtomStatistics& stats) {
  const auto& meta = r.meta;
  const auto& u = r.u;
  const std::size_t N = r.N;
  const auto at = root.create("atoms");
  at.write("id", meta.id);
  at.write("species", meta.species);
  at.write("mass", meta.mass, {static_cast<hsize_t>(N)}, u.unit(Dim::mass));
  at.set_attr("statistics", std::string(r.sp.per_atom ? "per_atom" : "none"));
  if (r.sp.per_atom) {
    at.write("mean_position", stats.mean(), {N, 3}, u.unit(Dim::length));
    at.write("covariance", stats.covariance(), {N, 3, 3}, u.unit(Dim::area));
    at.write("stderr_position", stats.stderr_mean(), {N, 3}, u.unit(Dim::length));
  }
  if (stats.kde_enabled()) {
    const auto n = static_cast<hsize_t>(stats.kde_n());
    at.write("kde", stats.kde(), {N, n, n, n}, u.unit(Dim::number_density));
    at.write("kde_origin", stats.kde_origin(), {N, 3}, u.unit(Dim::length));
    at.set_attr("spacing", 2 * stats.kde_half_width() / static_cast<double>(stats.kde_n()), "kde");
    at.set_attr("bandwidth", r.sp.kde_b, "kde");
  }
}

void write_grid(const DensityRun& r, const h5::Group& root, const Box& mean_box) {
  const auto gr = root.create("grid");
  const Sampling& S = r.S;
  if (S.is_grid()) {
    gr.write("shape", std::vector<std::int32_t>{S.shape[0], S.shape[1], S.shape[2]}, {3});
    gr.set_attr("layout",
                std::string("fractional cell centres ((i+1/2)/nx, (j+1/2)/ny, (k+1/2)/nz) of the box, i slowest"));
  }
  // Filled on the stamping threads straight into fresh memory (no zero-fill first): for a large
  // grid the page faults of this buffer are most of the cost.
  const std::unique_ptr<double[]> pts(new double[3 * r.P]);
  const auto P = static_cast<std::ptrdiff_t>(r.P);
#pragma omp parallel for schedule(static) num_threads(r.fc.threads()) if (P > 65536)
  for (std::ptrdiff_t p = 0; p < P; ++p) {
    const Eigen::Vector3d xp = S.position(static_cast<std::size_t>(p), mean_box);
    pts[3 * p] = xp[0], pts[3 * p + 1] = xp[1], pts[3 * p + 2] = xp[2];
  }
  std::vector<hsize_t> pd = r.lead;
  pd.push_back(3);
  gr.write("points", std::span<const double>(pts.get(), 3 * r.P), pd, r.u.unit(Dim::length));
}

// 1D monotone rearrangement per atom along the axis: y = F_p^{-1}(F_P(x)) is the piecewise
// linear map through (reference quantile, deformed quantile) at levels (j + 1/2)/Q.
void write_monotone(const DensityRun& r, const h5::Group& cg_, std::vector<std::vector<double>>& mono_ref,
                    std::vector<std::vector<double>>& mono_def) {
  const std::size_t N = r.N;
  const auto Q = static_cast<hsize_t>(r.sp.mono_q);
  std::vector<double> qr(N * Q), qd(N * Q);
  auto quantile = [](std::vector<double>& v, double level) {
    std::sort(v.begin(), v.end());
    const double pos = level * static_cast<double>(v.size()) - 0.5;
    if (pos <= 0) return v.front();
    if (pos >= static_cast<double>(v.size() - 1)) return v.back();
    const auto i = static_cast<std::size_t>(pos);
    const double t = pos - static_cast<double>(i);
    return (1 - t) * v[i] + t * v[i + 1];
  };
  for (std::size_t k = 0; k < N; ++k)
    for (hsize_t j = 0; j < Q; ++j) {
      const double level = (static_cast<double>(j) + 0.5) / static_cast<double>(Q);
      qr[k * Q + j] = quantile(mono_ref[k], level);
      qd[k * Q + j] = quantile(mono_def[k], level);
    }
  cg_.write("monotone_reference_quantiles", qr, {N, Q}, r.u.unit(Dim::length));
  cg_.write("monotone_deformed_quantiles", qd, {N, Q}, r.u.unit(Dim::length));
  cg_.set_attr("monotone_axis", r.sp.mono);
}

// /conformance: the reference statistics over all reference frames, the Gaussian transport map
// per atom, the displacements, the deformation gradient field and the monotone maps.
void write_conformance(DensityRun& r, const h5::Group& root, io::H5mdReader& ref, const AtomStatistics& stats,
                       const Box& mean_box) {
  const std::size_t N = r.N;
  const auto& u = r.u;
  const int mono_axis = r.sp.mono_axis;
  std::vector<std::vector<double>> mono_ref(mono_axis >= 0 ? N : 0);
  AtomStatistics rs(ref.meta().mass, ref.frames(), r.sp.blocks, r.sp.drift);
  Eigen::Matrix3d rh = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rl = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < ref.frames(); ++i) {
    const Frame f = ref.frame(i);
    rs.add(f);
    if (mono_axis >= 0)
      for (std::size_t k = 0; k < N; ++k) mono_ref[k].push_back(rs.last_positions()[3 * k + mono_axis]);
    rh += f.box.h();
    rl += Eigen::Vector3d(f.box.lo[0], f.box.lo[1], f.box.lo[2]);
  }
  const double ri = 1.0 / static_cast<double>(ref.frames());
  Box rbox = Box::from_h(rh * ri, {rl[0] * ri, rl[1] * ri, rl[2] * ri});
  rbox.periodic = r.f0.box.periodic;
  const auto X = rs.mean(), SX = rs.covariance(), y = stats.mean(), Sy = stats.covariance();
  const auto cg_ = root.create("conformance");
  cg_.set_attr("reference", fs::absolute(r.sp.reference).string());
  std::vector<double> A(9 * N, std::numeric_limits<double>::quiet_NaN()), disp(3 * N);
  for (std::size_t k = 0; k < N; ++k) {
    Eigen::Matrix3d SP, Sp;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) SP(a, b) = SX[9 * k + 3 * a + b], Sp(a, b) = Sy[9 * k + 3 * a + b];
    try {
      const Eigen::Matrix3d M = gaussian_transport(SP, Sp);
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) A[9 * k + 3 * a + b] = M(a, b);
    } catch (const Error&) {
      // degenerate reference distribution (e.g. T = 0): no map for this atom (NaN)
    }
    for (int a = 0; a < 3; ++a) disp[3 * k + a] = y[3 * k + a] - X[3 * k + a];
  }
  cg_.write("reference_mean_position", X, {N, 3}, u.unit(Dim::length));
  cg_.write("reference_covariance", SX, {N, 3, 3}, u.unit(Dim::area));
  cg_.write("gaussian_map", A, {N, 3, 3});
  cg_.write("displacement", disp, {N, 3}, u.unit(Dim::length));
  const auto F = deformation_gradient_field(r.K, r.S, rbox, mean_box, X, y);
  std::vector<hsize_t> fd = r.lead;
  fd.push_back(3);
  fd.push_back(3);
  cg_.write("deformation_gradient", F, fd);
  if (mono_axis >= 0) write_monotone(r, cg_, mono_ref, r.mono_def);
}

// Rank 0: the whole file from the loop's sums (everything but /provenance and the counters).
void write_result(DensityRun& r, Output& o, const AtomStatistics& stats, io::H5mdReader* ref) {
  const double inv = r.mean_frame();
  for (double& v : r.sum) v *= inv;
  Box mean_box = Box::from_h(r.hsum * inv, {r.losum[0] * inv, r.losum[1] * inv, r.losum[2] * inv});
  mean_box.periodic = r.f0.box.periodic;
  const h5::Group& root = o.file->root();
  root.set_attr("schema_version", static_cast<std::int64_t>(kSchemaVersion));
  root.set_attr("creator", std::string("cg-density"));
  root.set_attr("units", r.meta.units);
  write_parameters(r, root);
  write_box(r, root, mean_box);
  write_atoms(r, root, stats);
  write_grid(r, root, mean_box);
  write_fields(root.create("fields"), r.sum, r.lead, r.keep, r.u);
  if (r.sp.per_frame) {
    const auto fg = root.open("frames");
    fg.write("step", r.steps);
    fg.write("time", r.times, {static_cast<hsize_t>(r.times.size())}, r.u.unit(Dim::time));
  }
  if (ref) write_conformance(r, root, *ref, stats, mean_box);
}

// The potential the trajectory used (null when fields.stress is off; sp.stress cleared and
// *none set when the trajectory records none).
std::unique_ptr<potential::Potential> trajectory_potential(Spec& sp, const TrajectoryMeta& meta, const fs::path& input,
                                                           bool* none) {
  *none = false;
  if (!sp.stress) return nullptr;
  if (meta.potential.find_first_not_of(" \t\r\n") == std::string::npos) {
    sp.stress = false;
    *none = true;
    return nullptr;
  }
  return potential::make_potential_from_toml(meta.potential, input.string() + ":/parameters/potential");
}

// The content hashes for /provenance, computed in the background while the frames are processed.
struct InputHashes {
  std::future<std::string> input, ref;
  void start(const fs::path& in, const std::string& reference) {
    input = std::async(std::launch::async, [p = in] { return io::sha256_file(p); });
    if (!reference.empty())
      ref = std::async(std::launch::async, [p = fs::path(reference)] { return io::sha256_file(p); });
  }
};

// The stamping counters summed over the ranks (on rank 0).
DensitySummary summarize(const DensityRun& r) {
  double local[3] = {static_cast<double>(r.cnt.atom_stamps), static_cast<double>(r.cnt.bond_points), r.field_seconds},
         total[3] = {local[0], local[1], local[2]};
  if (r.mpi_on && r.size > 1) MPI_Reduce(local, total, 3, MPI_DOUBLE, MPI_SUM, 0, r.comm);
  DensitySummary sum_out;
  sum_out.natoms = r.N;
  sum_out.frames = r.sp.count;
  sum_out.points = r.P;
  sum_out.atom_stamps = total[0];
  sum_out.bond_points = total[1];
  sum_out.field_seconds = total[2];
  return sum_out;
}

// Rank 0: the counters, /provenance with the inputs' hashes, then the file committed.
void finish_output(Output& o, const DensitySummary& sum_out, io::Provenance& prov, const fs::path& input,
                   const std::string& reference, InputHashes& hashes) {
  const auto perf = o.file->root().require("parameters");
  perf.set_attr("atom_stamps", sum_out.atom_stamps);
  perf.set_attr("bond_points", sum_out.bond_points);
  prov.add_input(input, hashes.input.get());
  if (!reference.empty()) prov.add_input(reference, hashes.ref.get());
  io::write_provenance(o.file->root(), prov);
  o.file->close();
  o.out->commit();
}

}  // namespace

DensitySummary run_density(const fs::path& input, const Config& cfg, const fs::path& output, io::Provenance prov,
                           MPI_Comm comm) {
  cfg.ensure_bound(config_keys());
  const auto t0 = std::chrono::steady_clock::now();
  int rank = 0, size = 1, mpi_on = 0;
  MPI_Initialized(&mpi_on);
  if (mpi_on) {
    MPI_Comm_rank(comm, &rank);
    MPI_Comm_size(comm, &size);
  }
  io::H5mdReader rd(input);
  const auto& meta = rd.meta();
  const std::size_t N = meta.natoms(), NF = rd.frames();
  if (N == 0) throw Error(input.string() + ": the trajectory has no atoms");
  if (NF == 0) throw Error(input.string() + ": the trajectory has no frames");
  if (meta.mass.size() != N) throw Error(input.string() + ": no per-atom masses in the trajectory");
  const UnitSystem& u = cg::units(meta.units);
  Spec sp = read_spec(cfg, NF);

  const Frame f0 = rd.frame(sp.first);
  const Box& b0 = f0.box;
  const double R0 = Kernel::default_radius(b0.h(), b0.periodic, N, meta.dimension);
  Kernel K = Kernel::from_config(cfg, "kernel.", b0.len, R0);
  if (!cfg.has("kernel.radius") && K.type() != KernelType::cell && rank == 0)
    info("cg-density: kernel.radius = " + std::to_string(K.radius()) +
         " (default: 1.5 x the mean atomic spacing (V/N)^(1/d))");
  K.check_fits(b0.h(), b0.periodic, cfg.where(K.type() == KernelType::cell ? "kernel.half_widths" : "kernel.radius"));
  const Sampling S = read_sampling(cfg, K, b0);

  bool no_potential = false;
  const std::unique_ptr<potential::Potential> pot = trajectory_potential(sp, meta, input, &no_potential);
  const bool have_v = rd.has_velocity() && sp.kinetic;
  std::unique_ptr<io::H5mdReader> ref = open_reference(cfg, sp, input, meta);
  cfg.reject_unknown();
  if (no_potential && rank == 0)
    warn(input.string() +
         ": no potential recorded in /parameters/potential; stress and potential energy fields skipped");

  InputHashes hashes;
  if (rank == 0) hashes.start(input, sp.reference);
  // Positions and box, the velocities when used, the images for the per-atom statistics (the
  // fields see periodic images either way).
  rd.set_read_parts(have_v, false, sp.per_atom);

  const FieldComputer fc(K, S, sp.stress ? pot.get() : nullptr, u, sp.norm, sp.threads);
  const std::vector<bool> keep = kept_fields(have_v, sp.stress);
  DensityRun r(input, rd, sp, K, S, fc, keep, f0);
  r.lead = S.is_grid() ? std::vector<hsize_t>{static_cast<hsize_t>(S.shape[0]), static_cast<hsize_t>(S.shape[1]),
                                              static_cast<hsize_t>(S.shape[2])}
                       : std::vector<hsize_t>{static_cast<hsize_t>(S.size())};
  r.rank = rank, r.size = size, r.mpi_on = mpi_on != 0, r.have_v = have_v, r.comm = comm;
  r.N = N, r.P = S.size(), r.C = FieldComputer::kept_components(keep);
  r.sum.assign(r.P * static_cast<std::size_t>(r.C), 0.0);
  r.mono_def.resize(sp.mono_axis >= 0 ? N : 0);

  // Output file (rank 0), created only after validation.
  Output o;
  if (mpi_on && size > 1)
    rank0_do(comm, [&] { create_output(o, output, sp, r.lead, keep, u); });  // a failure here stops every rank
  else
    create_output(o, output, sp, r.lead, keep, u);

  AtomStatistics stats(meta.mass, sp.count, sp.blocks, sp.drift);
  if (sp.kde_n > 0 && rank == 0) stats.enable_kde(sp.kde_n, sp.kde_hw, sp.kde_b);
  run_frames(r, o, stats);
  if (r.linear) reduce_linear(r);
  if (rank == 0 && stats.kde_enabled())  // second pass: KDE around the now known means
    for (std::size_t q = 0; q < sp.count; ++q) stats.add_kde(rd.frame(sp.first + q * sp.stride));
  DensitySummary sum_out = summarize(r);
  if (rank != 0) return sum_out;
  write_result(r, o, stats, ref.get());
  sum_out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  finish_output(o, sum_out, prov, input, sp.reference, hashes);
  return sum_out;
}

}  // namespace cg::density
