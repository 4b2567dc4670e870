#include "cg/md/lammps_session.hpp"

#define LAMMPS_LIB_MPI 1  // exposes lammps_open(..., MPI_Comm, ...)
#include <library.h>

#include <dlfcn.h>

#include <cerrno>  // program_invocation_short_name (glibc)
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>

#include "cg/core/error.hpp"
#include "cg/io/atomic_file.hpp"

namespace cg::md {
namespace {

// LAMMPS' C interface, loaded with dlopen on the first session: the tools that embed LAMMPS do
// not load liblammps and its ~40 libraries (~45 ms of CPU) at start-up, so --help, --version and
// validation errors stay fast. Same functions and signatures as library.h.
// (Kept out of clang-format: version 14 does not reach a fixed point on this macro.)
// clang-format off
#define CG_LAMMPS_FUNCTIONS(X) \
  X(lammps_open) X(lammps_close) X(lammps_command) X(lammps_file) X(lammps_get_natoms) \
  X(lammps_extract_global) X(lammps_extract_setting) X(lammps_get_thermo) X(lammps_extract_box) \
  X(lammps_gather_atoms) X(lammps_decode_image_flags) X(lammps_extract_atom) X(lammps_version) X(lammps_gather)
// clang-format on

struct Api {
#define CG_LAMMPS_MEMBER(f) decltype(&::f) f = nullptr;
  CG_LAMMPS_FUNCTIONS(CG_LAMMPS_MEMBER)
#undef CG_LAMMPS_MEMBER
};

Api load_api() {
  void* h = dlopen("liblammps.so.0", RTLD_NOW | RTLD_GLOBAL);
  if (h == nullptr) h = dlopen("liblammps.so", RTLD_NOW | RTLD_GLOBAL);
  if (h == nullptr) throw Error(std::string("cannot load LAMMPS (liblammps.so.0): ") + dlerror());
  Api a;
#define CG_LAMMPS_LOAD(f)                               \
  a.f = reinterpret_cast<decltype(&::f)>(dlsym(h, #f)); \
  if (a.f == nullptr) throw Error("LAMMPS library without " #f " (liblammps.so.0)");
  CG_LAMMPS_FUNCTIONS(CG_LAMMPS_LOAD)
#undef CG_LAMMPS_LOAD
  return a;
}

const Api& api() {
  static const Api a = load_api();
  return a;
}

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

LammpsSession::LammpsSession(MPI_Comm comm, const std::string& log_path, bool screen) : comm_(comm), log_(log_path) {
  std::vector<std::string> args{"cg-md", "-log", log_path, "-nocite"};
  if (!screen) {
    args.push_back("-screen");
    args.push_back("none");
  }
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  lmp_ = api().lammps_open(static_cast<int>(argv.size()), argv.data(), comm, nullptr);
  if (!lmp_) throw Error("cannot start LAMMPS");
  g_log = log_path;
  io::set_abnormal_exit_hook(print_lammps_failure);
}

LammpsSession::~LammpsSession() {
  if (lmp_) api().lammps_close(lmp_);
  g_cmd.clear();
  io::set_abnormal_exit_hook(nullptr);
}

void LammpsSession::command(const std::string& cmd) {
  transcript_.push_back(cmd);
  g_cmd = cmd;
  api().lammps_command(lmp_, cmd.c_str());
  g_cmd.clear();
}

void LammpsSession::commands(const std::vector<std::string>& cmds) {
  for (const auto& c : cmds) command(c);
}

void LammpsSession::file(const std::string& path) {
  transcript_.push_back("include " + path);
  g_cmd = "include " + path;
  api().lammps_file(lmp_, path.c_str());
  g_cmd.clear();
}

std::int64_t LammpsSession::natoms() const { return static_cast<std::int64_t>(api().lammps_get_natoms(lmp_)); }

std::int64_t LammpsSession::step() const {
  return *static_cast<std::int64_t*>(api().lammps_extract_global(lmp_, "ntimestep"));
}

double LammpsSession::timestep() const { return *static_cast<double*>(api().lammps_extract_global(lmp_, "dt")); }

std::string LammpsSession::units() const {
  return static_cast<const char*>(api().lammps_extract_global(lmp_, "units"));
}

int LammpsSession::dimension() const { return api().lammps_extract_setting(lmp_, "dimension"); }

double LammpsSession::thermo(const std::string& keyword) const {
  return api().lammps_get_thermo(lmp_, keyword.c_str());
}

Box LammpsSession::box() const {
  double lo[3], hi[3], xy = 0, yz = 0, xz = 0;
  int periodic[3], changed = 0;
  api().lammps_extract_box(lmp_, lo, hi, &xy, &yz, &xz, periodic, &changed);
  Box b;
  b.lo = {lo[0], lo[1], lo[2]};
  b.len = {hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]};
  b.xy = xy;
  b.xz = xz;
  b.yz = yz;
  b.periodic = {periodic[0] != 0, periodic[1] != 0, periodic[2] != 0};
  return b;
}

void LammpsSession::gather_double_into(const std::string& name, int count, std::vector<double>& out) const {
  out.resize(static_cast<std::size_t>(natoms()) * count);
  std::string n = name;
  api().lammps_gather_atoms(lmp_, n.data(), 1, count, out.data());
}

void LammpsSession::gather_fix_into(const std::string& name, int count, std::vector<double>& out) const {
  out.resize(static_cast<std::size_t>(natoms()) * count);
  std::string n = name;
  api().lammps_gather(lmp_, n.data(), 1, count, out.data());
}

std::vector<double> LammpsSession::gather_double(const std::string& name, int count) const {
  std::vector<double> out;
  gather_double_into(name, count, out);
  return out;
}

std::vector<int> LammpsSession::gather_int(const std::string& name, int count) const {
  std::vector<int> out(static_cast<std::size_t>(natoms()) * count);
  std::string n = name;
  api().lammps_gather_atoms(lmp_, n.data(), 0, count, out.data());
  return out;
}

void LammpsSession::gather_images_into(std::vector<std::int32_t>& out) const {
  // The packed flags go to a buffer the session keeps (reused frame after frame).
  const auto N = static_cast<std::size_t>(natoms());
  packed_.resize(N);
  std::string n = "image";
  api().lammps_gather_atoms(lmp_, n.data(), 0, 1, packed_.data());
  out.resize(3 * N);
  int flags[3];
  for (std::size_t i = 0; i < N; ++i) {
    api().lammps_decode_image_flags(packed_[i], flags);
    out[3 * i] = flags[0];
    out[3 * i + 1] = flags[1];
    out[3 * i + 2] = flags[2];
  }
}

namespace {

constexpr int kStateWidth = 8;  // id, x[3], v[3], packed image flags: doubles (exact: ids < 2^53)

// This rank's atoms as records of kStateWidth doubles.
void pack_local_state(void* lmp, std::vector<double>& out) {
  const auto& a = api();
  const int nlocal = a.lammps_extract_setting(lmp, "nlocal");
  const bool tag64 = a.lammps_extract_setting(lmp, "tagint") == 8;
  const auto* id = a.lammps_extract_atom(lmp, "id");
  const auto* const* x = static_cast<double**>(a.lammps_extract_atom(lmp, "x"));
  const auto* const* v = static_cast<double**>(a.lammps_extract_atom(lmp, "v"));
  const auto* img = static_cast<const int*>(a.lammps_extract_atom(lmp, "image"));
  out.resize(static_cast<std::size_t>(nlocal) * kStateWidth);
  for (int i = 0; i < nlocal; ++i) {
    double* r = &out[static_cast<std::size_t>(i) * kStateWidth];
    r[0] = tag64 ? static_cast<double>(static_cast<const std::int64_t*>(id)[i])
                 : static_cast<double>(static_cast<const std::int32_t*>(id)[i]);
    for (int k = 0; k < 3; ++k) r[1 + k] = x[i][k], r[4 + k] = v[i][k];
    r[7] = static_cast<double>(img[i]);
  }
}

}  // namespace

void LammpsSession::gather_state_to_root(std::vector<double>& x, std::vector<double>& v,
                                         std::vector<std::int32_t>& image) const {
  // imageint must be an int for lammps_decode_image_flags as declared (LAMMPS_SMALLBIG, the
  // OS package's build), and MPI counts are ints (up to ~2.7e8 atoms here); anything else takes
  // the all-reduce path.
  if (api().lammps_extract_setting(lmp_, "imageint") != 4 || natoms() > INT_MAX / kStateWidth) {
    gather_double_into("x", 3, x);
    gather_double_into("v", 3, v);
    gather_images_into(image);
    return;
  }
  int rank = 0, size = 1;
  MPI_Comm_rank(comm_, &rank);
  MPI_Comm_size(comm_, &size);
  pack_local_state(lmp_, send_);
  const int mine = static_cast<int>(send_.size());
  std::vector<int> counts(rank == 0 ? size : 0), displs(rank == 0 ? size : 0);
  MPI_Gather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, comm_);
  int total = 0;
  for (int r = 0; r < static_cast<int>(counts.size()); ++r) displs[r] = total, total += counts[r];
  recv_.resize(static_cast<std::size_t>(total));
  MPI_Gatherv(send_.data(), mine, MPI_DOUBLE, recv_.data(), counts.data(), displs.data(), MPI_DOUBLE, 0, comm_);
  int ok = 1;
  if (rank == 0) {
    const auto N = static_cast<std::size_t>(natoms());
    x.resize(3 * N), v.resize(3 * N), image.resize(3 * N);
    std::vector<char> seen(N, 0);
    ok = recv_.size() == N * kStateWidth ? 1 : 0;
    for (std::size_t q = 0; ok && q < N; ++q) {
      const double* r = &recv_[q * kStateWidth];
      const auto id = static_cast<std::int64_t>(r[0]);
      if (id < 1 || id > static_cast<std::int64_t>(N) || seen[static_cast<std::size_t>(id - 1)]) {
        ok = 0;
        break;
      }
      const auto j = static_cast<std::size_t>(id - 1);
      seen[j] = 1;
      int flags[3];
      api().lammps_decode_image_flags(static_cast<int>(r[7]), flags);
      for (int k = 0; k < 3; ++k) x[3 * j + k] = r[1 + k], v[3 * j + k] = r[4 + k], image[3 * j + k] = flags[k];
    }
  } else {
    x.clear(), v.clear(), image.clear();
  }
  MPI_Bcast(&ok, 1, MPI_INT, 0, comm_);
  if (!ok) throw Error("the LAMMPS atom ids are not 1..N (cg-md needs consecutive ids from 1)");
}

int LammpsSession::ntypes() const { return api().lammps_extract_setting(lmp_, "ntypes"); }

bool LammpsSession::has_per_atom_mass() const { return api().lammps_extract_atom(lmp_, "rmass") != nullptr; }

std::vector<double> LammpsSession::type_masses() const {
  const auto* m = static_cast<const double*>(api().lammps_extract_atom(lmp_, "mass"));
  if (!m) return {};
  return std::vector<double>(m, m + ntypes() + 1);
}

std::string LammpsSession::version() const { return "LAMMPS " + std::to_string(api().lammps_version(lmp_)); }

}  // namespace cg::md
