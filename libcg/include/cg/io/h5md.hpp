#pragma once
// H5MD 1.1 trajectories (the format of traj.h5 and pd.h5).
// Layout written:
//   /h5md                       version = [1,1]; author, creator groups
//   /particles/<group>/box      dimension = 3, boundary = [periodic|none]x3
//        edges/{step,time,value[n,3,3]}   rows are the box vectors a, b, c (length unit)
//        offset/{step,time,value[n,3]}    box origin (lo)
//   /particles/<group>/position/{step,time,value[n,N,3]}   wrapped into the box
//   /particles/<group>/image/{step,time,value[n,N,3]}      int32 image flags
//   /particles/<group>/velocity/{step,time,value[n,N,3]}   (optional)
//   /particles/<group>/force/{step,time,value[n,N,3]}      (optional; per-atom forces [E/L])
//   /particles/<group>/{id[N] int64, species[N] int32, mass[N]}   time-independent
//   /particles/<group>/<extra>/{step,time,value[n,N,...]} per-particle extras (e.g. damage)
//   /observables/<name>/{step,time,value[n,...]}  temperature, potential_energy, kinetic_energy,
//        total_energy, pressure, pressure_tensor[n,3,3], plus any extra scalar series
//   /parameters                 units, timestep, dimension, lammps_version; spec, potential
//   /provenance                 see provenance.hpp
// Every dimensioned `value` carries a `unit` attribute except in lj units.
// Frames stream: each append() extends the datasets by one frame.
// The reader also accepts LAMMPS' own `dump h5md` files (H5MD 1.0: box edges as a 3-vector,
// time-dependent species, no ids or masses, no units).
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cg/io/hdf5.hpp"
#include "cg/io/provenance.hpp"
#include "cg/io/trajectory.hpp"

namespace cg::io {

struct H5mdOptions {
  std::string group = "all";
  std::string creator = "cg";
  bool velocities = true;
  bool forces = false;  // write /particles/<group>/force (every frame must carry f)
  bool images = true;
  bool thermo = true;
  std::vector<std::string> extra_observables;                 // scalar series appended per frame
  std::map<std::string, std::pair<int, Dim>> extra_particle;  // name -> (components, dim)
};

class H5mdWriter {
 public:
  // Writes to `path` directly; callers wrap it with AtomicOutput for the final name.
  H5mdWriter(const std::filesystem::path& path, const TrajectoryMeta& meta, H5mdOptions opt);
  ~H5mdWriter();
  H5mdWriter(const H5mdWriter&) = delete;
  H5mdWriter& operator=(const H5mdWriter&) = delete;

  void append(const Frame& f, const std::map<std::string, double>& extra_obs = {},
              const std::map<std::string, std::vector<double>>& extra_particle = {});
  // Writes provenance and closes the file.
  void finish(const Provenance& p);
  std::size_t frames() const;
  const h5::Group& root() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class H5mdReader {
 public:
  explicit H5mdReader(const std::filesystem::path& path, const std::string& group = "");
  ~H5mdReader();
  H5mdReader(H5mdReader&&) noexcept;

  const TrajectoryMeta& meta() const;
  std::size_t frames() const;
  Frame frame(std::size_t i) const;
  // Frame i into f, reusing its buffers (no allocation when streaming frames of one trajectory).
  void frame_into(std::size_t i, Frame& f) const;
  // Frames [first, first + count) into out (resized; buffers reused), each dataset read once
  // for the whole range (the per-dataset cost of HDF5 dominates frame by frame for small systems).
  void frames_into(std::size_t first, std::size_t count, std::vector<Frame>& out) const;
  // Skip datasets a caller does not use in frame(): velocities, thermo observables, image flags
  // (default: read; a skipped part comes back empty in the Frame).
  void set_read_parts(bool velocities, bool thermo, bool images = true);
  bool has_velocity() const;
  bool has_force() const;  // frames then carry Frame::f
  bool has_image() const;
  bool has_thermo() const;
  bool is_lammps_dump() const;  // written by LAMMPS' dump h5md
  std::string group() const;
  const std::string& path() const;
  std::vector<double> observable(const std::string& name) const;  // flattened values
  const h5::Group& root() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cg::io
