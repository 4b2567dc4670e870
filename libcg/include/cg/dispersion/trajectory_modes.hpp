#pragma once
// Phonons of a finite-temperature trajectory (cg-md traj.h5 or cg-pd pd.h5, H5MD).
//   Lattice sites: the mean positions (unwrapped, centre-of-mass drift removed) are mapped to a
//   crystal by find_lattice (lattice.hpp): no map file. Displacements u_i(t) = x_i(t) - <x_i>.
//   Mass-weighted normal coordinates at a wave vector q commensurate with the box:
//     w_{b alpha}(q,t) = Nc^-1/2 sum_R sqrt(m_b) u_{Rb alpha}(t) e^{-i q.(R + tau_b)}   [M^1/2 L]
//   (one 3D FFT of the cell grid per site and component per frame, FFTW; lattice.hpp's Smith
//   grid), and the same for velocities, dw/dt [M^1/2 L/T].
//   Harmonic equilibrium gives <w w^H> = k_B T D~(q)^-1 and <w' w'^H> = (k_B T/mvv2e) I, so
//     fix_phonon (LAMMPS fix phonon):  Phi~(q) = k_B T G^-1(q), G = <w w^H>,  omega^2 = eig x ftm2v
//       (T from the kinetic energy of the frames, sum m v^2 mvv2e / (d N - d));
//     modal: the generalized problem <w' w'^H> e = omega^2 <w w^H> e (velocities needed): the
//       per-mode kinetic energy replaces k_B T, so a mode's frequency does not depend on how much
//       energy it happens to carry (converges in a few oscillation periods instead of many
//       thermostat times).
//   Error bars: jackknife over `blocks` contiguous blocks of frames.
//   Spectral energy density (SED) per branch: the mode velocity Q'_s(t) = e_s^H w'(q,t), e_s the
//   normalized modal eigenvectors (the normal modes in the harmonic limit; they keep modes of
//   different frequency apart even when G alone is noisy); |FFT_t|^2 with a Hann window,
//   averaged over `segments` (Welch), folded
//   onto omega >= 0; a Lorentzian A (G/2)^2 / ((omega - omega_0)^2 + (G/2)^2) + B is fitted
//   (Levenberg-Marquardt) around the highest peak: frequency omega_0 and linewidth (FWHM) G [1/T].
//   Sampling: omega must stay below the Nyquist frequency pi / (sample interval).
//   The q = 0 point (and reciprocal lattice vectors) is skipped: its acoustic modes carry no
//   fluctuation (the centre of mass is fixed).
// Cost: two passes over the frames, O(N log N) per frame; memory O(N) plus, for the SED, the
// mode velocities: points x (n d) x frames complex numbers.
#include <complex>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "cg/dispersion/dynamics.hpp"
#include "cg/dispersion/lattice.hpp"
#include "cg/dispersion/path.hpp"

namespace cg::dispersion {

struct TrajectoryOptions {
  std::size_t first = 0;   // first frame used
  std::size_t stride = 1;  // every stride-th frame
  std::size_t count = 0;   // frames used (0: all from first)
  double tolerance = 0;    // lattice position tolerance [L] (0: default_tolerance)
  // Where the lattice is found: "mean" (the frames' mean positions) or "first_frame" (the file's
  // first frame: a cg-pd run starting from its body's reference positions, whose nodes may wander
  // far with the long waves of a 1D body at a temperature). Displacements are from the means.
  std::string sites = "mean";
  int blocks = 8;          // jackknife blocks
  bool velocities = true;  // read velocities (modal estimator, SED, temperature)
  std::string where = "trajectory";
};

// What one pass over the frames accumulates.
struct TrajectoryModes {
  std::string units = "lj";
  LatticeMap map;
  std::vector<KPoint> points;  // analysed path points
  std::size_t frames = 0;
  double sample_dt = 0;                   // time between the frames used [T]
  double kT = 0;                          // from the kinetic energy [E] (0 without velocities)
  std::vector<std::size_t> block_frames;  // frames per block
  // per block, per point: sums of w w^H and w' w'^H over the block's frames
  std::vector<std::vector<Eigen::MatrixXcd>> G, K;
  // SED: per point, frames x (n d) mode-space velocities (row-major), empty unless requested
  std::vector<std::vector<std::complex<double>>> wdot;
  std::vector<std::string> notes;
};

TrajectoryModes trajectory_modes(const std::string& path_h5, const BrillouinPath& path, const TrajectoryOptions& opt,
                                 bool keep_velocity_series);

// estimator: "modal" or "fix_phonon".
Curve fluctuation_curve(const TrajectoryModes& m, const std::string& estimator);

struct SedOptions {
  int segments = 4;  // Welch segments (non-overlapping)
  int padding = 4;   // zero-padding factor of each segment's FFT
};
Curve sed_curve(const TrajectoryModes& m, const SedOptions& opt);

// Least-squares Lorentzian A (G/2)^2/((x - x0)^2 + (G/2)^2) + B to (x, y) [p = A, x0, G, B],
// starting from p; returns false when the fit does not converge. sigma_x0: standard error.
bool fit_lorentzian(const std::vector<double>& x, const std::vector<double>& y, Eigen::Vector4d& p,
                    double* sigma_x0 = nullptr);

}  // namespace cg::dispersion
