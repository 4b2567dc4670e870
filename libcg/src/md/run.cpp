#include "cg/md/run.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "cg/core/error.hpp"
#include "cg/core/progress.hpp"
#include "cg/io/atomic_file.hpp"
#include "cg/io/h5md.hpp"
#include "cg/md/lammps_session.hpp"
#include "cg/parallel/mpi.hpp"

namespace cg::md {
namespace fs = std::filesystem;

namespace {

std::string num(double v) {
  std::ostringstream o;
  o.precision(17);
  o << v;
  return o.str();
}

std::string join(const std::vector<std::string>& parts) {
  std::string s;
  for (const auto& p : parts) s += (s.empty() ? "" : " ") + p;
  return s;
}

}  // namespace

std::vector<Eigen::Vector3d> lattice_basis(const std::string& style) {
  using V = Eigen::Vector3d;
  if (style == "sc" || style == "chain") return {V(0, 0, 0)};
  if (style == "bcc") return {V(0, 0, 0), V(0.5, 0.5, 0.5)};
  std::vector<V> fcc{V(0, 0, 0), V(0.5, 0.5, 0), V(0.5, 0, 0.5), V(0, 0.5, 0.5)};
  if (style == "fcc") return fcc;
  std::vector<V> dia = fcc;  // diamond: fcc plus the fcc shifted by (1/4,1/4,1/4)
  for (const auto& b : fcc) dia.push_back(b + V(0.25, 0.25, 0.25));
  return dia;
}

// The Atoms lines "id type x y z" of a 3D lattice, ids in the fixed order (z, y, x, basis),
// formatted with std::to_chars: the shortest text that reads back to the same double, as the
// stream's precision 17 does, ~5x faster for the ~1e5 numbers of a large crystal.
std::string lattice_atoms_text(const MdSpec& s, const std::vector<Eigen::Vector3d>& basis) {
  std::string text;
  text.reserve(static_cast<std::size_t>(s.natoms()) * 72);
  char buf[32];
  auto put = [&](auto v, char sep) {
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    text.append(buf, r.ptr);
    text.push_back(sep);
  };
  std::int64_t id = 0;
  for (std::int64_t iz = 0; iz < s.replicate[2]; ++iz)
    for (std::int64_t iy = 0; iy < s.replicate[1]; ++iy)
      for (std::int64_t ix = 0; ix < s.replicate[0]; ++ix)
        for (std::size_t b = 0; b < basis.size(); ++b) {
          const Eigen::Vector3d x =
              s.a *
              (Eigen::Vector3d(static_cast<double>(ix), static_cast<double>(iy), static_cast<double>(iz)) + basis[b]);
          put(++id, ' ');
          put(s.basis_types.empty() ? 1 : s.basis_types[b], ' ');
          put(x[0], ' ');
          put(x[1], ' ');
          put(x[2], '\n');
        }
  return text;
}

void write_system_data(const MdSpec& s, const fs::path& path) {
  // Atoms are numbered here, in a fixed order, so that ids do not depend on the number of
  // MPI ranks (LAMMPS' create_atoms numbers atoms by the rank that owns them).
  const bool bonds = s.potential.style == "harmonic";
  std::ofstream out(path);
  if (!out) throw Error(path.string() + ": cannot write the LAMMPS data file");
  out.precision(17);
  const auto basis = lattice_basis(s.lattice);
  int ntypes = 1;
  for (int t : s.basis_types) ntypes = std::max(ntypes, t);
  out << "# cg-md: " << s.lattice << " lattice, a = " << s.a << "\n\n"
      << s.natoms() << " atoms\n"
      << ntypes << " atom types\n";
  if (bonds) out << s.natoms() << " bonds\n1 bond types\n";
  if (s.is_chain()) {
    const double L = s.a * static_cast<double>(s.replicate[0]);
    out << "\n0 " << L << " xlo xhi\n" << -s.a << " " << s.a << " ylo yhi\n" << -s.a << " " << s.a << " zlo zhi\n";
  } else {
    out << "\n0 " << s.a * static_cast<double>(s.replicate[0]) << " xlo xhi\n0 "
        << s.a * static_cast<double>(s.replicate[1]) << " ylo yhi\n0 " << s.a * static_cast<double>(s.replicate[2])
        << " zlo zhi\n";
  }
  out << "\nMasses\n\n";
  for (std::size_t t = 0; t < s.masses.size(); ++t) out << t + 1 << " " << s.masses[t] << "\n";
  out << "\nAtoms # " << (bonds ? "bond" : "atomic") << "\n\n";
  std::int64_t id = 0;
  if (s.is_chain()) {
    for (std::int64_t i = 0; i < s.replicate[0]; ++i) {
      const double x = (static_cast<double>(i) + 0.5) * s.a;
      ++id;
      out << id << (bonds ? " 1 1 " : " 1 ") << x << " 0 0\n";
    }
  } else {
    out << lattice_atoms_text(s, basis);
  }
  if (bonds) {
    const std::int64_t n = s.replicate[0];
    out << "\nBonds\n\n";
    for (std::int64_t i = 0; i < n; ++i) out << i + 1 << " 1 " << i + 1 << " " << (i + 1) % n + 1 << "\n";
  }
  if (!out) throw Error(path.string() + ": write failed");
}

std::vector<std::string> setup_commands(const MdSpec& s, const std::string& data_file) {
  std::vector<std::string> c;
  const auto& p = s.potential;
  c.push_back("units " + s.units);
  c.push_back("dimension 3");
  c.push_back(s.is_chain() ? "boundary p f f" : "boundary p p p");
  c.push_back(std::string("atom_style ") + (p.style == "harmonic" ? "bond" : "atomic"));
  c.push_back("atom_modify map array");
  c.push_back("read_data " + data_file);
  if (p.style == "lj/cut") {
    c.push_back("pair_style lj/cut " + num(p.cutoff));
    c.push_back("pair_coeff * * " + num(p.epsilon) + " " + num(p.sigma));
  } else if (p.style == "morse") {
    c.push_back("pair_style morse " + num(p.cutoff));
    c.push_back("pair_coeff * * " + num(p.d0) + " " + num(p.alpha) + " " + num(p.r0));
  } else if (p.style == "harmonic") {
    // LAMMPS' bond_style harmonic is E = K (r - r0)^2, so K = mu / 2.
    c.push_back("pair_style zero " + num(1.5 * s.a));
    c.push_back("pair_coeff * *");
    c.push_back("bond_style harmonic");
    c.push_back("bond_coeff 1 " + num(p.spring / 2) + " " + num(p.r0));
    c.push_back("special_bonds lj/coul 1.0 1.0 1.0");
  } else {
    c.push_back("pair_style " + p.style);
    c.push_back("pair_coeff * * " + p.file + (p.elements.empty() ? "" : " " + join(p.elements)));
  }
  const double skin = s.units == "lj" ? 0.3 : (s.units == "si" ? 0.3 * s.a : 1.0);
  c.push_back("neighbor " + num(skin) + " bin");
  c.push_back("neigh_modify every 1 delay 0 check yes");
  // Homogeneous strain: box and atoms deformed affinely.
  const auto& e = s.strain;
  if (e[3] != 0 || e[4] != 0 || e[5] != 0) c.push_back("change_box all triclinic");
  if (e[0] != 0 || e[1] != 0 || e[2] != 0)
    c.push_back("change_box all x scale " + num(1 + e[0]) + " y scale " + num(1 + e[1]) + " z scale " + num(1 + e[2]) +
                " remap");
  if (e[3] != 0 || e[4] != 0 || e[5] != 0) {
    // Tilts as engineering shear of the (strained) box: xy = e_xy * ly etc.
    const double ly = (s.is_chain() ? 1.0 : s.replicate[1] * s.a) * (1 + e[1]);
    const double lz = s.replicate[2] * s.a * (1 + e[2]);
    c.push_back("change_box all xy final " + num(e[3] * ly) + " xz final " + num(e[4] * lz) + " yz final " +
                num(e[5] * lz) + " remap");
  }
  if (s.is_chain()) c.push_back("compute tpartial all temp/partial 1 0 0");
  const std::string temp_id = s.is_chain() ? "tpartial" : "thermo_temp";
  if (s.temperature > 0) {
    c.push_back("velocity all create " + num(s.temperature) + " " + std::to_string(s.seed) +
                " dist gaussian mom yes rot no temp " + temp_id);
    if (s.is_chain()) {
      c.push_back("velocity all set NULL 0.0 0.0");
      c.push_back("velocity all scale " + num(s.temperature) + " temp tpartial");
    }
  }
  c.push_back("timestep " + num(s.timestep));
  // Interatomic forces only: stored before the thermostat's (Langevin) forces are added.
  if (s.forces) c.push_back("fix cg_force all store/force");
  const std::string T = num(s.temperature), tdamp = num(s.damping);
  if (s.ensemble == "nve") {
    c.push_back("fix cg_int all nve");
  } else if (s.ensemble == "nvt") {
    c.push_back("fix cg_int all nvt temp " + T + " " + T + " " + tdamp);
    if (s.is_chain()) c.push_back("fix_modify cg_int temp tpartial");
  } else if (s.ensemble == "langevin") {
    c.push_back("fix cg_int all nve");
    c.push_back("fix cg_bath all langevin " + T + " " + T + " " + tdamp + " " + std::to_string(s.seed + 1) +
                " zero yes");
  } else {  // npt
    const bool tri = e[3] != 0 || e[4] != 0 || e[5] != 0;
    c.push_back("fix cg_int all npt temp " + T + " " + T + " " + tdamp + (tri ? " tri " : " aniso ") + num(s.pressure) +
                " " + num(s.pressure) + " " + num(s.pressure_damping));
  }
  if (s.is_chain()) c.push_back("fix cg_1d all setforce NULL 0.0 0.0");
  c.push_back("thermo_style custom step temp pe ke press pxx pyy pzz pxy pxz pyz");
  if (s.is_chain()) c.push_back("thermo_modify temp tpartial");
  c.push_back("thermo_modify norm no flush yes");
  return c;
}

std::string plain_lammps_input(const MdSpec& s, const std::string& data_file) {
  std::ostringstream o;
  o << "# LAMMPS input equivalent to this cg-md spec, without trajectory output.\n";
  if (!s.input_file.empty())
    o << "include " << s.input_file << "\n";
  else
    for (const auto& c : setup_commands(s, data_file)) o << c << "\n";
  for (const auto& c : s.extra_commands) o << c << "\n";
  o << "thermo " << s.sample_every << "\n";
  o << "run " << s.equilibration_steps << "\n";
  if (s.production_steps > 0) o << "run " << s.production_steps << "\n";
  return o.str();
}

namespace {

// The trajectory's metadata from the running LAMMPS system.
TrajectoryMeta trajectory_meta(const MdSpec& s, LammpsSession& lmp, std::int64_t natoms) {
  TrajectoryMeta meta;
  meta.units = lmp.units();
  meta.timestep = lmp.timestep();
  meta.dimension = s.is_chain() ? 1 : lmp.dimension();
  meta.lammps_version = lmp.version();
  meta.spec = s.text;
  meta.potential = s.input_file.empty() ? s.potential.to_toml() : "";
  meta.id.resize(static_cast<std::size_t>(natoms));
  for (std::size_t i = 0; i < meta.id.size(); ++i) meta.id[i] = static_cast<std::int64_t>(i + 1);
  const auto types = lmp.gather_int("type", 1);
  meta.species.assign(types.begin(), types.end());
  if (lmp.has_per_atom_mass()) {
    meta.mass = lmp.gather_double("rmass", 1);
  } else {
    const auto tm = lmp.type_masses();
    for (int t : types) meta.mass.push_back(tm.at(static_cast<std::size_t>(t)));
  }
  return meta;
}

// The current state into `f`: the per-atom arrays on rank 0 only (the writer's), the step, box
// and thermo values on every rank; f's buffers are reused from frame to frame.
void current_frame(const MdSpec& s, LammpsSession& lmp, double timestep, Frame& f) {
  f.step = lmp.step();
  f.time = static_cast<double>(f.step) * timestep;
  f.box = lmp.box();
  lmp.gather_state_to_root(f.x, f.v, f.image);
  if (s.forces) lmp.gather_fix_into("f_cg_force", 3, f.f);
  f.has_thermo = true;
  f.thermo.temperature = lmp.thermo("temp");
  f.thermo.potential_energy = lmp.thermo("pe");
  f.thermo.kinetic_energy = lmp.thermo("ke");
  f.thermo.pressure = lmp.thermo("press");
  const char* comps[6] = {"pxx", "pyy", "pzz", "pxy", "pxz", "pyz"};
  for (int i = 0; i < 6; ++i) f.thermo.pressure_tensor[i] = lmp.thermo(comps[i]);
}

// The system in LAMMPS: the spec's input file, or the data file cg-md wrote and its commands.
void set_up_system(const MdSpec& s, LammpsSession& lmp, const std::string& data_file) {
  if (!s.input_file.empty()) {
    lmp.file(s.input_file);
    lmp.command("thermo_style custom step temp pe ke press pxx pyy pzz pxy pxz pyz");
    lmp.command("thermo_modify norm no flush yes");
  } else {
    lmp.commands(setup_commands(s, data_file));
  }
}

}  // namespace

RunSummary run_md(const MdSpec& s, const RunOptions& opt, io::Provenance prov) {
  ensure_mpi();  // LAMMPS needs MPI even on one process; a serial run starts it only here
  RunSummary sum;
  sum.log = opt.log.empty() ? opt.output.parent_path() / (opt.output.stem().string() + ".lammps.log") : opt.log;
  // Only rank 0 writes files; rank0_do makes a failure there an error on every rank.
  std::unique_ptr<io::AtomicOutput> out, data_guard;
  std::string data_file;
  rank0_do(opt.comm, [&] {
    out = std::make_unique<io::AtomicOutput>(opt.output);
    if (s.input_file.empty()) {
      // The system's data file (a temporary beside the output); all ranks read it via LAMMPS.
      data_guard = std::make_unique<io::AtomicOutput>(opt.output.parent_path() /
                                                      ("." + opt.output.filename().string() + ".data"));
      write_system_data(s, data_guard->temp_path());
      data_file = data_guard->temp_path().string();
    }
  });
  bcast_string(opt.comm, data_file);
  LammpsSession lmp(opt.comm, sum.log.string(), opt.screen);
  set_up_system(s, lmp, data_file);
  data_guard.reset();  // the data file is no longer needed
  lmp.commands(s.extra_commands);
  lmp.command("thermo " + std::to_string(s.sample_every));
  sum.natoms = lmp.natoms();
  if (sum.natoms <= 0) throw Error("the LAMMPS system has zero atoms");
  if (lmp.units() != s.units && s.input_file.empty())
    throw Error("internal error: LAMMPS runs in units '" + lmp.units() + "'");
  const TrajectoryMeta meta = trajectory_meta(s, lmp, sum.natoms);
  lmp.command(s.equilibration_steps > 0 ? "run " + std::to_string(s.equilibration_steps) : std::string("run 0"));
  std::unique_ptr<io::H5mdWriter> writer;
  rank0_do(opt.comm, [&] {
    io::H5mdOptions ho;
    ho.creator = "cg-md";
    ho.forces = s.forces;
    writer = std::make_unique<io::H5mdWriter>(out->temp_path(), meta, ho);
  });
  double tsum = 0;
  Progress bar("cg-md", static_cast<std::size_t>(s.frames()));
  Frame f;
  for (std::int64_t k = 0; k < s.frames(); ++k) {
    if (k > 0) lmp.command("run " + std::to_string(s.sample_every) + " pre no post no");
    current_frame(s, lmp, meta.timestep, f);
    tsum += f.thermo.temperature;
    rank0_do(opt.comm, [&] { writer->append(f); });
    bar.tick();
  }
  bar.done();
  sum.frames = s.frames();
  sum.mean_temperature = tsum / static_cast<double>(sum.frames);
  rank0_do(opt.comm, [&] {
    prov.parameters = s.text;
    if (!s.input_file.empty()) prov.add_input(s.input_file);
    if (!s.potential.file.empty()) prov.add_input(s.potential.file);
    writer->finish(prov);
    writer.reset();
    out->commit();
    io::seed_sha256(opt.output);  // the stages that read the trajectory hash it with a stat
  });
  return sum;
}

}  // namespace cg::md
