// The bad-input corpus: files and keys as a user's other programs (or a crash, or a typo) make
// them, fed to every tool. Each case must end with exit status 1 (runtime) or 2 (usage), exactly
// one line on stderr that names the problem (the needle: the file, frame, atom, key and/or value),
// no file left in the run's folder besides its inputs, in bounded time (20 s) and memory
// (300 MB peak RSS: a file claiming 1e11 atoms must not allocate them).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <set>

#include "cg/io/hdf5.hpp"
#include "support/testing.hpp"

namespace fs = std::filesystem;
namespace t = cg::testing;

namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();

// Good inputs, made once by the tools themselves: a cg-md trajectory (fcc LJ, 256 atoms, 5
// frames), its density.h5, the body, the homogenized body, a cg-pd checkpoint.
struct Inputs {
  t::TempDir dir;
  Inputs() {
    dir.write("md.toml",
              "units = \"lj\"\nmasses = [1.0]\n[lattice]\nstyle = \"fcc\"\nconstant = 1.5496\nreplicate = [4, 4, 4]\n"
              "[potential]\nstyle = \"lj/cut\"\nepsilon = 1.0\nsigma = 1.0\n[run]\ntemperature = 0.01\n"
              "ensemble = \"langevin\"\nproduction_steps = 40\nsample_every = 10\n");
    must({"cg-md", "-q", "-c", "md.toml", "-o", "traj.h5"});
    must({"cg-density", "traj.h5", "-q", "--set", "kernel.radius=2.0", "-o", "density.h5"});
    must({"cg-body", "density.h5", "-q", "-o", "body.h5"});
    must({"cg-homogenize", "body.h5", "-q", "--set", "spacing=1.5496", "-o", "hom.h5"});
    dir.write("pd.toml", pd_toml(""));
    must({"cg-pd", "-q", "-c", "pd.toml", "-o", "pd.h5"});
  }
  // `run_extra`: more [run] keys (e.g. restart = "ck.h5").
  static std::string pd_toml(const std::string& run_extra) {
    return "units = \"lj\"\n[body]\nsource = \"lattice\"\nspacing = 1.0\nregion = \"block\"\nlo = [0, 0, 0]\nhi = [6, "
           "6, 6]\n"
           "periodic = \"xyz\"\ndensity = 1.0\n[model]\nname = \"pmb\"\nc = 1.0\nhorizon = 1.5\n[run]\ndt = "
           "0.01\nsteps = 20\n" +
           run_extra + "[output]\ncheckpoint = \"ck.h5\"\n";
  }
  void must(std::vector<std::string> argv) {
    argv[0] = t::tool(argv[0]).string();
    const auto r = t::run_measured(argv, dir.path(), 120);
    if (r.status != 0) throw std::runtime_error(argv[0] + " failed while making the corpus's inputs: " + r.err);
  }
  fs::path operator/(const std::string& n) const { return dir / n; }
};

const Inputs& inputs() {
  static const Inputs in;
  return in;
}

// --- editing HDF5 files the way a corrupt or foreign writer would -----------------------------
template <class T>
void replace(const fs::path& file, const std::string& path, const std::vector<T>& data,
             const std::vector<hsize_t>& dims) {
  const auto f = cg::h5::File::open_rw(file);
  H5Ldelete(f.root().id(), path.c_str(), H5P_DEFAULT);
  f.root().write(path, data, dims);
}

template <class T>
void edit(const fs::path& file, const std::string& path, const std::function<void(std::vector<T>&)>& change) {
  std::vector<hsize_t> dims;
  std::vector<T> v;
  {
    const auto f = cg::h5::File::open_read(file);
    v = f.root().read<T>(path, &dims);
  }
  change(v);
  replace(file, path, v, dims);
}

void remove_object(const fs::path& file, const std::string& path) {
  const auto f = cg::h5::File::open_rw(file);
  H5Ldelete(f.root().id(), path.c_str(), H5P_DEFAULT);
}

// A chunked dataset of the given shape whose chunks are never written: a few hundred bytes of
// file claiming any size (as a corrupt header would).
void claim(const fs::path& file, const std::string& path, const std::vector<hsize_t>& dims) {
  remove_object(file, path);
  const auto f = cg::h5::File::open_rw(file);
  const cg::h5::Id space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr));
  const cg::h5::Id dcpl(H5Pcreate(H5P_DATASET_CREATE));
  std::vector<hsize_t> chunk(dims.size(), 1);
  chunk.back() = dims.back();
  H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data());
  const cg::h5::Id ds(
      H5Dcreate2(f.root().id(), path.c_str(), H5T_NATIVE_DOUBLE, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT));
  ASSERT_TRUE(ds.valid());
}

template <class V>
void attr(const fs::path& file, const std::string& obj, const std::string& name, V value) {
  const auto f = cg::h5::File::open_rw(file);
  f.root().set_attr(name, value, obj);
}

void truncate_file(const fs::path& file, double fraction) {
  fs::resize_file(file, static_cast<std::uintmax_t>(static_cast<double>(fs::file_size(file)) * fraction));
}

// --- text inputs ----------------------------------------------------------------------------------
std::string dump_frame(long step, const std::string& atoms_header, const std::vector<std::string>& rows,
                       const std::string& n = "") {
  std::string s = "ITEM: TIMESTEP\n" + std::to_string(step) + "\nITEM: NUMBER OF ATOMS\n" +
                  (n.empty() ? std::to_string(rows.size()) : n) +
                  "\nITEM: BOX BOUNDS pp pp pp\n0 4\n0 4\n0 4\nITEM: ATOMS " + atoms_header + "\n";
  for (const auto& r : rows) s += r + "\n";
  return s;
}
const std::vector<std::string> kRows = {"1 1 0.5 0.5 0.5", "2 1 1.5 0.5 0.5", "3 1 0.5 1.5 0.5", "4 1 0.5 0.5 1.5"};
std::vector<std::string> rows_with(std::size_t k, const std::string& row) {
  auto r = kRows;
  r[k] = row;
  return r;
}
const char* kData = "data\n\n4 atoms\n1 atom types\n\n0 4 xlo xhi\n0 4 ylo yhi\n0 4 zlo zhi\n\nMasses\n\n1 1.0\n\n";
const char* kPeri =
    "peri\n\n4 atoms\n1 atom types\n\n0 4 xlo xhi\n0 4 ylo yhi\n0 4 zlo zhi\n\nAtoms # peri\n\n"
    "1 1 1.0 1.0 0.5 0.5 0.5\n2 1 1.0 1.0 1.5 0.5 0.5\n3 1 1.0 1.0 0.5 1.5 0.5\n4 1 1.0 1.0 0.5 0.5 1.5\n";
std::string peri_toml(const std::string& model = "c = 1.0\nhorizon = 1.5") {
  return "units = \"lj\"\n[body]\nsource = \"lammps_data\"\nfile = \"body.data\"\nlattice_spacing = 1.0\n[model]\nname "
         "= \"pmb\"\n" +
         model + "\n[run]\ndt = 0.01\nsteps = 5\n";
}
std::string replace_text(std::string s, const std::string& from, const std::string& to) {
  const auto p = s.find(from);
  if (p == std::string::npos) throw std::runtime_error("replace_text: '" + from + "' not found");
  return s.replace(p, from.size(), to);
}

struct Case {
  std::string name;
  std::vector<std::string> copy;                // good inputs copied into the run's folder
  std::function<void(const t::TempDir&)> make;  // the damage
  std::vector<std::string> argv;                // tool and arguments (run in that folder)
  int status;                                   // 1 or 2
  std::vector<std::string> needles;             // all in the error line
};

std::vector<Case> corpus() {
  using D = const t::TempDir&;
  auto text = [](const std::string& file, const std::string& s) { return [=](D d) { d.write(file, s); }; };
  const std::vector<std::string> import = {"cg-md", "import", "in.dump", "--mass", "1=1.0", "-o", "out.h5"};
  const std::vector<std::string> density = {"cg-density",        "traj.h5", "-q",    "--set",
                                            "kernel.radius=2.0", "-o",      "out.h5"};
  const std::vector<std::string> body = {"cg-body", "density.h5", "-q", "-o", "out.h5"};
  const std::vector<std::string> homogenize = {"cg-homogenize",  "body.h5", "-q",    "--set",
                                               "spacing=1.5496", "-o",      "out.h5"};
  const std::vector<std::string> rescale = {"cg-rescale", "hom.h5", "-q", "--set", "horizon=3.0", "-o", "out.h5"};
  const std::vector<std::string> pd = {"cg-pd", "-q", "-c", "run.toml", "-o", "out.h5"};
  const std::vector<std::string> md = {"cg-md", "-q", "-c", "spec.toml", "-o", "out.h5"};
  const std::string md_spec =
      "units = \"lj\"\nmasses = [1.0]\n[lattice]\nstyle = \"fcc\"\ndensity = 1.0\nreplicate = [2, 2, 2]\n"
      "[potential]\nstyle = \"lj/cut\"\nepsilon = 1.0\nsigma = 1.0\n[run]\ntemperature = 0.1\n";
  const std::string pd_body =
      "units = \"lj\"\n[body]\nsource = \"body_h5\"\nfile = \"body.h5\"\n[run]\ndt = 0.001\nsteps = 5\n";
  std::vector<Case> c = {
      // LAMMPS dump text (cg-md import)
      {"dump: NaN position", {}, text("in.dump", dump_frame(0, "id type x y z", rows_with(1, "2 1 nan 0.5 0.5"))), import, 1,
       {"in.dump:", "step 0", "atom id 2", "position x", "nan"}},
      {"dump: infinite velocity", {}, text("in.dump", dump_frame(0, "id type x y z vx vy vz", {"1 1 0 0 0 0 0 0", "2 1 1 1 1 0 -inf 0"})),
       import, 1, {"atom id 2", "velocity vy", "-inf"}},
      {"dump: NaN in the second frame", {},
       text("in.dump", dump_frame(0, "id type x y z", kRows) + dump_frame(10, "id type x y z", rows_with(3, "4 1 0.5 NaN 1.5"))), import, 1,
       {"step 10", "atom id 4", "position y"}},
      {"dump: truncated frame", {}, text("in.dump", dump_frame(0, "id type x y z", {kRows[0], kRows[1]}, "4")), import, 1,
       {"in.dump:", "ends after 2 of 4 atoms"}},
      {"dump: claims 1e11 atoms", {}, text("in.dump", dump_frame(0, "id type x y z", kRows, "100000000000")), import, 1,
       {"ends after 4 of 100000000000 atoms"}},
      {"dump: no type column", {}, text("in.dump", dump_frame(0, "id x y z", {"1 0 0 0"})), import, 1, {"no 'type' column"}},
      {"dump: atom count changes", {}, text("in.dump", dump_frame(0, "id type x y z", kRows) + dump_frame(5, "id type x y z", {kRows[0]})),
       import, 1, {"atom count changes", "4 then 1"}},
      {"dump: duplicate id", {}, text("in.dump", dump_frame(0, "id type x y z", rows_with(2, "1 1 0.5 1.5 0.5"))), import, 1,
       {"atom id 1 appears twice"}},
      {"dump: type 0", {}, text("in.dump", dump_frame(0, "id type x y z", rows_with(0, "1 0 0.5 0.5 0.5"))), import, 1,
       {"atom id 1", "atom type 0"}},
      {"dump: not a number", {}, text("in.dump", dump_frame(0, "id type x y z", rows_with(0, "1 1 0.5x 0.5 0.5"))), import, 1,
       {"'0.5x' is not a number"}},
      {"dump: infinite box bound", {}, text("in.dump", replace_text(dump_frame(0, "id type x y z", kRows), "0 4\n0 4\n0 4", "0 4\n0 inf\n0 4")),
       import, 1, {"box bound is not finite", "inf"}},
      {"dump: image flag overflow", {}, text("in.dump", dump_frame(0, "id type x y z ix iy iz", {"1 1 0 0 0 0 0 99999999999"})), import, 1,
       {"atom id 1", "image flag iz = 99999999999"}},
      {"dump: not a dump", {}, text("in.dump", std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16)), import, 1, {"expected 'ITEM: TIMESTEP'"}},
      {"dump: empty file", {}, text("in.dump", ""), import, 1, {"in.dump", "no frames"}},
      {"dump: steps go back", {}, text("in.dump", dump_frame(10, "id type x y z", kRows) + dump_frame(5, "id type x y z", kRows)), import, 1,
       {"step 5 does not follow step 10"}},
      // LAMMPS data files
      {"data: NaN mass", {}, [](D d) { d.write("in.dump", dump_frame(0, "id type x y z", kRows)); d.write("in.data", replace_text(kData, "1 1.0", "1 nan")); },
       {"cg-md", "import", "in.dump", "--data", "in.data", "-o", "out.h5"}, 1, {"in.data:", "type 1", "positive and finite", "nan"}},
      {"data: Masses type beyond the atom types", {},
       [](D d) { d.write("in.dump", dump_frame(0, "id type x y z", kRows)); d.write("in.data", replace_text(kData, "1 1.0", "1 1.0\n3 2.0")); },
       {"cg-md", "import", "in.dump", "--data", "in.data", "-o", "out.h5"}, 1, {"in.data:", "type 3 is outside 1..1"}},
      {"data: no Masses section", {}, [](D d) { d.write("in.dump", dump_frame(0, "id type x y z", kRows)); d.write("in.data", "data\n\n4 atoms\n"); },
       {"cg-md", "import", "in.dump", "--data", "in.data", "-o", "out.h5"}, 1, {"in.data", "no Masses section"}},
      {"peri data: NaN volume", {}, [](D d) { d.write("body.data", replace_text(kPeri, "2 1 1.0 1.0", "2 1 nan 1.0")); d.write("run.toml", peri_toml()); },
       pd, 1, {"body.data:", "atom 2", "volume", "nan"}},
      {"peri data: header claims 1e11 atoms", {},
       [](D d) { d.write("body.data", replace_text(kPeri, "4 atoms", "100000000000 atoms")); d.write("run.toml", peri_toml()); }, pd, 1,
       {"body.data", "header says 100000000000 atoms", "has 4"}},
      {"peri data: bad atom count", {}, [](D d) { d.write("body.data", replace_text(kPeri, "4 atoms", "4e3 atoms")); d.write("run.toml", peri_toml()); },
       pd, 1, {"body.data:3", "bad atom count"}},
      {"peri data: infinite box", {}, [](D d) { d.write("body.data", replace_text(kPeri, "0 4 ylo", "0 inf ylo")); d.write("run.toml", peri_toml()); },
       pd, 1, {"body.data:", "0 inf ylo yhi", "finite"}},
      // TOML configurations and keys
      {"toml: syntax error", {}, text("spec.toml", "units = \"lj\n"), md, 2, {"spec.toml:1", "syntax"}},
      {"toml: unknown key", {}, text("spec.toml", md_spec + "tempreature = 1.0\n"), md, 2, {"spec.toml:", "run.tempreature", "unknown key"}},
      {"toml: negative temperature", {}, text("spec.toml", replace_text(md_spec, "temperature = 0.1", "temperature = -3")), md, 2,
       {"run.temperature", ">= 0", "-3"}},
      {"toml: NaN temperature", {}, text("spec.toml", replace_text(md_spec, "temperature = 0.1", "temperature = nan")), md, 2,
       {"run.temperature", "finite", "nan"}},
      {"toml: 1e12 atoms", {}, text("spec.toml", replace_text(md_spec, "[2, 2, 2]", "[10000, 10000, 10000]")), md, 2,
       {"lattice.replicate", "4000000000000 atoms"}},
      {"toml: missing potential file", {},
       text("spec.toml", replace_text(md_spec, "style = \"lj/cut\"\nepsilon = 1.0\nsigma = 1.0", "style = \"eam\"\nfile = \"nope.eam\"")),
       {"cg-md", "-q", "-c", "spec.toml", "--set", "units=metal", "-o", "out.h5"}, 2, {"potential.file", "nope.eam"}},
      {"toml: model.c = inf (cg-pd)", {}, [](D d) { d.write("body.data", kPeri); d.write("run.toml", peri_toml("c = inf\nhorizon = 1.5")); }, pd, 2,
       {"run.toml:", "model.c", "finite", "inf"}},
      {"toml: --set kernel.radius=inf (cg-density)", {"traj.h5"}, nullptr,
       {"cg-density", "traj.h5", "-q", "--set", "kernel.radius=inf", "-o", "out.h5"}, 2, {"kernel.radius", "finite", "inf"}},
      {"toml: --set horizon=nan (cg-rescale)", {"hom.h5"}, nullptr, {"cg-rescale", "hom.h5", "-q", "--set", "horizon=nan", "-o", "out.h5"}, 2,
       {"horizon", "finite", "nan"}},
      {"toml: lattice of 1e15 sites (cg-pd)", {}, text("run.toml", replace_text(Inputs::pd_toml(""), "spacing = 1.0", "spacing = 1e-4")), pd, 2,
       {"body.spacing", "2^31 - 1"}},
      // H5MD trajectories (cg-density, cg-body)
      {"traj.h5: NaN position in frame 2", {"traj.h5"},
       [](D d) { edit<double>(d / "traj.h5", "particles/all/position/value", [](auto& v) { v[2 * 256 * 3 + 3 * 7 + 1] = kNaN; }); }, density, 1,
       {"traj.h5: frame 2", "atom id 8", "position y", "nan"}},
      {"traj.h5: infinite box edge", {"traj.h5"}, [](D d) { edit<double>(d / "traj.h5", "particles/all/box/edges/value", [](auto& v) { v[4] = INFINITY; }); },
       density, 1, {"traj.h5: frame 0", "box length ly", "inf"}},
      {"traj.h5: zero mass", {"traj.h5"}, [](D d) { edit<double>(d / "traj.h5", "particles/all/mass", [](auto& v) { v[17] = 0; }); }, density, 1,
       {"traj.h5", "atom id 18", "mass", "positive"}},
      {"traj.h5: truncated", {"traj.h5"}, [](D d) { truncate_file(d / "traj.h5", 0.5); }, density, 1, {"traj.h5"}},
      {"traj.h5: not HDF5", {}, text("traj.h5", "step x y z\n0 1 2 3\n"), density, 1, {"traj.h5", "not an HDF5 file"}},
      {"traj.h5: no positions", {"traj.h5"}, [](D d) { remove_object(d / "traj.h5", "particles/all/position"); }, density, 1,
       {"traj.h5:/particles/all", "no position data"}},
      {"traj.h5: positions of the wrong shape", {"traj.h5"},
       [](D d) { replace<double>(d / "traj.h5", "particles/all/position/value", std::vector<double>(5 * 256 * 2), {5, 256, 2}); }, density, 1,
       {"position/value", "expected shape [frames, atoms, 3]"}},
      {"traj.h5: claims 1e11 atoms", {"traj.h5"}, [](D d) { claim(d / "traj.h5", "particles/all/position/value", {5, 100000000000ull, 3}); }, density, 1,
       {"traj.h5:/particles/all/position/value", "[5,100000000000,3]", "memory"}},
      {"traj.h5: claims 1e7 atoms, stores none", {"traj.h5"}, [](D d) { claim(d / "traj.h5", "particles/all/position/value", {5, 10000000, 3}); },
       density, 1, {"traj.h5:/particles/all/position/value", "stores 0 of their 1200000000 bytes"}},
      {"traj.h5: unknown unit style", {"traj.h5"}, [](D d) { attr(d / "traj.h5", "parameters", "units", std::string("cgs")); }, density, 1,
       {"traj.h5", "unknown unit style 'cgs'"}},
      {"traj.h5: ids not ascending (cg-body)", {"traj.h5"}, [](D d) { edit<std::int64_t>(d / "traj.h5", "particles/all/id", [](auto& v) { std::swap(v[3], v[4]); }); },
       {"cg-body", "traj.h5", "-q", "-o", "out.h5"}, 1, {"traj.h5", "ids are not ascending"}},
      // density.h5 (cg-body)
      {"density.h5: schema version 99", {"density.h5"}, [](D d) { attr(d / "density.h5", "", "schema_version", std::int64_t{99}); }, body, 1,
       {"density.h5", "schema version 99"}},
      {"density.h5: NaN covariance", {"density.h5"}, [](D d) { edit<double>(d / "density.h5", "atoms/covariance", [](auto& v) { v[9 * 40 + 4] = kNaN; }); },
       body, 1, {"density.h5:/atoms/covariance", "atom id 41", "nan"}},
      {"density.h5: no mean positions", {"density.h5"}, [](D d) { remove_object(d / "density.h5", "atoms/mean_position"); }, body, 1,
       {"density.h5:/atoms/mean_position", "missing"}},
      {"density.h5: one row short", {"density.h5"},
       [](D d) { replace<double>(d / "density.h5", "atoms/mean_position", std::vector<double>(255 * 3, 1.0), {255, 3}); }, body, 1,
       {"density.h5:/atoms", "do not match the atom count"}},
      {"density.h5: truncated", {"density.h5"}, [](D d) { truncate_file(d / "density.h5", 0.7); }, body, 1, {"density.h5"}},
      // body.h5 (cg-homogenize, cg-rescale, cg-pd)
      {"body.h5: schema version 2", {"body.h5"}, [](D d) { attr(d / "body.h5", "", "schema_version", std::int64_t{2}); }, homogenize, 1,
       {"body.h5", "schema_version 2"}},
      {"body.h5: not a body", {"density.h5"}, [](D d) { fs::rename(d / "density.h5", d / "body.h5"); }, homogenize, 1, {"body.h5", "not a body.h5 file"}},
      {"body.h5: negative volume", {"body.h5"}, [](D d) { edit<double>(d / "body.h5", "nodes/volume", [](auto& v) { v[5] = -1; }); }, homogenize, 1,
       {"body.h5", "node id", "volume", "-1"}},
      {"body.h5: NaN position", {"body.h5"}, [](D d) { edit<double>(d / "body.h5", "nodes/x", [](auto& v) { v[30] = kNaN; }); }, homogenize, 1,
       {"body.h5", "position is not finite", "nan"}},
      {"body.h5: partner out of range", {"body.h5"}, [](D d) { edit<std::int32_t>(d / "body.h5", "bonds/partners", [](auto& v) { v[100] = 9999; }); },
       homogenize, 1, {"body.h5:/bonds/partners", "partner 9999"}},
      {"body.h5: infinite horizon", {"body.h5"}, [](D d) { attr(d / "body.h5", "", "horizon", INFINITY); }, homogenize, 1,
       {"body.h5:/@horizon", "inf"}},
      {"body.h5: claims 1e11 bonds", {"body.h5"}, [](D d) { claim(d / "body.h5", "bonds/micromodulus_tensor", {100000000000ull, 3, 3}); }, homogenize, 1,
       {"micromodulus_tensor", "100000000000"}},
      {"hom.h5: grid shape and nodes differ (cg-rescale)", {"hom.h5"}, [](D d) { attr(d / "hom.h5", "", "grid_shape", std::vector<std::int64_t>{4, 4, 5}); },
       rescale, 1, {"hom.h5:/@grid_shape", "80 grid points for 64 nodes"}},
      {"body.h5: NaN micromodulus (cg-pd)", {"body.h5"},
       [pd_body](D d) { edit<double>(d / "body.h5", "bonds/micromodulus_tensor", [](auto& v) { v[77] = kNaN; }); d.write("run.toml", pd_body); }, pd, 1,
       {"body.h5", "micromodulus tensor", "nan"}},
      // checkpoints (cg-pd run.restart)
      {"checkpoint: NaN velocity", {"ck.h5"},
       [](D d) { edit<double>(d / "ck.h5", "checkpoint/v", [](auto& v) { v[10] = kNaN; }); d.write("run.toml", Inputs::pd_toml("restart = \"ck.h5\"\n")); },
       pd, 1, {"ck.h5:/checkpoint/v", "node id", "nan"}},
      {"checkpoint: truncated", {"ck.h5"},
       [](D d) { truncate_file(d / "ck.h5", 0.5); d.write("run.toml", Inputs::pd_toml("restart = \"ck.h5\"\n")); }, pd, 1, {"ck.h5"}},
      {"checkpoint: another model", {"ck.h5"},
       [](D d) { d.write("run.toml", replace_text(Inputs::pd_toml("restart = \"ck.h5\"\n"), "c = 1.0", "c = 2.0")); }, pd, 1,
       {"ck.h5:/checkpoint", "written for"}},
      {"checkpoint: schema version 1", {"ck.h5"},
       [](D d) { attr(d / "ck.h5", "checkpoint", "schema_version", std::int64_t{1}); d.write("run.toml", Inputs::pd_toml("restart = \"ck.h5\"\n")); },
       pd, 1, {"ck.h5:/checkpoint", "schema version 1"}},
      // cg-dispersion
      {"dispersion: NaN in a trajectory", {"traj.h5"},
       [](D d) { edit<double>(d / "traj.h5", "particles/all/position/value", [](auto& v) { v[3 * 256 * 3 + 5] = kNaN; });
                 d.write("disp.toml", "[source.md]\nkind = \"fluctuation\"\ntrajectory = \"traj.h5\"\n"); },
       {"cg-dispersion", "-c", "disp.toml", "-o", "out.csv", "--no-figure"}, 1, {"traj.h5: frame 3", "atom id 2", "nan"}},
      {"dispersion: unknown key", {}, text("disp.toml", "[source.x]\nkind = \"closed_form\"\nmodle = \"pmb\"\n"),
       {"cg-dispersion", "-c", "disp.toml", "-o", "out.csv", "--no-figure"}, 2, {"disp.toml:", "source.x"}},
      // cg-export (body.h5 and its [kind] keys)
      {"export: NaN micromodulus", {"body.h5"}, [](D d) { edit<double>(d / "body.h5", "bonds/micromodulus_tensor", [](auto& v) { v[77] = kNaN; }); },
       {"cg-export", "micromodulus", "body.h5", "-q", "-o", "exp"}, 1, {"body.h5", "micromodulus tensor", "not finite", "nan"}},
      {"export: --set pair.inner=nan", {"body.h5"}, nullptr, {"cg-export", "pair", "body.h5", "-q", "--set", "pair.inner=nan", "-o", "exp"}, 2,
       {"pair.inner", "finite", "nan"}},
      {"export: negative peri.horizon", {"hom.h5"}, nullptr, {"cg-export", "peri", "hom.h5", "-q", "--set", "peri.horizon=-1", "-o", "exp"}, 2,
       {"peri.horizon", ">= 0", "-1"}},
      {"export: bonds.tolerance out of range", {"hom.h5"}, nullptr,
       {"cg-export", "bonds", "hom.h5", "-q", "--set", "bonds.tolerance=1", "-o", "exp"}, 2, {"bonds.tolerance", "[0, 0.001]", "1"}},
      {"export: misspelt key", {"body.h5"}, nullptr,
       {"cg-export", "micromodulus", "body.h5", "-q", "--set", "micromodulus.tolerence=1", "-o", "exp"}, 2, {"micromodulus.tolerence", "unknown key"}},
      {"export: not HDF5", {}, text("body.h5", "hello\n"), {"cg-export", "micromodulus", "body.h5", "-q", "-o", "exp"}, 1,
       {"body.h5", "not an HDF5 file"}},
      {"export: truncated body", {"body.h5"}, [](D d) { truncate_file(d / "body.h5", 0.3); }, {"cg-export", "pair", "body.h5", "-q", "-o", "exp"}, 1,
       {"body.h5"}},
      // cg-dispersion (more)
      {"dispersion: path.a = inf", {"body.h5"}, text("disp.toml", "[path]\nlattice = \"fcc\"\na = inf\n[source.b]\nkind = \"body\"\nfile = \"body.h5\"\n"),
       {"cg-dispersion", "-c", "disp.toml", "-o", "out.csv", "--no-figure"}, 2, {"disp.toml:3", "path.a", "finite", "inf"}},
      {"dispersion: NaN micromodulus in a body source", {"body.h5"},
       [](D d) { edit<double>(d / "body.h5", "bonds/micromodulus_tensor", [](auto& v) { v[77] = kNaN; });
                 d.write("disp.toml", "[path]\nlattice = \"fcc\"\na = 1.5496\n[source.b]\nkind = \"body\"\nfile = \"body.h5\"\nclass_tolerance = 0.05\n"); },
       {"cg-dispersion", "-c", "disp.toml", "-o", "out.csv", "--no-figure"}, 1, {"body.h5", "micromodulus tensor", "nan"}},
  };
  (void)homogenize;
  return c;
}

}  // namespace

// One process runs the whole corpus (its inputs are made once): ~60 tool runs, each failing fast.
TEST(BadInput, EveryCaseOneLineExitStatusNoOutputBoundedTimeAndMemory) {
  const auto cases = corpus();
  double slowest = 0, fattest = 0;
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    t::TempDir d;
    for (const auto& f : c.copy) fs::copy_file(inputs() / f, d / f);
    if (c.make) c.make(d);
    auto before = t::list_dir(d.path());
    auto argv = c.argv;
    argv[0] = t::tool(argv[0]).string();
    const auto r = t::run_measured(argv, d.path(), 20);
    EXPECT_FALSE(r.timed_out) << "still running after 20 s";
    EXPECT_EQ(r.status, c.status) << r.err;
    EXPECT_EQ(t::count_lines(r.err), 1) << r.err;
    for (const auto& n : c.needles) EXPECT_NE(r.err.find(n), std::string::npos) << "'" << n << "' not in: " << r.err;
    auto after = t::list_dir(d.path());
    std::sort(after.begin(), after.end());
    std::sort(before.begin(), before.end());
    EXPECT_EQ(after, before) << "a failed run left files behind";
    EXPECT_LT(r.max_rss_mb, 300.0) << "peak memory " << r.max_rss_mb << " MB";
    slowest = std::max(slowest, r.seconds);
    fattest = std::max(fattest, r.max_rss_mb);
  }
  RecordProperty("cases", std::to_string(cases.size()));
  RecordProperty("slowest_seconds", std::to_string(slowest));
  RecordProperty("largest_rss_mb", std::to_string(fattest));
}

TEST(BadInputCorpus, HasAtLeastFortyCasesOverEveryTool) {
  std::set<std::string> tools;
  for (const auto& c : corpus())
    tools.insert(c.argv[0] + (c.argv.size() > 1 && c.argv[1] == "import" ? " import" : ""));
  EXPECT_GE(corpus().size(), 40u);
  for (const char* tool : {"cg-md", "cg-md import", "cg-density", "cg-body", "cg-homogenize", "cg-rescale", "cg-pd",
                           "cg-dispersion", "cg-export"})
    EXPECT_TRUE(tools.count(tool)) << tool << " has no case";
}
