#include "cg/io/h5md.hpp"

#include <cmath>
#include <limits>

#include "cg/core/error.hpp"

namespace cg::io {
namespace {

// One H5MD time-dependent element: step, time and value growing together.
struct Element {
  h5::Appendable<std::int64_t> step;
  h5::Appendable<double> time;
  h5::Appendable<double> value;
  h5::Appendable<std::int32_t> ivalue;
  bool integer = false;

  Element() = default;
  Element(const h5::Group& parent, const std::string& name, std::vector<hsize_t> shape, const std::string& unit,
          const std::string& time_unit, bool is_int = false)
      : integer(is_int) {
    const h5::Group g = parent.create(name);
    step = h5::Appendable<std::int64_t>(g, "step", {});
    time = h5::Appendable<double>(g, "time", {}, time_unit);
    if (integer)
      ivalue = h5::Appendable<std::int32_t>(g, "value", shape, unit);
    else
      value = h5::Appendable<double>(g, "value", shape, unit);
  }
  void append(std::int64_t s, double t, const double* v) {
    step.append(&s);
    time.append(&t);
    value.append(v);
  }
  void append_int(std::int64_t s, double t, const std::int32_t* v) {
    step.append(&s);
    time.append(&t);
    ivalue.append(v);
  }
};

}  // namespace

struct H5mdWriter::Impl {
  h5::File file;
  h5::Group particles;
  TrajectoryMeta meta;
  H5mdOptions opt;
  UnitSystem u;
  Element edges, offset, position, image, velocity, force;
  std::map<std::string, Element> obs;
  std::map<std::string, Element> extra;
  std::size_t n = 0;
};

H5mdWriter::H5mdWriter(const std::filesystem::path& path, const TrajectoryMeta& meta, H5mdOptions opt)
    : impl_(std::make_unique<Impl>()) {
  auto& m = *impl_;
  m.meta = meta;
  m.opt = std::move(opt);
  m.u = units(meta.units);
  const std::size_t N = meta.natoms();
  if (N == 0) throw Error(path.string() + ": refusing to write a trajectory with zero atoms");
  if (meta.species.size() != N || meta.mass.size() != N)
    throw Error(path.string() + ": internal error: species/mass arrays do not match the atom count");
  m.file = h5::File::create(path);
  const h5::Group& root = m.file.root();
  const h5::Group h = root.create("h5md");
  h.set_attr("version", std::vector<std::int64_t>{1, 1});
  h.create("author").set_attr("name", std::string("cg toolchain user"));
  const h5::Group cr = h.create("creator");
  cr.set_attr("name", m.opt.creator);
  cr.set_attr("version", cg_version());

  m.particles = root.create("particles/" + m.opt.group);
  const h5::Group box = m.particles.create("box");
  box.set_attr("dimension", std::int64_t{3});
  // Rewritten with the first frame's periodicity.
  box.set_attr("boundary", std::vector<std::string>{"periodic", "periodic", "periodic"});
  const std::string L = m.u.unit(Dim::length), T = m.u.unit(Dim::time);
  const hsize_t n = N;
  m.edges = Element(box, "edges", {3, 3}, L, T);
  m.offset = Element(box, "offset", {3}, L, T);
  m.position = Element(m.particles, "position", {n, 3}, L, T);
  if (m.opt.images) m.image = Element(m.particles, "image", {n, 3}, "", T, true);
  if (m.opt.velocities) m.velocity = Element(m.particles, "velocity", {n, 3}, m.u.unit(Dim::velocity), T);
  if (m.opt.forces) m.force = Element(m.particles, "force", {n, 3}, m.u.unit(Dim::force), T);
  for (const auto& [name, spec] : m.opt.extra_particle) {
    std::vector<hsize_t> shape{n};
    if (spec.first > 1) shape.push_back(static_cast<hsize_t>(spec.first));
    m.extra.emplace(name, Element(m.particles, name, shape, m.u.unit(spec.second), T));
  }
  m.particles.write("id", meta.id, {n});
  m.particles.write("species", meta.species, {n});
  m.particles.write("mass", meta.mass, {n}, m.u.unit(Dim::mass));

  if (m.opt.thermo) {
    const h5::Group o = root.create("observables");
    m.obs.emplace("temperature", Element(o, "temperature", {}, m.u.unit(Dim::temperature), T));
    m.obs.emplace("potential_energy", Element(o, "potential_energy", {}, m.u.unit(Dim::energy), T));
    m.obs.emplace("kinetic_energy", Element(o, "kinetic_energy", {}, m.u.unit(Dim::energy), T));
    m.obs.emplace("total_energy", Element(o, "total_energy", {}, m.u.unit(Dim::energy), T));
    m.obs.emplace("pressure", Element(o, "pressure", {}, m.u.unit(Dim::pressure), T));
    m.obs.emplace("pressure_tensor", Element(o, "pressure_tensor", {3, 3}, m.u.unit(Dim::pressure), T));
    for (const auto& name : m.opt.extra_observables) m.obs.emplace(name, Element(o, name, {}, "", T));
  }
  const h5::Group p = root.create("parameters");
  p.set_attr("units", meta.units);
  p.set_attr("timestep", meta.timestep);
  p.set_attr("dimension", std::int64_t{meta.dimension});
  p.set_attr("lammps_version", meta.lammps_version);
  p.set_attr("n_atoms", static_cast<std::int64_t>(N));
  p.write_string("spec", meta.spec);
  p.write_string("potential", meta.potential);
}

H5mdWriter::~H5mdWriter() = default;

void H5mdWriter::append(const Frame& f, const std::map<std::string, double>& extra_obs,
                        const std::map<std::string, std::vector<double>>& extra_particle) {
  auto& m = *impl_;
  const std::size_t N = m.meta.natoms();
  const std::string where = m.file.path();
  if (f.x.size() != 3 * N)
    throw Error(where + ": frame at step " + std::to_string(f.step) + " has " + std::to_string(f.x.size() / 3) +
                " atoms, expected " + std::to_string(N));
  if (m.n == 0) {
    std::vector<std::string> boundary;
    for (bool p : f.box.periodic) boundary.push_back(p ? "periodic" : "none");
    m.particles.open("box").set_attr("boundary", boundary);
  }
  const Eigen::Matrix3d h = f.box.h();
  double rows[9];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) rows[3 * r + c] = h(c, r);  // row r = box vector r
  m.edges.append(f.step, f.time, rows);
  m.offset.append(f.step, f.time, f.box.lo.data());
  m.position.append(f.step, f.time, f.x.data());
  if (m.opt.images) {
    if (f.image.size() != 3 * N) throw Error(where + ": frame lacks image flags");
    m.image.append_int(f.step, f.time, f.image.data());
  }
  if (m.opt.velocities) {
    if (f.v.size() != 3 * N) throw Error(where + ": frame lacks velocities");
    m.velocity.append(f.step, f.time, f.v.data());
  }
  if (m.opt.forces) {
    if (f.f.size() != 3 * N) throw Error(where + ": frame lacks forces");
    m.force.append(f.step, f.time, f.f.data());
  }
  for (auto& [name, el] : m.extra) {
    auto it = extra_particle.find(name);
    if (it == extra_particle.end()) throw Error(where + ": frame lacks per-particle '" + name + "'");
    el.append(f.step, f.time, it->second.data());
  }
  if (m.opt.thermo) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const Thermo& t = f.thermo;
    auto put = [&](const std::string& k, double v) { m.obs.at(k).append(f.step, f.time, &v); };
    put("temperature", f.has_thermo ? t.temperature : nan);
    put("potential_energy", f.has_thermo ? t.potential_energy : nan);
    put("kinetic_energy", f.has_thermo ? t.kinetic_energy : nan);
    put("total_energy", f.has_thermo ? t.potential_energy + t.kinetic_energy : nan);
    put("pressure", f.has_thermo ? t.pressure : nan);
    const auto& p = t.pressure_tensor;
    double tensor[9] = {p[0], p[3], p[4], p[3], p[1], p[5], p[4], p[5], p[2]};
    if (!f.has_thermo)
      for (double& x : tensor) x = nan;
    m.obs.at("pressure_tensor").append(f.step, f.time, tensor);
    for (const auto& name : m.opt.extra_observables) {
      auto it = extra_obs.find(name);
      put(name, it == extra_obs.end() ? nan : it->second);
    }
  }
  ++m.n;
}

void H5mdWriter::finish(const Provenance& p) {
  write_provenance(impl_->file.root(), p);
  impl_->file.close();
}

std::size_t H5mdWriter::frames() const { return impl_->n; }
const h5::Group& H5mdWriter::root() const { return impl_->file.root(); }

// ---------------------------------------------------------------------------------------------

struct H5mdReader::Impl {
  h5::File file;
  std::string path;
  std::string group;
  h5::Group particles;
  TrajectoryMeta meta;
  std::size_t n = 0;
  bool lammps = false;
  bool has_v = false, has_f = false, has_img = false, has_thermo = false;
  bool read_v = true, read_thermo = true, read_img = true;
  bool fixed_position = false;
  bool edges_matrix = true;
  bool edges_fixed = false;
  std::array<bool, 3> periodic{true, true, true};
  std::vector<std::int64_t> steps;
  std::vector<double> times;
  std::vector<std::int64_t> version;

  // The steps of opening a file, in order (the constructor): each validates what it reads.
  void open_particles(const std::filesystem::path& p, const std::string& group_name);
  std::size_t read_frame_layout();  // frames, steps, times; returns the atom count
  void check_elements(std::size_t N);
  void read_box_layout(std::size_t N);
  void read_metadata(std::size_t N);
};

namespace {
[[noreturn]] void bad(const std::string& where, const std::string& what) { throw Error(where + ": " + what); }

// A box from H5MD edges: 9 values (rows a, b, c) or 3 (orthogonal lengths, LAMMPS' dump h5md).
Box box_from_edges(const h5::Group& P, const double* e, std::size_t n, bool matrix, const std::array<double, 3>& lo) {
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  if (matrix && n == 9) {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) h(c, r) = e[3 * r + c];
  } else if (n == 3) {
    h.diagonal() << e[0], e[1], e[2];
  } else {
    bad(P.where("box/edges"), "unexpected shape");
  }
  if (std::abs(h(1, 0)) > 1e-12 * h(0, 0) || std::abs(h(2, 0)) > 1e-12 * h(0, 0) || std::abs(h(2, 1)) > 1e-12 * h(1, 1))
    bad(P.where("box/edges"), "box vectors are not in LAMMPS' restricted triclinic form");
  return Box::from_h(h, lo);
}
}  // namespace

void H5mdReader::Impl::open_particles(const std::filesystem::path& p, const std::string& group_name) {
  path = p.string();
  file = h5::File::open_read(p);
  const h5::Group& root = file.root();
  if (!root.exists("h5md") || !root.is_group("particles")) bad(path, "not an H5MD file (no /h5md or /particles group)");
  version = root.has_attr("version", "h5md") ? root.attr_ints("version", "h5md") : std::vector<std::int64_t>{1, 0};
  if (root.exists("h5md/creator") && root.has_attr("name", "h5md/creator"))
    lammps = root.attr_string("name", "h5md/creator") == "lammps";
  const auto groups = root.open("particles").children();
  if (groups.empty()) bad(path, "no particle group under /particles");
  group = group_name.empty() ? (std::find(groups.begin(), groups.end(), "all") != groups.end() ? "all" : groups[0])
                             : group_name;
  if (!root.is_group("particles/" + group)) bad(path, "no particle group /particles/" + group);
  particles = root.open("particles/" + group);
  if (!particles.exists("position")) bad(particles.where(), "no position data");
}

std::size_t H5mdReader::Impl::read_frame_layout() {
  const h5::Group& P = particles;
  std::size_t N = 0;
  if (P.is_group("position")) {
    const auto inf = P.info("position/value");
    if (inf.dims.size() != 3 || inf.dims[2] != 3) bad(P.where("position/value"), "expected shape [frames, atoms, 3]");
    n = inf.dims[0];
    N = inf.dims[1];
    steps = P.read<std::int64_t>("position/step");
    times = P.exists("position/time") ? P.read<double>("position/time") : std::vector<double>(n, 0.0);
    if (steps.size() != n || times.size() != n)
      bad(P.where("position"), "step/time length does not match the number of frames (truncated file?)");
  } else {
    const auto inf = P.info("position");
    if (inf.dims.size() != 2 || inf.dims[1] != 3) bad(P.where("position"), "expected shape [atoms, 3]");
    fixed_position = true;
    n = 1;
    N = inf.dims[0];
    steps = {0};
    times = {0.0};
  }
  if (N == 0) bad(P.where("position"), "zero atoms");
  if (n == 0) bad(P.where("position"), "no frames");
  // Frames are read one at a time later: the file must hold the bytes the shape claims.
  P.check_stored(fixed_position ? "position" : "position/value");
  return N;
}

namespace {
// A time-dependent element `el` must have one value per frame and (per-atom elements) N atoms.
void check_frames(const h5::Group& P, const std::string& el, std::size_t frames, std::size_t N) {
  const auto inf = P.info(el + "/value");
  if (inf.dims.empty() || inf.dims[0] != frames)
    bad(P.where(el), "has " + std::to_string(inf.dims.empty() ? 0 : inf.dims[0]) + " frames, position has " +
                         std::to_string(frames));
  if (inf.dims.size() >= 2 && inf.dims[1] != N && el != "box/edges" && el != "box/offset")
    bad(P.where(el), "atom count changes between elements");
  if ((el == "image" || el == "velocity") && (inf.dims.size() != 3 || inf.dims[2] != 3))
    bad(P.where(el + "/value"), "expected shape [frames, atoms, 3]");
}
}  // namespace

void H5mdReader::Impl::check_elements(std::size_t N) {
  const h5::Group& P = particles;
  has_img = P.is_group("image");
  has_v = P.is_group("velocity");
  has_f = P.is_group("force");
  if (has_img) check_frames(P, "image", n, N);
  if (has_v) check_frames(P, "velocity", n, N);
  if (has_f) check_frames(P, "force", n, N);
}

void H5mdReader::Impl::read_box_layout(std::size_t N) {
  const h5::Group& P = particles;
  if (!P.is_group("box")) bad(P.where(), "no box group");
  if (P.has_attr("boundary", "box")) {
    const auto b = P.attr_strings("boundary", "box");
    for (std::size_t d = 0; d < 3 && d < b.size(); ++d) periodic[d] = b[d] == "periodic";
  }
  if (P.is_group("box/offset")) {
    check_frames(P, "box/offset", n, N);
    const auto od = P.info("box/offset/value").dims;
    if (od.size() != 2 || od[1] != 3) bad(P.where("box/offset/value"), "expected shape [frames, 3]");
  }
  if (P.is_group("box/edges")) {
    check_frames(P, "box/edges", n, N);
    edges_matrix = P.info("box/edges/value").dims.size() == 3;
  } else if (P.exists("box/edges")) {
    edges_fixed = true;
    edges_matrix = P.info("box/edges").dims.size() == 2;
  } else {
    bad(P.where("box"), "no box edges");
  }
}

void H5mdReader::Impl::read_metadata(std::size_t N) {
  const h5::Group& root = file.root();
  const h5::Group& P = particles;
  TrajectoryMeta& t = meta;
  if (root.is_group("parameters")) {
    const h5::Group par = root.open("parameters");
    if (par.has_attr("units")) t.units = par.attr_string("units");
    if (par.has_attr("timestep")) t.timestep = par.attr_double("timestep");
    if (par.has_attr("dimension")) {
      const auto dim = par.attr_int("dimension");
      if (dim < 1 || dim > 3) bad(path, "/parameters@dimension must be 1, 2 or 3 (got " + std::to_string(dim) + ")");
      t.dimension = static_cast<int>(dim);
    }
    if (par.has_attr("lammps_version")) t.lammps_version = par.attr_string("lammps_version");
    if (par.exists("spec")) t.spec = par.read_string("spec");
    if (par.exists("potential")) t.potential = par.read_string("potential");
  }
  if (!is_unit_style(t.units)) bad(path, "/parameters@units: unknown unit style '" + t.units + "'");
  if (P.exists("id") && !P.is_group("id")) {
    t.id = P.read<std::int64_t>("id");
  } else if (P.is_group("id")) {
    t.id = P.read_rows<std::int64_t>("id/value", 0, 1);
  } else {
    t.id.resize(N);
    for (std::size_t i = 0; i < N; ++i) t.id[i] = static_cast<std::int64_t>(i + 1);
  }
  if (P.is_group("species"))
    t.species = P.read_rows<std::int32_t>("species/value", 0, 1);
  else if (P.exists("species"))
    t.species = P.read<std::int32_t>("species");
  else
    t.species.assign(N, 1);
  if (P.is_group("mass"))
    t.mass = P.read_rows<double>("mass/value", 0, 1);
  else if (P.exists("mass"))
    t.mass = P.read<double>("mass");
  if (t.id.size() != N || t.species.size() != N || (!t.mass.empty() && t.mass.size() != N))
    bad(P.where(), "id/species/mass do not match the atom count " + std::to_string(N));
}

H5mdReader::H5mdReader(const std::filesystem::path& path, const std::string& group) : impl_(std::make_unique<Impl>()) {
  auto& m = *impl_;
  m.open_particles(path, group);
  const std::size_t N = m.read_frame_layout();
  m.check_elements(N);
  m.read_box_layout(N);
  m.read_metadata(N);
  if (m.version.empty() || m.version[0] != 1) bad(m.path, "unsupported H5MD version (this reader knows 1.0 and 1.1)");
  const h5::Group& root = m.file.root();
  if (root.is_group("observables") && root.is_group("observables/temperature")) {
    const auto dims = root.info("observables/temperature/value").dims;
    m.has_thermo = !dims.empty() && dims[0] == m.n;
  }
  check_meta(m.meta, m.path);
  if (m.has_img) m.particles.check_stored("image/value");
  if (m.has_v) m.particles.check_stored("velocity/value");
}

H5mdReader::~H5mdReader() = default;
H5mdReader::H5mdReader(H5mdReader&&) noexcept = default;

const TrajectoryMeta& H5mdReader::meta() const { return impl_->meta; }
std::size_t H5mdReader::frames() const { return impl_->n; }
bool H5mdReader::has_velocity() const { return impl_->has_v; }
bool H5mdReader::has_force() const { return impl_->has_f; }
void H5mdReader::set_read_parts(bool velocities, bool thermo, bool images) {
  impl_->read_v = velocities;
  impl_->read_img = images;
  impl_->read_thermo = thermo;
}
bool H5mdReader::has_image() const { return impl_->has_img; }
bool H5mdReader::has_thermo() const { return impl_->has_thermo; }
bool H5mdReader::is_lammps_dump() const { return impl_->lammps; }
std::string H5mdReader::group() const { return impl_->group; }
const std::string& H5mdReader::path() const { return impl_->path; }
const h5::Group& H5mdReader::root() const { return impl_->file.root(); }

std::vector<double> H5mdReader::observable(const std::string& name) const {
  const std::string p = "observables/" + name + "/value";
  if (!root().exists(p)) bad(impl_->path, "no observable '" + name + "'");
  return root().read<double>(p);
}

Frame H5mdReader::frame(std::size_t i) const {
  Frame f;
  frame_into(i, f);
  return f;
}

void H5mdReader::frame_into(std::size_t i, Frame& f) const {
  const auto& m = *impl_;
  if (i >= m.n) bad(m.path, "frame " + std::to_string(i) + " out of range (" + std::to_string(m.n) + " frames)");
  const h5::Group& P = m.particles;
  const std::size_t N = m.meta.natoms();
  f.step = m.steps[i];
  f.time = m.times[i];
  if (m.fixed_position)
    f.x = P.read<double>("position");
  else
    P.read_rows_into<double>("position/value", i, 1, f.x);
  if (m.has_img && m.read_img)
    P.read_rows_into<std::int32_t>("image/value", i, 1, f.image);
  else
    f.image.clear();
  if (m.has_v && m.read_v)
    P.read_rows_into<double>("velocity/value", i, 1, f.v);
  else
    f.v.clear();
  if (m.has_f)
    P.read_rows_into<double>("force/value", i, 1, f.f);
  else
    f.f.clear();
  f.has_thermo = false;
  f.thermo = Thermo{};
  if (f.x.size() != 3 * N) bad(P.where("position"), "frame " + std::to_string(i) + " has the wrong atom count");
  std::vector<double> e = m.edges_fixed ? P.read<double>("box/edges") : P.read_rows<double>("box/edges/value", i, 1);
  std::array<double, 3> lo{0, 0, 0};
  if (P.is_group("box/offset")) {
    auto o = P.read_rows<double>("box/offset/value", i, 1);
    lo = {o[0], o[1], o[2]};
  }
  f.box = box_from_edges(P, e.data(), e.size(), m.edges_matrix, lo);
  f.box.periodic = m.periodic;
  check_frame(f, m.meta, i, m.path);
  if (m.has_thermo && m.read_thermo) {
    const h5::Group& R = m.file.root();
    auto scalar = [&](const std::string& k) {
      const std::string p = "observables/" + k + "/value";
      return R.exists(p) ? R.read_rows<double>(p, i, 1)[0] : std::numeric_limits<double>::quiet_NaN();
    };
    f.has_thermo = true;
    f.thermo.temperature = scalar("temperature");
    f.thermo.potential_energy = scalar("potential_energy");
    f.thermo.kinetic_energy = scalar("kinetic_energy");
    f.thermo.pressure = scalar("pressure");
    if (R.exists("observables/pressure_tensor/value")) {
      auto p = R.read_rows<double>("observables/pressure_tensor/value", i, 1);
      if (p.size() == 9) f.thermo.pressure_tensor = {p[0], p[4], p[8], p[1], p[2], p[5]};
    }
  }
}

void H5mdReader::frames_into(std::size_t first, std::size_t count, std::vector<Frame>& out) const {
  const auto& m = *impl_;
  if (first + count > m.n || count == 0)
    bad(m.path, "frames " + std::to_string(first) + "+" + std::to_string(count) + " out of range (" +
                    std::to_string(m.n) + " frames)");
  if (m.fixed_position || (m.has_thermo && m.read_thermo)) {  // rare layouts: frame by frame
    out.resize(count);
    for (std::size_t k = 0; k < count; ++k) frame_into(first + k, out[k]);
    return;
  }
  const h5::Group& P = m.particles;
  const std::size_t N = m.meta.natoms();
  std::vector<double> x, v, fo, e, o;
  std::vector<std::int32_t> img;
  P.read_rows_into<double>("position/value", first, count, x);
  if (x.size() != 3 * N * count) bad(P.where("position"), "frames have the wrong atom count");
  const bool img_on = m.has_img && m.read_img;
  if (img_on) P.read_rows_into<std::int32_t>("image/value", first, count, img);
  if (m.has_v && m.read_v) P.read_rows_into<double>("velocity/value", first, count, v);
  if (m.has_f) P.read_rows_into<double>("force/value", first, count, fo);
  e = m.edges_fixed ? P.read<double>("box/edges") : P.read_rows<double>("box/edges/value", first, count);
  const bool has_offset = P.is_group("box/offset");
  if (has_offset) o = P.read_rows<double>("box/offset/value", first, count);
  const std::size_t ne = m.edges_fixed ? e.size() : e.size() / count;
  out.resize(count);
  for (std::size_t k = 0; k < count; ++k) {
    Frame& f = out[k];
    f.step = m.steps[first + k];
    f.time = m.times[first + k];
    f.x.assign(x.begin() + static_cast<std::ptrdiff_t>(3 * N * k),
               x.begin() + static_cast<std::ptrdiff_t>(3 * N * (k + 1)));
    if (img_on)
      f.image.assign(img.begin() + static_cast<std::ptrdiff_t>(3 * N * k),
                     img.begin() + static_cast<std::ptrdiff_t>(3 * N * (k + 1)));
    else
      f.image.clear();
    if (!v.empty())
      f.v.assign(v.begin() + static_cast<std::ptrdiff_t>(3 * N * k),
                 v.begin() + static_cast<std::ptrdiff_t>(3 * N * (k + 1)));
    else
      f.v.clear();
    if (!fo.empty())
      f.f.assign(fo.begin() + static_cast<std::ptrdiff_t>(3 * N * k),
                 fo.begin() + static_cast<std::ptrdiff_t>(3 * N * (k + 1)));
    else
      f.f.clear();
    std::array<double, 3> lo{0, 0, 0};
    if (has_offset) lo = {o[3 * k], o[3 * k + 1], o[3 * k + 2]};
    f.box = box_from_edges(P, e.data() + (m.edges_fixed ? 0 : ne * k), ne, m.edges_matrix, lo);
    f.box.periodic = m.periodic;
    f.has_thermo = false;
    f.thermo = Thermo{};
    check_frame(f, m.meta, first + k, m.path);
  }
}

}  // namespace cg::io
