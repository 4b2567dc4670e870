#include "cg/dispersion/run.hpp"

#include <chrono>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>

#include "cg/body/body_io.hpp"
#include "cg/core/error.hpp"
#include "cg/core/progress.hpp"
#include "cg/core/units.hpp"
#include "cg/dispersion/keys.hpp"
#include "cg/dispersion/lattice.hpp"
#include "cg/dispersion/lattice_dynamics.hpp"
#include "cg/dispersion/pd_analytic.hpp"
#include "cg/dispersion/trajectory_modes.hpp"
#include "cg/io/h5md.hpp"
#include "cg/io/hdf5.hpp"

namespace cg::dispersion {
namespace fs = std::filesystem;
namespace {

struct Context {
  BrillouinPath path;
  std::vector<KPoint> dense;
  std::map<std::string, std::shared_ptr<TrajectoryModes>> modes;  // by trajectory + selection
  std::map<std::string, bool> wants_series;
};

struct Source {
  std::string name, kind;
  double a = 0;         // conventional lattice constant the source knows (0: none)
  std::string units;    // known before computing ("" when only the data will tell)
  std::string lattice;  // its lattice style, when known
  std::vector<std::string> inputs;
  std::string modes_key;      // trajectory + frame selection (shared by fluctuation and sed sources)
  bool needs_series = false;  // sed: keep the velocity series
  bool dense = true;          // evaluated at the path's sample points (false: its own points)
  // The curve at the given points (dense sources; trajectory sources choose their points).
  std::function<Curve(Context&, const std::vector<KPoint>&)> compute;
};

std::string existing_file(const Config& c, const std::string& key) {
  const std::string f = c.get_string(key);
  if (!fs::is_regular_file(f)) c.fail(key, "no such file '" + f + "'");
  return f;
}

std::array<std::int64_t, 3> supercell(const Config& c, const std::string& key) {
  std::array<std::int64_t, 3> s{0, 0, 0};
  if (!c.has(key)) return s;
  const auto v = c.get_ints(key, Range::at_least(1));
  if (v.empty() || v.size() > 3) c.fail(key, "expected [n] (chain) or [nx, ny, nz]");
  for (std::size_t i = 0; i < v.size(); ++i) s[i] = v[i];
  return s;
}

Source lattice_dynamics(const Config& c, const std::string& p, Source s) {
  const bool has_spec = c.has(p + "spec"), has_traj = c.has(p + "trajectory");
  if (has_spec == has_traj)
    c.fail(p + "spec", "give exactly one of 'spec' (cg-md spec) or 'trajectory' (its recorded spec)");
  const std::string file = existing_file(c, p + (has_spec ? "spec" : "trajectory"));
  const md::MdSpec spec = has_spec ? md::parse_md_spec(Config::from_file(file)) : spec_from_trajectory(file);
  const std::string method = c.get_choice(p + "method", {"analytic", "finite_displacement"}, "analytic");
  FdOptions fd;
  fd.supercell = supercell(c, p + "supercell");
  fd.displacement = c.get_double(p + "displacement", 0.0, Range::nonnegative());
  fd.where = c.where(p + "kind");
  if (method == "analytic" && (c.has(p + "supercell") || c.has(p + "displacement")))
    c.fail(p + "method", "'supercell' and 'displacement' belong to method = \"finite_displacement\"");
  s.a = spec.a;
  s.lattice = spec.lattice;
  s.units = spec.units;
  s.inputs.push_back(file);
  auto cache = std::make_shared<std::optional<ForceConstants>>();
  s.compute = [spec, method, fd, cache](Context&, const std::vector<KPoint>& pts) {
    if (!*cache)
      *cache = method == "analytic" ? analytic_force_constants(spec) : finite_displacement_force_constants(spec, fd);
    const ForceConstants& fc = **cache;
    Curve cv = solve_bands(fc, pts);
    cv.kind = "lattice_dynamics";
    cv.method = method;
    cv.notes.push_back(fc.description);
    if (!fc.onsite_raw.empty()) {
      std::ostringstream o;
      o << "acoustic sum rule: measured on-site constants differed from -sum(off-site) by " << fc.asr_violation()
        << " (relative), imposed";
      cv.notes.push_back(o.str());
    }
    return cv;
  };
  return s;
}

Source trajectory_source(const Config& c, const std::string& p, Source s) {
  const std::string file = existing_file(c, p + "trajectory");
  TrajectoryOptions to;
  to.first = static_cast<std::size_t>(c.get_int(p + "first_frame", 0, Range::nonnegative()));
  to.stride = static_cast<std::size_t>(c.get_int(p + "stride", 1, Range::at_least(1)));
  to.count = static_cast<std::size_t>(c.get_int(p + "frames", 0, Range::nonnegative()));
  to.tolerance = c.get_double(p + "tolerance", 0.0, Range::nonnegative());
  to.sites = c.get_choice(p + "sites", {"mean", "first_frame"}, "mean");
  to.blocks = static_cast<int>(c.get_int(p + "blocks", 8, Range::between(1, 1000)));
  to.where = c.where(p + "trajectory");
  std::string estimator;
  SedOptions so;
  if (s.kind == "fluctuation") {
    estimator = c.get_choice(p + "estimator", {"modal", "fix_phonon"}, "modal");
  } else {
    so.segments = static_cast<int>(c.get_int(p + "segments", 4, Range::between(1, 1000)));
    so.padding = static_cast<int>(c.get_int(p + "padding", 4, Range::between(1, 64)));
  }
  try {
    const md::MdSpec spec = spec_from_trajectory(file);
    s.a = spec.a;
    s.lattice = spec.lattice;
  } catch (const UsageError&) {
    // not a cg-md trajectory (e.g. pd.h5): no lattice constant to offer
  }
  s.inputs.push_back(file);
  std::ostringstream key;
  key << file << "|" << to.first << "|" << to.stride << "|" << to.count << "|" << to.tolerance << "|" << to.blocks
      << "|" << to.sites;
  const std::string k = key.str();
  const bool sed = s.kind == "sed";
  s.modes_key = k;
  s.needs_series = sed;
  s.dense = false;
  s.compute = [file, to, estimator, so, k, sed](Context& ctx, const std::vector<KPoint>&) {
    auto& m = ctx.modes[k];
    if (!m) m = std::make_shared<TrajectoryModes>(trajectory_modes(file, ctx.path, to, ctx.wants_series[k]));
    return sed ? sed_curve(*m, so) : fluctuation_curve(*m, estimator);
  };
  return s;
}

Source body_source(const Config& c, const std::string& p, Source s) {
  const std::string file = existing_file(c, p + "file");
  BodyLatticeOptions bo;
  bo.cell = c.get_choice(p + "cell", {"auto", "box"}, "auto");
  bo.tolerance = c.get_double(p + "tolerance", 0.0, Range::nonnegative());
  bo.class_tolerance = c.get_double(p + "class_tolerance", 1e-6, Range::positive());
  bo.where = file;
  s.inputs.push_back(file);
  auto cache = std::make_shared<std::optional<ForceConstants>>();
  s.compute = [file, bo, cache](Context&, const std::vector<KPoint>& pts) {
    if (!*cache) *cache = body_force_constants(body::read_body(file), bo);
    const ForceConstants& fc = **cache;
    Curve cv = solve_bands(fc, pts);
    cv.kind = "body";
    cv.method = "bloch";
    cv.notes.push_back(file + ": " + fc.description);
    return cv;
  };
  return s;
}

Source closed_form_source(const Config& c, const std::string& p, Source s, const std::string& units) {
  ClosedForm cf;
  cf.where = c.where(p + "kind");
  cf.micromodulus = c.get_choice(p + "micromodulus", {"constant", "pmb", "gaussian"});
  cf.dimension = static_cast<int>(c.get_int(p + "dimension", 1, Range::between(1, 3)));
  cf.units = c.get_choice(p + "units", {"lj", "metal", "real", "si"}, units.empty() ? "lj" : units);
  cf.density = c.get_double(p + "density", Range::positive());
  if (cf.dimension == 3) {
    cf.c = c.get_double(p + "c", Range::positive());
    cf.horizon = c.get_double(p + "horizon", Range::positive());
  } else {
    cf.modulus = c.get_double(p + "modulus", Range::positive());
    if (cf.micromodulus == "gaussian")
      cf.length = c.get_double(p + "length", Range::positive());
    else
      cf.horizon = c.get_double(p + "horizon", Range::positive());
  }
  try {
    validate(cf);
  } catch (const UsageError& e) {
    c.fail(p + "micromodulus", e.what());
  }
  s.units = cf.units;
  s.compute = [cf](Context&, const std::vector<KPoint>& pts) { return closed_form_curve(cf, pts); };
  return s;
}

Source pd_lattice_source(const Config& c, const std::string& p, Source s, const std::string& units) {
  PdLattice pl;
  pl.where = c.where(p + "kind");
  pl.model = c.get_choice(p + "model", {"linear", "pmb"}, "linear");
  pl.dimension = static_cast<int>(c.get_int(p + "dimension", 3, Range::between(1, 3)));
  pl.units = c.get_choice(p + "units", {"lj", "metal", "real", "si"}, units.empty() ? "lj" : units);
  pl.c = c.get_double(p + "c", Range::positive());
  pl.horizon = c.get_double(p + "horizon", Range::positive());
  pl.spacing = c.get_double(p + "spacing", Range::positive());
  pl.density = c.get_double(p + "density", Range::positive());
  pl.volume = c.get_double(p + "volume", 0.0, Range::nonnegative());
  if (pl.horizon < pl.spacing) c.fail(p + "horizon", "is smaller than the lattice spacing (no bonds)");
  s.lattice = "sc";
  s.units = pl.units;
  s.compute = [pl](Context&, const std::vector<KPoint>& pts) {
    const ForceConstants fc = pd_lattice_force_constants(pl);
    Curve cv = solve_bands(fc, pts);
    cv.kind = "pd_lattice";
    cv.method = pl.model;
    cv.notes.push_back(fc.description);
    return cv;
  };
  return s;
}

std::vector<Source> parse_sources(const Config& c, const std::string& units) {
  const auto names = c.keys("source");
  if (names.empty()) c.fail("source", "no [source.NAME] table: nothing to compute");
  std::vector<Source> out;
  for (const auto& name : names) {
    const std::string p = "source." + name + ".";
    Source s;
    s.name = name;
    s.kind = c.get_choice(p + "kind", {"lattice_dynamics", "fluctuation", "sed", "body", "closed_form", "pd_lattice"});
    if (s.kind == "lattice_dynamics")
      out.push_back(lattice_dynamics(c, p, s));
    else if (s.kind == "fluctuation" || s.kind == "sed")
      out.push_back(trajectory_source(c, p, s));
    else if (s.kind == "body")
      out.push_back(body_source(c, p, s));
    else if (s.kind == "closed_form")
      out.push_back(closed_form_source(c, p, s, units));
    else
      out.push_back(pd_lattice_source(c, p, s, units));
  }
  return out;
}

PathSpec parse_path(const Config& c, const std::vector<Source>& sources) {
  PathSpec ps;
  ps.where = "path";
  std::string lat;
  double a = 0;
  for (const auto& s : sources)
    if (s.a > 0 && a == 0) a = s.a, lat = s.lattice;
  ps.lattice = c.get_choice("path.lattice", {"sc", "bcc", "fcc", "chain", "custom"},
                            is_named_lattice(lat) ? lat : (lat == "diamond" ? "fcc" : ""));
  if (ps.lattice.empty())
    c.fail("path.lattice", "required: no source names its lattice (sc, bcc, fcc, chain or custom)");
  ps.a = c.get_double("path.a", a, Range::positive());
  if (!(ps.a > 0) && ps.lattice != "custom")
    c.fail("path.a", "required: the conventional lattice constant (no source carries one)");
  ps.path = c.get_string("path.path", "");
  ps.npoints = static_cast<int>(c.get_int("path.points", 200, Range::between(2, 1000000)));
  ps.coordinates = c.get_choice("path.coordinates", {"reduced", "cartesian"}, "reduced");
  if (c.has("path.cell")) {
    const auto v = c.get_doubles("path.cell");
    if (v.size() != 9) c.fail("path.cell", "expected 9 numbers: the three cell vectors, one after the other");
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) ps.cell(k, r) = v[static_cast<std::size_t>(3 * r + k)];
  }
  if (ps.lattice == "custom" && ps.coordinates == "reduced" && ps.cell.isZero() && !(ps.a > 0))
    c.fail("path.cell", "required for reduced coordinates of a custom lattice (or give path.a for a cube)");
  for (const auto& label : c.keys("path.point")) {
    const auto v = c.get_doubles("path.point." + label);
    if (v.size() != 3) c.fail("path.point." + label, "expected three coordinates");
    ps.points[label] = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  if (ps.lattice == "custom" && ps.path.empty()) c.fail("path.path", "required for a custom lattice");
  return ps;
}
}  // namespace

std::vector<std::string> sources_for_files(const std::vector<std::string>& files, const Config& existing) {
  std::vector<std::string> keys;
  std::set<std::string> taken;
  for (const auto& n : existing.keys("source")) taken.insert(n);
  auto q = [](const std::string& v) {
    std::string o = "\"";
    for (const char ch : v) o += (ch == '"' || ch == '\\') ? std::string("\\") + ch : std::string(1, ch);
    return o + "\"";
  };
  auto add = [&](std::string name, const std::string& file, const std::vector<std::string>& kv) {
    if (taken.count(name)) name = std::filesystem::path(file).stem().string();
    for (int k = 2; taken.count(name); ++k)
      name = std::filesystem::path(file).stem().string() + "_" + std::to_string(k);
    taken.insert(name);
    for (const auto& s : kv) keys.push_back("source." + name + "." + s);
    return name;
  };
  bool atoms = false;
  double h_max = 0;  // the coarsest grid body's node spacing
  for (const auto& f : files) {
    if (!std::filesystem::exists(f)) throw UsageError(f + ": no such file");
    if (!h5::is_hdf5(f)) throw UsageError(f + ": not an HDF5 file (a cg-md or cg-pd trajectory, or a body.h5)");
    const h5::File file = h5::File::open_read(f);
    const h5::Group& r = file.root();
    if (r.exists("h5md")) {
      const std::string creator =
          r.exists("h5md/creator") && r.has_attr("name", "h5md/creator") ? r.attr_string("name", "h5md/creator") : "";
      if (creator == "cg-pd") {
        // Nodes of a PD body at a temperature wander with its long waves (1D bodies most): the
        // lattice is that of the run's first frame, the body's reference positions.
        add("pd_run", f, {"kind=\"fluctuation\"", "trajectory=" + q(f), "sites=\"first_frame\""});
      } else {
        if (!atoms && r.exists("parameters/spec")) {
          atoms =
              add("atoms", f, {"kind=\"lattice_dynamics\"", "trajectory=" + q(f), "method=\"analytic\""}) == "atoms";
        }
        add("md", f, {"kind=\"fluctuation\"", "trajectory=" + q(f)});
      }
    } else if (r.has_attr("format") && r.attr_string("format") == "cg-body") {
      // A body of finite-temperature statistics is periodic up to noise (its covariances come
      // from a finite sample of frames): an atomistic one's nodes are matched with a 30%
      // tolerance on their invariants; a grid body's grid is its lattice (one node per cell):
      // its nodes are one site. Bonds are then averaged over the periods (the tool warns how far
      // they differ).
      std::vector<std::string> kv{"kind=\"body\"", "file=" + q(f)};
      const double h = r.has_attr("node_spacing") ? r.attr_double("node_spacing") : 0.0;
      if (h > 0)
        kv.push_back("class_tolerance=1.0");
      else if (r.has_attr("temperature") && r.attr_double("temperature") > 0)
        kv.push_back("class_tolerance=0.3");
      h_max = std::max(h_max, h);
      const std::string stem = std::filesystem::path(f).stem().string();
      add(stem == "body" && r.has_attr("kind") ? r.attr_string("kind") : stem, f, kv);
    } else {
      throw UsageError(f + ": neither an H5MD trajectory (cg-md, cg-pd) nor a body.h5");
    }
  }
  if (atoms && !existing.has("compare")) {
    keys.push_back("compare.reference=\"atoms\"");
    // A grid body resolves waves up to its zone boundary pi/h; its re-discretized bonds follow the
    // continuum to ~1% for k h <= pi/8 (fcc LJ, one node per cell): compare the long waves there.
    if (h_max > 0) {
      char b[64];
      std::snprintf(b, sizeof b, "compare.k_max=%.17g", 3.141592653589793 / (8 * h_max));
      keys.push_back(b);
    }
  }
  return keys;
}

DispersionResult run_dispersion(const Config& c) {
  c.ensure_bound(config_keys());
  const std::string units = c.has("units") ? c.get_choice("units", {"lj", "metal", "real", "si"}) : "";
  std::vector<Source> sources = parse_sources(c, units);
  // Units known from the configuration itself are checked before anything is computed.
  const Source* first = nullptr;
  for (const auto& s : sources) {
    if (s.units.empty()) continue;
    if (!units.empty() && s.units != units)
      c.fail("source." + s.name, "is in " + s.units + " units, the configuration says units = \"" + units + "\"");
    if (first && s.units != first->units)
      c.fail("source." + s.name, s.units + " units differ from source '" + first->name + "' (" + first->units +
                                     "); every source of one table must use one unit style");
    if (!first) first = &s;
  }
  Context ctx;
  const PathSpec ps = parse_path(c, sources);
  const int npoints = ps.npoints;
  ctx.path = BrillouinPath(ps);
  std::optional<std::string> reference;
  double k_max = 0;
  if (c.has("compare")) {
    reference = c.get_string("compare.reference");
    k_max = c.get_double("compare.k_max", 0.0, Range::nonnegative());
    bool found = false;
    for (const auto& s : sources) found = found || s.name == *reference;
    if (!found) c.fail("compare.reference", "no source named '" + *reference + "'");
  }
  c.reject_unknown();
  ctx.dense = ctx.path.sample(npoints);
  for (const auto& s : sources)
    if (s.needs_series) ctx.wants_series[s.modes_key] = true;
  DispersionResult r;
  r.path = ctx.path;
  for (auto& s : sources) {
    const auto t0 = std::chrono::steady_clock::now();
    Curve cv = s.compute(ctx, ctx.dense);
    cv.name = s.name;
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!units.empty() && cv.units != units)
      throw UsageError("source." + s.name + ": its data are in " + cv.units +
                       " units, the configuration says units = \"" + units + "\"");
    if (!r.curves.empty() && cv.units != r.curves.front().units)
      throw UsageError("source." + s.name + ": " + cv.units + " units differ from source '" + r.curves.front().name +
                       "' (" + r.curves.front().units + "); every source of one table must use one unit style");
    for (double w : cv.omega)
      if (std::isnan(w)) throw Error("source." + s.name + ": a frequency is NaN");
    std::ostringstream o;
    o << "source " << s.name << " (" << cv.kind << ", " << cv.method << "): " << cv.points.size() << " points x "
      << cv.nbranch << " branches in " << sec << " s";
    info(o.str());
    r.curves.push_back(std::move(cv));
    r.inputs.insert(r.inputs.end(), s.inputs.begin(), s.inputs.end());
  }
  if (reference) {
    // A dense reference is evaluated exactly at the other sources' own points (no interpolation).
    std::vector<Curve> cmp = r.curves;
    for (std::size_t i = 0; i < sources.size(); ++i) {
      if (sources[i].name != *reference || !sources[i].dense) continue;
      std::vector<KPoint> extra;
      for (std::size_t j = 0; j < sources.size(); ++j)
        if (!sources[j].dense) extra.insert(extra.end(), r.curves[j].points.begin(), r.curves[j].points.end());
      if (extra.empty()) continue;
      const Curve more = sources[i].compute(ctx, extra);
      cmp[i].points.insert(cmp[i].points.end(), more.points.begin(), more.points.end());
      cmp[i].omega.insert(cmp[i].omega.end(), more.omega.begin(), more.omega.end());
    }
    r.comparison = compare(cmp, *reference, k_max);
  }
  return r;
}

}  // namespace cg::dispersion
