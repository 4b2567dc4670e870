#include "cg/md/lammps_session.hpp"

#define LAMMPS_LIB_MPI 1  // exposes lammps_open(..., MPI_Comm, ...)
#include <library.h>

#include <cerrno>  // program_invocation_short_name (glibc)
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>

#include "cg/core/error.hpp"
#include "cg/io/atomic_file.hpp"

namespace cg::md {
namespace {

// Called at exit(): LAMMPS died. Repeat its ERROR lines from the log so they are not lost.
std::string g_log;
std::string g_cmd;
// Messages start with the running tool's name (cg-md, cg-dispersion, cg-export, ... all embed LAMMPS).
void print_lammps_failure() {
  const std::string tool = std::string(program_invocation_short_name) + ": ";
  std::string note = tool + "LAMMPS stopped the run";
  if (!g_cmd.empty()) note += " at the command '" + g_cmd + "'";
  if (!g_log.empty() && g_log != "none") {
    std::ifstream in(g_log);
    std::string line, errors;
    while (std::getline(in, line))
      if (line.rfind("ERROR", 0) == 0) errors += "  " + line + "\n";
    if (!errors.empty()) note += ":\n" + errors.substr(0, errors.size() - 1);
    note += "\n" + tool + "LAMMPS' full log: " + g_log;
  }
  note += "\n" + tool + "no output was written";
  std::fprintf(stderr, "%s\n", note.c_str());
}

}  // namespace

std::string lammps_potentials_dir() {
  if (const char* p = std::getenv("LAMMPS_POTENTIALS")) return p;
  return "/usr/share/lammps/potentials";
}

LammpsSession::LammpsSession(MPI_Comm comm, const std::string& log_path, bool screen) : log_(log_path) {
  std::vector<std::string> args{"cg-md", "-log", log_path, "-nocite"};
  if (!screen) {
    args.push_back("-screen");
    args.push_back("none");
  }
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  lmp_ = lammps_open(static_cast<int>(argv.size()), argv.data(), comm, nullptr);
  if (!lmp_) throw Error("cannot start LAMMPS");
  g_log = log_path;
  io::set_abnormal_exit_hook(print_lammps_failure);
}

LammpsSession::~LammpsSession() {
  if (lmp_) lammps_close(lmp_);
  g_cmd.clear();
  io::set_abnormal_exit_hook(nullptr);
}

void LammpsSession::command(const std::string& cmd) {
  transcript_.push_back(cmd);
  g_cmd = cmd;
  lammps_command(lmp_, cmd.c_str());
  g_cmd.clear();
}

void LammpsSession::commands(const std::vector<std::string>& cmds) {
  for (const auto& c : cmds) command(c);
}

void LammpsSession::file(const std::string& path) {
  transcript_.push_back("include " + path);
  g_cmd = "include " + path;
  lammps_file(lmp_, path.c_str());
  g_cmd.clear();
}

std::int64_t LammpsSession::natoms() const { return static_cast<std::int64_t>(lammps_get_natoms(lmp_)); }

std::int64_t LammpsSession::step() const {
  return *static_cast<std::int64_t*>(lammps_extract_global(lmp_, "ntimestep"));
}

double LammpsSession::timestep() const { return *static_cast<double*>(lammps_extract_global(lmp_, "dt")); }

std::string LammpsSession::units() const { return static_cast<const char*>(lammps_extract_global(lmp_, "units")); }

int LammpsSession::dimension() const { return lammps_extract_setting(lmp_, "dimension"); }

double LammpsSession::thermo(const std::string& keyword) const { return lammps_get_thermo(lmp_, keyword.c_str()); }

Box LammpsSession::box() const {
  double lo[3], hi[3], xy = 0, yz = 0, xz = 0;
  int periodic[3], changed = 0;
  lammps_extract_box(lmp_, lo, hi, &xy, &yz, &xz, periodic, &changed);
  Box b;
  b.lo = {lo[0], lo[1], lo[2]};
  b.len = {hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]};
  b.xy = xy;
  b.xz = xz;
  b.yz = yz;
  b.periodic = {periodic[0] != 0, periodic[1] != 0, periodic[2] != 0};
  return b;
}

std::vector<double> LammpsSession::gather_double(const std::string& name, int count) const {
  std::vector<double> out(static_cast<std::size_t>(natoms()) * count);
  std::string n = name;
  lammps_gather_atoms(lmp_, n.data(), 1, count, out.data());
  return out;
}

std::vector<double> LammpsSession::gather_fix(const std::string& name, int count) const {
  std::vector<double> out(static_cast<std::size_t>(natoms()) * count);
  std::string n = name;
  lammps_gather(lmp_, n.data(), 1, count, out.data());
  return out;
}

std::vector<int> LammpsSession::gather_int(const std::string& name, int count) const {
  std::vector<int> out(static_cast<std::size_t>(natoms()) * count);
  std::string n = name;
  lammps_gather_atoms(lmp_, n.data(), 0, count, out.data());
  return out;
}

std::vector<std::int32_t> LammpsSession::gather_images() const {
  const auto packed = gather_int("image", 1);
  std::vector<std::int32_t> out(3 * packed.size());
  int flags[3];
  for (std::size_t i = 0; i < packed.size(); ++i) {
    lammps_decode_image_flags(packed[i], flags);
    out[3 * i] = flags[0];
    out[3 * i + 1] = flags[1];
    out[3 * i + 2] = flags[2];
  }
  return out;
}

int LammpsSession::ntypes() const { return lammps_extract_setting(lmp_, "ntypes"); }

bool LammpsSession::has_per_atom_mass() const { return lammps_extract_atom(lmp_, "rmass") != nullptr; }

std::vector<double> LammpsSession::type_masses() const {
  const auto* m = static_cast<const double*>(lammps_extract_atom(lmp_, "mass"));
  if (!m) return {};
  return std::vector<double>(m, m + ntypes() + 1);
}

std::string LammpsSession::version() const { return "LAMMPS " + std::to_string(lammps_version(lmp_)); }

}  // namespace cg::md
