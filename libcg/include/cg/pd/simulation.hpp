#pragma once
// The PD dynamics engine: velocity Verlet for nodes of mass m_i = rho_i V_i,
//   v += dt/2 a;  x += dt v;  a = f/rho (+ thermostat);  v += dt/2 a,
// with f the force density (bonds + contact + indenter + walls + body force, force/length^3).
// Ensembles: NVE; Langevin (as LAMMPS fix langevin: force -m v/tau + R, R Gaussian of variance
//   2 m k_B T/(tau dt) per component, drawn from a counter-based generator keyed on
//   (seed, step, node id, component): reproducible and independent of the thread count);
// NPH: isotropic Andersen-type barostat on a periodic body, box strain rate eps' with
//   W eps'' = 3 Vol (P - P_target), P = (sum m v^2 + virial)/(3 Vol), positions and velocities
//   rescaled affinely with the box.
// A d-dimensional body (Body::dimension) moves in its first d coordinates: d degrees of freedom
// per node, volumes and stresses in L^d, NPH scales the first d box edges.
// Temperature: sum m v^2 / (dof k_B), dof = d (free nodes). Stable step (Silling & Askari 2005):
//   dt_c = min_i sqrt(2 rho_i / sum_j C_ij V_j beta_ij), C = c / |xi|.
// Indenter (LAMMPS fix indent sphere): force density K (R - r)^2 outward for r < R, centre moving
//   with constant velocity; planar walls likewise K d^2 along the wall normal.
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "cg/core/units.hpp"
#include "cg/pd/bonds.hpp"
#include "cg/pd/contact.hpp"
#include "cg/pd/model.hpp"

namespace cg::pd {

struct Indenter {
  bool enabled = false;
  std::array<double, 3> center{};    // at step 0 (length)
  std::array<double, 3> velocity{};  // (length/time)
  double radius = 0;                 // (length)
  double k = 0;                      // force density / length^2
};

struct Wall {
  int axis = 0;         // 0,1,2
  double position = 0;  // plane x_axis = position
  int side = 1;         // +1: nodes are kept at x_axis >= position; -1: at <= position
  double k = 0;         // force density / length^2
};

// A node group with a prescribed motion or load (selected by a box of reference positions x0).
//   fixed:        x = x0, v = 0;
//   velocity:     v = value (length/time) at every step, x integrated from it;
//   displacement: x(t) = x0 + value r(t), v = value r'(t), with the ramp r(t) = min(t/ramp, 1)
//                 (ramp = 0: the displacement is applied at t = 0 and held; value in length);
//   body_force:   force density value (force/length^3) added to the free motion.
// A node in several kinematic groups follows the last one listed. Each group's reaction, the
// sum over its nodes of f_i V_i (force: bonds, contact, indenter, walls, body force), is
// reported in ThermoRow::group_force.
struct BoundaryCondition {
  enum class Kind { fixed, velocity, displacement, body_force } kind = Kind::fixed;
  std::array<double, 3> lo{}, hi{};  // region of x0
  std::array<double, 3> value{};     // velocity, displacement or body force density (see above)
  double ramp = 0;                   // displacement: ramp time (time), 0 = applied at once
  std::string name;
};

struct Options {
  double dt = 0;
  std::string ensemble = "nve";  // nve | langevin | nph | npt (= nph + langevin)
  double temperature = 0;        // Langevin target (temperature units)
  double tau = 0;                // Langevin damping time (time)
  std::uint64_t seed = 1;
  double pressure = 0;     // NPH target (pressure units)
  double piston_mass = 0;  // NPH: W (mass / length^4 ... chosen so that W eps'' is energy)
  bool contact = true;
  double contact_skin = 0;  // default 0.5 lc
  Indenter indenter;
  std::vector<Wall> walls;
  std::vector<BoundaryCondition> boundaries;
  int extra_dof = 0;  // subtracted from 3 N_free in the temperature
  bool barostat() const { return ensemble == "nph" || ensemble == "npt"; }
  bool langevin() const { return ensemble == "langevin" || ensemble == "npt"; }
};

struct ThermoRow {
  std::int64_t step = 0;
  double time = 0;
  double kinetic = 0, potential = 0, total = 0, temperature = 0;
  double pressure = 0;
  std::array<double, 6> stress{};          // tension positive (xx yy zz xy xz yz), pressure units
  std::size_t broken_bonds = 0;            // undirected
  double indenter_energy = 0;              // sum V k (R - r)^3 / 3 (LAMMPS fix indent's scalar)
  std::array<double, 3> indenter_force{};  // force on the indenter, -sum V f_indent (f_ID[1..3]) [force]
  double damage_sum = 0;                   // sum over nodes of the damage (LAMMPS compute damage/atom)
  double lammps_ke = 0;                    // sum 1/2 rho v^2 (what LAMMPS PERI reports as ke)
  double volume = 0;
  // Barostat (nph, npt): piston kinetic energy 1/2 W eps'^2 plus P0 Vol / nktv2p [energy]. Under
  // NPH, total + barostat_energy is conserved (the enthalpy of the extended system); 0 otherwise.
  double barostat_energy = 0;
  std::vector<std::array<double, 3>> group_force;  // per Options::boundaries entry (force)
};

class Simulation {
 public:
  Simulation(Body body, std::unique_ptr<Model> model, Options opt, Bonds bonds = {});
  // Evaluates forces at the initial state (breaks bonds as LAMMPS' setup does). energy: the
  // pass also sums the energies and the virial, for a thermo() right after it (LAMMPS' eflag on
  // the setup of a run). The kernels' energy variants may sum the forces in another order (last
  // bits): cg-pd always asks for them here, and a step never does, so a trajectory does not
  // depend on how often thermo rows are written.
  void setup(bool energy = false);
  void step();
  void run(std::int64_t steps);
  // Thermo at the current state; does not change the state. Its energies, virial and stress are
  // those of the last force pass when that pass summed them at the current positions and bonds
  // (setup(true), an NPH step: the bonds that pass broke included, as LAMMPS tallies a bond
  // before its break test); otherwise one more force pass computes them, without breaking bonds.
  ThermoRow thermo();

  const Body& body() const { return body_; }
  const Bonds& bonds() const { return bonds_; }
  Bonds& bonds() {
    energy_valid_ = false;  // the caller may break bonds
    broken_known_ = kUnknown;
    return bonds_;
  }
  Model& model() {
    energy_valid_ = false;  // or change the model
    return *model_;
  }
  const Model& model() const { return *model_; }
  const Options& options() const { return opt_; }
  std::size_t size() const { return body_.nodes(); }
  std::int64_t step_count() const { return step_; }
  double time() const { return static_cast<double>(step_) * opt_.dt; }
  std::vector<double>& x() {
    energy_valid_ = false;  // the caller may move nodes
    return x_;
  }
  std::vector<double>& v() { return v_; }
  const std::vector<double>& x() const { return x_; }
  const std::vector<double>& v() const { return v_; }
  const std::vector<double>& force_density() const { return f_; }
  const std::vector<double>& acceleration() const { return a_; }
  const Box& box() const { return box_; }
  const UnitSystem& units() const { return *u_; }
  std::vector<double> damage() const { return pd::damage(bonds_, body_, broken_bonds()); }
  // Broken bonds (each pair once), counted once per state: a thermo row and a frame of the same
  // step share one pass over the bonds (it reads all of r0: 105 MB on the periodic 60^3 block).
  std::size_t broken_bonds() const;
  double stable_dt() const;
  // The model's bond forces at the current positions as pairwise forces (cg/pd/stress.hpp).
  PairForces pair_forces() const;
  // Node form of the PD stress nu_I (9 per node, row-major, pressure units: E/L^d x nktv2p).
  std::vector<double> node_stress() const;
  // 0 free, 1 fixed, 2 prescribed velocity, 3 prescribed displacement (per node).
  const std::vector<std::uint8_t>& node_groups() const { return group_; }
  // Recomputes f (force density) without advancing (no bond breaking), for tests.
  void compute_forces_only();
  // Changes the time step (before the run: cg-pd's default step comes from stable_dt()); a
  // Langevin run without a damping time gets tau = 100 dt.
  void set_time_step(double dt);
  // Affine stretch of the box and the positions about the box origin, x_d -> lo_d + s_d (x_d - lo_d)
  // along each axis (as NPH does isotropically); velocities unchanged. For static loading.
  void stretch_box(const std::array<double, 3>& s);
  const ContactList& contacts() const { return contacts_; }
  // Pairs in short-range contact at the last force evaluation (bonded and not).
  std::size_t contact_pairs() const { return contact_pairs_; }
  // Bytes held per node by the engine's state arrays (body + dynamics + contact list).
  std::size_t node_bytes() const;

  // Checkpoint: full state (x, v, a, s0, broken, step, box, barostat) in an HDF5 file.
  void write_checkpoint(const std::filesystem::path& path) const;
  void read_checkpoint(const std::filesystem::path& path);

 private:
  // f = external + contact + bonds, a = f ftm2v / rho, s0 update. external_set: f already
  // holds the external forces (the fused drift loop of step()).
  void forces(bool energy, bool allow_break, bool external_set = false);
  // energy_, virial_ and the external energies of the current state: unless energy_valid_, one
  // energy-mode pass without bond breaking that leaves f and a as they were (thermo, NPH).
  void ensure_energies();
  // f = external force density (indenter, walls, body force) at time t; with energy, also the
  // indenter and wall energies.
  void set_external(bool energy, double t);
  // The external force density at time t (indenter, walls, body force), node by node:
  // apply(i) sets f_i (a copy of the parameters, so that thread loops read no shared object).
  struct External {
    const double* x = nullptr;
    double* f = nullptr;
    const double* body_force = nullptr;
    bool indenter = false;
    double c[3] = {0, 0, 0}, radius = 0, r2 = 0, k = 0;
    const std::vector<Wall>* walls = nullptr;
    void apply(std::size_t i) const {
      double fx = 0, fy = 0, fz = 0;
      if (body_force != nullptr) {
        fx = body_force[3 * i];
        fy = body_force[3 * i + 1];
        fz = body_force[3 * i + 2];
      }
      if (indenter) {
        const double dx = x[3 * i] - c[0], dy = x[3 * i + 1] - c[1], dz = x[3 * i + 2] - c[2];
        const double rsq = dx * dx + dy * dy + dz * dz;
        if (rsq < r2) {
          const double r = std::sqrt(rsq);
          const double dr = r - radius;
          if (dr < 0.0) {
            const double fmag = k * dr * dr;
            fx += dx * fmag / r;
            fy += dy * fmag / r;
            fz += dz * fmag / r;
          }
        }
      }
      if (walls != nullptr)
        for (const auto& w : *walls) {
          const auto ax = static_cast<std::size_t>(w.axis);
          const double d = (x[3 * i + ax] - w.position) * w.side;  // >= 0 on the allowed side
          if (d < 0) (ax == 0 ? fx : ax == 1 ? fy : fz) += w.side * w.k * d * d;
        }
      f[3 * i] = fx;
      f[3 * i + 1] = fy;
      f[3 * i + 2] = fz;
    }
  };
  External external(double t);
  void thermostat();
  void barostat_kick(double h);  // half kick of the barostat's strain rate (nph, npt)
  // The body's measure [L^d]: the periodic box's (along all dim_ axes), else the sum of volumes.
  double measure() const;
  // Steps of the constructor and of step(), in order.
  void init_bonds();
  void init_state();
  void init_boundaries();
  void setup_model();
  void step_fixed_box();
  void step_barostat();
  void final_kick(double h);
  void apply_velocity_bcs();
  void apply_displacement_bcs(double t);
  void displace_node(std::size_t i, double t);  // prescribed displacement of node i at time t

  Body body_;
  std::unique_ptr<Model> model_;
  Options opt_;
  Bonds bonds_;
  const UnitSystem* u_;
  Box box_;
  Periodicity per_;
  std::vector<double> x_, v_, f_, a_, s0_, s0_new_, energy_;
  std::vector<double> accel_scale_;      // ftm2v / rho per node
  double s0_min_ = 0;                    // min of s0_ (breaking fast path of the bond loops)
  bool contact_stale_ = true;            // set by the fused drift loop of step()
  bool has_displacement_ = false;        // some node has a prescribed displacement (group 3)
  std::vector<double> f_save_, a_save_;  // thermo(): f and a around its energy evaluation
  std::vector<std::uint8_t> group_;      // 0 free, 1 fixed, 2 prescribed velocity, 3 prescribed displacement
  std::vector<std::array<double, 3>> group_velocity_;
  std::vector<std::int32_t> group_bc_;                // node -> index of its kinematic boundary (or -1)
  std::vector<std::vector<std::uint32_t>> bc_nodes_;  // boundary -> its nodes
  std::vector<double> body_force_;                    // 3N or empty
  std::vector<std::uint8_t> keep_bonds_;
  ContactList contacts_;
  ContactParams cparams_;
  std::size_t contact_pairs_ = 0;
  double min_unbonded_r0_ = 0;  // lower bound of |xi| over the pairs not bonded (0: unknown)
  std::int64_t step_ = 0;
  double indenter_energy_ = 0, wall_energy_ = 0;
  std::array<double, 3> indenter_force_{};  // on the indenter (thermo)
  double virial_[6] = {0, 0, 0, 0, 0, 0};
  double eps_rate_ = 0;  // NPH box strain rate
  // energy_, virial_ and the indenter and wall energies are those of the current positions and
  // bonds (set by an energy-mode force pass; cleared by a pass without energies and by whatever
  // moves nodes or changes bonds or the model).
  bool energy_valid_ = false;
  static constexpr std::size_t kUnknown = ~std::size_t{0};
  mutable std::size_t broken_known_ = kUnknown;  // broken_bonds() of the current bonds, or kUnknown
  int dim_ = 3;                                  // the body's dimension: nodes move in their first dim_ coordinates
  bool setup_done_ = false;
  bool uniform_volume_ = false;
};

}  // namespace cg::pd
