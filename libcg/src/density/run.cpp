#include "cg/density/run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <future>
#include <limits>
#include <memory>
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

struct Spec {
  std::size_t first = 0, stride = 1, count = 0;
  bool per_frame = false, stress = true, drift = true, per_atom = true;
  int blocks = 5, threads = 0;
  Normalization norm = Normalization::grid;
  std::string reference;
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

  Spec sp;
  sp.first = static_cast<std::size_t>(cfg.get_int("frames.first", 0, Range::nonnegative()));
  sp.stride = static_cast<std::size_t>(cfg.get_int("frames.stride", 1, Range::at_least(1)));
  if (sp.first >= NF) cfg.fail("frames.first", "is beyond the last frame (" + std::to_string(NF) + " frames)");
  const std::size_t avail = (NF - sp.first + sp.stride - 1) / sp.stride;
  sp.count =
      static_cast<std::size_t>(cfg.get_int("frames.count", static_cast<std::int64_t>(avail), Range::at_least(1)));
  if (sp.count > avail) cfg.fail("frames.count", "only " + std::to_string(avail) + " frames available");
  sp.per_frame = cfg.get_bool("fields.per_frame", false);
  sp.stress = cfg.get_bool("fields.stress", true);
  const bool kinetic = cfg.get_bool("fields.kinetic", true);
  sp.per_atom = cfg.get_bool("statistics.per_atom", true);
  sp.blocks = static_cast<int>(cfg.get_int("statistics.blocks", 5, Range::between(1, 1000)));
  sp.drift = cfg.get_bool("statistics.remove_drift", true);
  const int kde_n = static_cast<int>(cfg.get_int("statistics.kde_points", 0, Range::between(0, 128)));
  double kde_hw = 0, kde_b = 0;
  if (kde_n > 0) {
    kde_hw = cfg.get_double("statistics.kde_half_width", Range::positive());
    kde_b = cfg.get_double("statistics.kde_bandwidth", 4 * kde_hw / kde_n, Range::positive());
    if (kde_b < 2 * kde_hw / kde_n)
      cfg.fail("statistics.kde_bandwidth", "must be at least the kde grid spacing 2 kde_half_width / kde_points");
  }
  sp.threads = static_cast<int>(cfg.get_int("run.threads", 0, Range::between(0, 1024)));
  sp.norm = cfg.get_choice("grid.normalize", {"grid", "analytic"}, "grid") == "grid" ? Normalization::grid
                                                                                     : Normalization::analytic;
  sp.reference = cfg.get_string("conformance.reference", "");
  const std::string mono = cfg.get_choice("conformance.monotone_axis", {"none", "x", "y", "z"}, "none");
  const int mono_axis = mono == "none" ? -1 : mono[0] - 'x';
  const int mono_q = static_cast<int>(cfg.get_int("conformance.quantiles", 19, Range::between(1, 1000)));
  if (mono_axis >= 0 && sp.reference.empty())
    cfg.fail("conformance.monotone_axis", "needs a reference trajectory (conformance.reference or --reference)");
  if (!sp.per_atom && kde_n > 0)
    cfg.fail("statistics.kde_points", "needs the per-atom statistics (statistics.per_atom = false)");
  if (!sp.per_atom && !sp.reference.empty())
    cfg.fail("statistics.per_atom",
             "conformance needs the per-atom statistics; remove the reference or set per_atom = true");

  const Frame f0 = rd.frame(sp.first);
  const Box& b0 = f0.box;
  const double R0 = Kernel::default_radius(b0.h(), b0.periodic, N, meta.dimension);
  Kernel K = Kernel::from_config(cfg, "kernel.", b0.len, R0);
  if (!cfg.has("kernel.radius") && K.type() != KernelType::cell && rank == 0)
    info("cg-density: kernel.radius = " + std::to_string(K.radius()) +
         " (default: 1.5 x the mean atomic spacing (V/N)^(1/d))");
  K.check_fits(b0.h(), b0.periodic, cfg.where(K.type() == KernelType::cell ? "kernel.half_widths" : "kernel.radius"));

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

  // The potential the trajectory used.
  std::unique_ptr<potential::Potential> pot;
  bool no_potential = false;
  if (sp.stress) {
    if (meta.potential.find_first_not_of(" \t\r\n") == std::string::npos) {
      sp.stress = false;
      no_potential = true;
    } else {
      pot = potential::make_potential_from_toml(meta.potential, input.string() + ":/parameters/potential");
    }
  }
  const bool have_v = rd.has_velocity() && kinetic;

  // Conformance reference: same atoms.
  std::unique_ptr<io::H5mdReader> ref;
  if (!sp.reference.empty()) {
    ref = std::make_unique<io::H5mdReader>(sp.reference);
    if (ref->meta().id != meta.id)
      throw UsageError(cfg.where("conformance.reference") + ": reference trajectory " + sp.reference +
                       " has a different atom set (ids) than " + input.string());
    if (ref->meta().units != meta.units)
      throw UsageError(sp.reference + ": units '" + ref->meta().units + "' differ from '" + meta.units + "'");
    if (ref->frames() == 0) throw Error(sp.reference + ": the reference trajectory has no frames");
  }
  cfg.reject_unknown();
  if (no_potential && rank == 0)
    warn(input.string() +
         ": no potential recorded in /parameters/potential; stress and potential energy fields skipped");

  // The content hashes for /provenance, in the background while the frames are processed.
  std::future<std::string> hash_input, hash_ref;
  if (rank == 0) {
    hash_input = std::async(std::launch::async, [p = input] { return io::sha256_file(p); });
    if (!sp.reference.empty())
      hash_ref = std::async(std::launch::async, [p = fs::path(sp.reference)] { return io::sha256_file(p); });
  }
  rd.set_read_parts(have_v, false);  // positions, images and box only (plus velocities when used)

  FieldComputer fc(K, S, sp.stress ? pot.get() : nullptr, u, sp.norm, sp.threads);
  const std::size_t P = S.size();
  std::vector<bool> keep;
  for (const auto& d : field_defs()) {
    const std::string n = d.name;
    bool k = true;
    if (!have_v && (n == "momentum_density" || n == "velocity" || n == "kinetic_energy_density" ||
                    n == "stress_kinetic" || n == "temperature"))
      k = false;
    if (!sp.stress && (n == "stress_potential" || n == "potential_energy_density" || n == "stress")) k = false;
    keep.push_back(k);
  }
  const int C = FieldComputer::kept_components(keep);  // kept components per point (compact layout)

  // Output file (rank 0), created only after validation.
  std::unique_ptr<io::AtomicOutput> out;
  std::unique_ptr<h5::File> file;
  std::vector<hsize_t> lead =
      S.is_grid() ? std::vector<hsize_t>{static_cast<hsize_t>(S.shape[0]), static_cast<hsize_t>(S.shape[1]),
                                         static_cast<hsize_t>(S.shape[2])}
                  : std::vector<hsize_t>{static_cast<hsize_t>(P)};
  std::vector<std::unique_ptr<h5::Appendable<double>>> per_frame;
  auto create_output = [&] {
    out = std::make_unique<io::AtomicOutput>(output);
    file = std::make_unique<h5::File>(h5::File::create(out->temp_path()));
    if (sp.per_frame) {
      const auto fr = file->root().create("frames/fields");
      int off = 0;
      for (std::size_t d = 0; d < field_defs().size(); ++d) {
        const auto& def = field_defs()[d];
        std::vector<hsize_t> shape = lead;
        if (def.components > 1) shape.push_back(static_cast<hsize_t>(def.components));
        per_frame.push_back(keep[d] ? std::make_unique<h5::Appendable<double>>(fr, def.name, shape, u.unit(def.dim))
                                    : nullptr);
        off += def.components;
      }
    }
  };
  if (mpi_on && size > 1)
    rank0_do(comm, [&] { create_output(); });  // a failure here stops every rank
  else
    create_output();

  AtomStatistics stats(meta.mass, sp.count, sp.blocks, sp.drift);
  std::vector<std::vector<double>> mono_def(mono_axis >= 0 ? N : 0), mono_ref(mono_axis >= 0 ? N : 0);
  if (kde_n > 0 && rank == 0) stats.enable_kde(kde_n, kde_hw, kde_b);
  std::vector<double> sum(P * static_cast<std::size_t>(C), 0.0);
  Eigen::Matrix3d hsum = Eigen::Matrix3d::Zero();

  Eigen::Vector3d losum = Eigen::Vector3d::Zero();
  std::vector<std::int64_t> steps;
  std::vector<double> times;
  Counters cnt;
  Progress prog("cg-density", sp.count);
  std::vector<double> fields, acc;  // reused between frames
  // Only mass and number density (no velocities, no stress): the fields are linear in the raw
  // accumulators, so every frame is stamped straight into one accumulator (no per-frame clearing
  // or derivation); with MPI each rank sums its frames and the ranks' sums are added at the end
  // (equal to the serial result to round-off; the per-frame path below is bitwise rank-independent).
  const bool linear = !have_v && !sp.stress && !sp.per_frame;
  const bool direct = size == 1 && !sp.per_frame;
  double field_seconds = 0;  // time in FieldComputer::raw (stamping) on this rank
  Frame fr;                  // reused: streaming the frames does not allocate
  std::vector<double> x;     // unwrapped positions (owner and rank 0); as stored without statistics
  try {
    for (std::size_t q = 0; q < sp.count; ++q) {
      const std::size_t fi = sp.first + q * sp.stride;
      const int owner = static_cast<int>(q % static_cast<std::size_t>(size));
      const bool need_frame = rank == owner || rank == 0;
      if (need_frame) {
        rd.frame_into(fi, fr);
        if (fr.x.size() != 3 * N)
          throw Error(input.string() + ": frame " + std::to_string(fi) + " has a different atom count");
        if (sp.per_atom)
          x = unwrapped_positions(fr);
        else
          x.swap(fr.x);  // the fields see periodic images either way (swapped back below)
      }
      if (rank == owner) {
        K.check_fits(fr.box.h(), fr.box.periodic, input.string() + ": frame " + std::to_string(fi));
        FrameInput in{&fr.box, &x, have_v ? &fr.v : nullptr, &meta.mass, &meta.species};
        const auto c0 = std::chrono::steady_clock::now();
        if (!linear) std::fill(acc.begin(), acc.end(), 0.0);
        fc.accumulate(in, acc, &cnt);
        const auto c1 = std::chrono::steady_clock::now();
        field_seconds += std::chrono::duration<double>(c1 - c0).count();
        if (!linear) {
          if (direct)
            fc.derive_selected(acc, fc.raw_channels(in), keep, sum, true);  // serial time average
          else
            fc.derive_selected(acc, fc.raw_channels(in), keep, fields, false);
          if (rank != 0)
            MPI_Send(fields.data(), static_cast<int>(fields.size()), MPI_DOUBLE, 0, static_cast<int>(q % 30000), comm);
        }
      }
      if (rank == 0) {
        if (owner != 0 && !linear) {
          fields.resize(P * C);
          MPI_Recv(fields.data(), static_cast<int>(fields.size()), MPI_DOUBLE, owner, static_cast<int>(q % 30000), comm,
                   MPI_STATUS_IGNORE);
        }
        if (!direct && !linear)
          for (std::size_t i = 0; i < sum.size(); ++i) sum[i] += fields[i];
        if (sp.per_atom)
          stats.add(fr, std::move(x));
        else
          x.swap(fr.x);
        if (mono_axis >= 0)
          for (std::size_t k = 0; k < N; ++k) mono_def[k].push_back(stats.last_positions()[3 * k + mono_axis]);
        hsum += fr.box.h();

        losum += Eigen::Vector3d(fr.box.lo[0], fr.box.lo[1], fr.box.lo[2]);
        steps.push_back(fr.step);
        times.push_back(fr.time);
        if (sp.per_frame) {
          int off = 0;
          for (std::size_t d = 0; d < field_defs().size(); ++d) {
            const int nc = field_defs()[d].components;
            if (per_frame[d]) {
              std::vector<double> v(P * nc);
              for (std::size_t p = 0; p < P; ++p)
                for (int c = 0; c < nc; ++c) v[p * nc + c] = fields[p * C + off + c];
              per_frame[d]->append(v);
              off += nc;  // compact layout: kept fields only
            }
          }
        }
        prog.tick();
      }
    }
  } catch (const std::exception& e) {
    // Ranks exchange frames point to point: a failure on one rank cannot be reported through a
    // collective, so end the whole job (temporary outputs are removed on the signal).
    if (mpi_on && size > 1) {
      std::fprintf(stderr, "cg-density: rank %d: %s\n", rank, e.what());
      MPI_Abort(comm, dynamic_cast<const UsageError*>(&e) ? 2 : 1);
    }
    throw;
  }
  prog.done();
  if (linear) {
    // Sum of the frames' accumulators (ranks without frames contribute zeros).
    const FrameInput kind{&b0, &f0.x, nullptr, &meta.mass, &meta.species};
    const int nch = fc.raw_channels(kind);
    acc.resize(P * static_cast<std::size_t>(nch), 0.0);
    if (mpi_on && size > 1)
      MPI_Reduce(rank == 0 ? MPI_IN_PLACE : acc.data(), acc.data(), static_cast<int>(acc.size()), MPI_DOUBLE, MPI_SUM,
                 0, comm);
    if (rank == 0) fc.derive_selected(acc, nch, keep, sum, false);
  }
  if (rank == 0 && stats.kde_enabled())  // second pass: KDE around the now known means
    for (std::size_t q = 0; q < sp.count; ++q) stats.add_kde(rd.frame(sp.first + q * sp.stride));
  double local[3] = {static_cast<double>(cnt.atom_stamps), static_cast<double>(cnt.bond_points), field_seconds},
         total[3] = {local[0], local[1], local[2]};
  if (mpi_on && size > 1) MPI_Reduce(local, total, 3, MPI_DOUBLE, MPI_SUM, 0, comm);

  DensitySummary sum_out;
  sum_out.natoms = N;
  sum_out.frames = sp.count;
  sum_out.points = P;
  sum_out.atom_stamps = total[0];
  sum_out.bond_points = total[1];
  sum_out.field_seconds = total[2];
  if (rank != 0) return sum_out;

  const double inv = 1.0 / static_cast<double>(sp.count);
  for (double& v : sum) v *= inv;
  Box mean_box = Box::from_h(hsum * inv, {losum[0] * inv, losum[1] * inv, losum[2] * inv});
  mean_box.periodic = b0.periodic;

  const h5::Group& root = file->root();
  root.set_attr("schema_version", static_cast<std::int64_t>(kSchemaVersion));
  root.set_attr("creator", std::string("cg-density"));
  root.set_attr("units", meta.units);
  {
    const auto par = root.create("parameters");
    par.write_string("units", meta.units);
    par.write_string("potential", meta.potential);
    par.write_string("kernel", K.describe());
    par.write_string("normalization", sp.norm == Normalization::grid ? "grid" : "analytic");
    par.write_string("source", fs::absolute(input).string());
    par.write_scalar<double>("timestep", meta.timestep, u.unit(Dim::time));
    par.write_scalar<std::int64_t>("dimension", meta.dimension);
    par.write_scalar<std::int64_t>("frames_used", static_cast<std::int64_t>(sp.count));
    // The mean of the frames' recorded temperatures (what the statistics describe; cg-body keeps it).
    if (rd.has_thermo()) {
      const auto T = rd.observable("temperature");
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
  {
    const auto bx = root.create("box");
    bx.write("edges", box_edges(mean_box), {3, 3}, u.unit(Dim::length));
    bx.write("offset", std::vector<double>(mean_box.lo.begin(), mean_box.lo.end()), {3}, u.unit(Dim::length));
    std::vector<std::uint8_t> per = {b0.periodic[0], b0.periodic[1], b0.periodic[2]};
    bx.write("periodic", per, {3});
  }
  {
    const auto at = root.create("atoms");
    at.write("id", meta.id);
    at.write("species", meta.species);
    at.write("mass", meta.mass, {static_cast<hsize_t>(N)}, u.unit(Dim::mass));
    at.set_attr("statistics", std::string(sp.per_atom ? "per_atom" : "none"));
    if (sp.per_atom) {
      at.write("mean_position", stats.mean(), {N, 3}, u.unit(Dim::length));
      at.write("covariance", stats.covariance(), {N, 3, 3}, u.unit(Dim::area));
      at.write("stderr_position", stats.stderr_mean(), {N, 3}, u.unit(Dim::length));
    }
    if (stats.kde_enabled()) {
      const auto n = static_cast<hsize_t>(stats.kde_n());
      at.write("kde", stats.kde(), {N, n, n, n}, u.unit(Dim::number_density));
      at.write("kde_origin", stats.kde_origin(), {N, 3}, u.unit(Dim::length));
      at.set_attr("spacing", 2 * stats.kde_half_width() / static_cast<double>(stats.kde_n()), "kde");
      at.set_attr("bandwidth", kde_b, "kde");
    }
  }
  {
    const auto gr = root.create("grid");
    if (S.is_grid()) {
      gr.write("shape", std::vector<std::int32_t>{S.shape[0], S.shape[1], S.shape[2]}, {3});
      gr.set_attr("layout",
                  std::string("fractional cell centres ((i+1/2)/nx, (j+1/2)/ny, (k+1/2)/nz) of the box, i slowest"));
    }
    std::vector<double> pts(3 * P);
    for (std::size_t p = 0; p < P; ++p) {
      const Eigen::Vector3d xp = S.position(p, mean_box);
      pts[3 * p] = xp[0], pts[3 * p + 1] = xp[1], pts[3 * p + 2] = xp[2];
    }
    std::vector<hsize_t> pd = lead;
    pd.push_back(3);
    gr.write("points", pts, pd, u.unit(Dim::length));
  }
  write_fields(root.create("fields"), sum, lead, keep, u);
  if (sp.per_frame) {
    const auto fg = root.open("frames");
    fg.write("step", steps);
    fg.write("time", times, {static_cast<hsize_t>(times.size())}, u.unit(Dim::time));
  }
  if (ref) {
    // Reference statistics over all reference frames.
    AtomStatistics rs(ref->meta().mass, ref->frames(), sp.blocks, sp.drift);
    Eigen::Matrix3d rh = Eigen::Matrix3d::Zero();
    Eigen::Vector3d rl = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < ref->frames(); ++i) {
      const Frame f = ref->frame(i);
      rs.add(f);
      if (mono_axis >= 0)
        for (std::size_t k = 0; k < N; ++k) mono_ref[k].push_back(rs.last_positions()[3 * k + mono_axis]);
      rh += f.box.h();
      rl += Eigen::Vector3d(f.box.lo[0], f.box.lo[1], f.box.lo[2]);
    }
    const double ri = 1.0 / static_cast<double>(ref->frames());
    Box rbox = Box::from_h(rh * ri, {rl[0] * ri, rl[1] * ri, rl[2] * ri});
    rbox.periodic = b0.periodic;
    const auto X = rs.mean(), SX = rs.covariance(), y = stats.mean(), Sy = stats.covariance();
    const auto cg_ = root.create("conformance");
    cg_.set_attr("reference", fs::absolute(sp.reference).string());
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
    const auto F = deformation_gradient_field(K, S, rbox, mean_box, X, y);
    std::vector<hsize_t> fd = lead;
    fd.push_back(3);
    fd.push_back(3);
    cg_.write("deformation_gradient", F, fd);
    if (mono_axis >= 0) {
      // 1D monotone rearrangement per atom along the axis: y = F_p^{-1}(F_P(x)) is the piecewise
      // linear map through (reference quantile, deformed quantile) at levels (j + 1/2)/Q.
      const auto Q = static_cast<hsize_t>(mono_q);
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
      cg_.write("monotone_reference_quantiles", qr, {N, Q}, u.unit(Dim::length));
      cg_.write("monotone_deformed_quantiles", qd, {N, Q}, u.unit(Dim::length));
      cg_.set_attr("monotone_axis", mono);
    }
  }
  sum_out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  {
    const auto perf = root.require("parameters");
    perf.set_attr("atom_stamps", sum_out.atom_stamps);
    perf.set_attr("bond_points", sum_out.bond_points);
  }
  prov.add_input(input, hash_input.get());
  if (!sp.reference.empty()) prov.add_input(sp.reference, hash_ref.get());
  io::write_provenance(root, prov);
  file->close();
  out->commit();
  return sum_out;
}

}  // namespace cg::density
