#pragma once
// Peridynamic bonds: every pair of nodes with reference distance |xi| = |x0_j - x0_i| <= delta
// (horizon, length) as LAMMPS fix PERI_NEIGH builds them, each bond stored ONCE: CSR rows by the
// lower node index i, holding the partners j > i in ascending order (structure of arrays).
// The bond loops evaluate a bond once and apply its force to both ends (thread scheme in
// libcg/src/pd/kernels.hpp: no data races, bitwise reproducible for a fixed thread count). A bond
// breaks for both ends at once (LAMMPS' criterion s > min(s0_i, s0_j) is symmetric), so one flag
// per bond.
// Memory: per bond partner j (int32, 4 B) + r0 = |xi| (double, 8 B, length; its sign bit is the
// broken flag, so the vectorized loops read no byte array) = 12 B per bond = 6 B per directed bond
// (LAMMPS' i->j and j->i), plus 8 B per node of row offsets. Lattice bodies (build_bonds: at most
// kMaxLengths distinct |xi|) store a 1-byte code per bond instead of r0 (Bonds::code): 5 B per
// bond, as long as the model's bond loop reads codes (PMB on AVX-512; the others decode them).
// Models add their own per-bond data (Model::bytes()). Bonds taken from a body.h5 keep, until the
// model's setup, the two body entries each stored bond came from (`origin`, 16 B per bond). The
// bond loops add a window of 32 B per node per thread (force and stretch minimum of the nodes the
// thread's rows reach, kernels.hpp), 8 B more with energies.
// Partial volume (LAMMPS): V_j is scaled by beta(r0) = 1 for r0 < delta - lc/2 and falls
// linearly to 1/2 at r0 = delta: beta = 1 - (r0 - delta + lc/2)/lc for |r0 - delta| <= lc/2.
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "cg/core/geometry.hpp"
#include "cg/core/peri.hpp"
#include "cg/pd/body.hpp"

namespace cg::pd {

// Loops over fewer nodes than this run on one thread (OpenMP start-up and barriers cost more
// than they save on small bodies, and much more on a loaded machine). Above it, the per-node
// loops (integrator updates, skin test, indenter, a = f/rho) run on the same threads with the
// same static partition as the bond kernels' window reduction, so each thread updates the nodes
// whose forces it has just summed: on one thread those loops cost the projectile benchmark twice
// as much on two cores (the other core's cache lines move over), more than the fork and join.
inline constexpr std::size_t kOmpMinNodes = 2048;

struct Bonds {
  std::vector<std::int64_t> offsets;  // N+1: bonds of node i (partners j > i) are offsets[i] .. offsets[i+1]-1
  std::vector<std::int32_t> partner;  // nb, j > i, ascending within a row (repeated for a pair with several bonds)
  std::vector<double> r0;             // nb: +|xi| (length) for an intact bond, -|xi| for a broken one; or empty:
  // Coded lengths (build_bonds on a body with at most kMaxLengths distinct bond lengths, as on a
  // lattice): r0 is empty, lengths holds the distinct |xi| ascending and code[k] the index of bond
  // k's |xi| in it, | kBrokenCode once broken. 1 B per bond instead of 8; the exact same lengths.
  // The bond loops that take no codes call decode_lengths() first (r0 from the codes).
  static constexpr std::size_t kMaxLengths = 16;
  static constexpr std::uint8_t kBrokenCode = 0x80;
  std::vector<std::uint8_t> code;  // nb, or empty (r0 holds the lengths)
  std::vector<double> lengths;     // at most kMaxLengths, ascending; empty with r0
  // Bonds from a body (bonds_from_body): [2b] = the body's bond entry i -> j of stored bond b,
  // [2b+1] = its entry j -> i (indices into Body::partner, zeta, f0, C; -1: the body has no such
  // entry). Empty otherwise.
  std::vector<std::int64_t> origin;
  // Periodic bodies (set_images): each bond's image of its partner, fixed at the reference
  // positions (positions are never wrapped): image[k] = (n_x + 1) | (n_y + 1) << 2 | (n_z + 1) << 4
  // with n = round((x0_i - x0_j) / L) on periodic axes (0 on the others), so the bond vector is
  // x_i - x_j - n L at any time and box length: the bond loops' shifted form, no rounding per
  // bond. row_shifted[i] = 1 when row i has a bond with n != 0 (the other rows run the
  // non-periodic loop). 1 B per bond + 1 B per node. Empty: the minimum image per bond.
  std::vector<std::uint8_t> image, row_shifted;
  std::size_t nodes() const { return offsets.empty() ? 0 : offsets.size() - 1; }
  std::size_t size() const { return partner.size(); }          // bonds (each pair once)
  std::size_t directed() const { return 2 * partner.size(); }  // LAMMPS' count (i->j and j->i)
  bool coded() const { return !lengths.empty(); }
  // The r0 a code stands for: +|xi| intact, -|xi| broken (what decode_lengths writes).
  static double signed_length(std::uint8_t c, const double* lengths) {
    const double len = lengths[c & (kBrokenCode - 1)];
    return (c & kBrokenCode) != 0 ? -len : len;
  }
  double length(std::size_t k) const {  // |xi| (length)
    return coded() ? lengths[code[k] & (kBrokenCode - 1)] : std::fabs(r0[k]);
  }
  bool is_broken(std::size_t k) const { return coded() ? (code[k] & kBrokenCode) != 0 : std::signbit(r0[k]); }
  void set_broken(std::size_t k) {
    if (coded())
      code[k] |= kBrokenCode;
    else
      r0[k] = -std::fabs(r0[k]);
  }
  void decode_lengths();  // coded: r0 from the codes (the same values and broken flags), codes dropped
  std::vector<std::uint8_t> broken_flags() const;                 // nb, 1 = broken
  void set_broken_flags(const std::vector<std::uint8_t>& flags);  // nb values (throws cg::Error otherwise)
  std::size_t broken_count() const;                               // broken bonds (each pair once)
  std::size_t bytes() const;
};

// The same bonds as directed rows (i->j and j->i, partners ascending in each row), with the
// index of the stored bond of each entry: for tests, export and diagnostics (not the hot loops).
struct DirectedRows {
  std::vector<std::int64_t> offsets;  // N+1
  std::vector<std::int32_t> partner;  // 2 nb
  std::vector<std::int64_t> bond;     // 2 nb, index into Bonds
};
DirectedRows directed_rows(const Bonds& bonds);

using peri::partial_volume_scale;  // LAMMPS' partial-volume factor (cg/core/peri.hpp)

// std::round(t) (halves away from zero) for |t| < 2^31 without a libm call, so loops calling it
// vectorize on every x86-64 (truncation through int32, then the exact remainder t - trunc(t)).
inline double round_small(double t) {
  const double r = static_cast<double>(static_cast<std::int32_t>(t));
  const double f = t - r;  // exact
  return r + (f >= 0.5 ? 1.0 : 0.0) - (f <= -0.5 ? 1.0 : 0.0);
}

// Minimum-image helper for bodies periodic along some axes (box lengths fixed or scaled):
// d -= L round(d / L) on the periodic axes (|d| < 2^31 L).
struct Periodicity {
  bool any = false;
  bool p[3] = {false, false, false};
  double len[3] = {0, 0, 0};
  void apply(double& dx, double& dy, double& dz) const {
    if (p[0]) dx -= len[0] * round_small(dx / len[0]);
    if (p[1]) dy -= len[1] * round_small(dy / len[1]);
    if (p[2]) dz -= len[2] * round_small(dz / len[2]);
  }
  // Component k of a current bond vector d taken at the periodic image nearest to the bond's
  // reference vector component ref (any bond length; the image-aware models' form).
  double nearest_to(std::size_t k, double d, double ref) const {
    return p[k] ? d - len[k] * std::nearbyint((d - ref) / len[k]) : d;
  }
};
Periodicity periodicity(const Box& box);

// The image code of a bond i -> j (Bonds::image) from the reference vector x0_i - x0_j, or -1
// when an |n| exceeds 1 (positions farther than a box length apart).
int image_code(double dx, double dy, double dz, const Periodicity& per);
// The packed code of n = (nx, ny, nz), each in {-1, 0, 1} (2 bits per axis, n + 1), and the n of
// axis d in a code.
inline constexpr int image_pack(int nx, int ny, int nz) { return (nx + 1) | (ny + 1) << 2 | (nz + 1) << 4; }
inline constexpr int image_n(int code, int d) { return ((code >> (2 * d)) & 3) - 1; }
inline constexpr std::uint8_t kNoShift = image_pack(0, 0, 0);
// Fills bonds.image and bonds.row_shifted from the reference positions x0 (3 per node) on a
// periodic body; clears them (minimum image per bond) when the body is not periodic or some bond
// has no code. The shifted form equals the minimum image while every bond's current vector stays
// within half a box length of its reference image (any bond shorter than half the box).
// Returns whether the images are set. Images already set for every bond (build_bonds writes them
// during its search, from the same reference positions) are kept as they are.
bool set_images(Bonds& bonds, const double* x0, const Periodicity& per);
// Process-wide switch (tests): false makes set_images clear the images (minimum image per bond).
void use_bond_images(bool on);

// Builds the bond list with a cell list over x0; on a periodic body (and use_bond_images on) also
// Bonds::image and row_shifted, as set_images would. Throws cg::Error when delta is below the
// nearest-node distance (no bonds) or a periodic box is shorter than 2 delta.
Bonds build_bonds(const Body& b, double delta);
// Uses the body's own CSR bonds (directed entries, body.h5 /bonds), r0 = |xi| of the body. The
// entry i -> j with vector xi and its mirror j -> i with vector -xi (within 1e-9 |xi|) form one
// stored bond; an entry without a mirror (the body's bond lists need not be symmetric: each entry
// is a term of U = 1/2 sum_I V_I sum_J V_J w_IJ) is a stored bond of its own (origin -1 for the
// missing direction). A pair may carry several bonds (periodic images in a small cell). Entries of
// a node to its own periodic image (i -> i, xi != 0) exert no force at a fixed box and are
// skipped (`self_image` counts those entries).
Bonds bonds_from_body(const Body& b, std::size_t* self_image = nullptr);

// Pre-crack: breaks every bond whose reference segment x0_i -> x0_j crosses the planar
// rectangle {p0 + a u + b w : 0 <= a, b <= 1} (u, w edge vectors). Returns bonds cut.
std::size_t precrack(Bonds& bonds, const Body& b, const double p0[3], const double u[3], const double w[3]);

// Damage per node (LAMMPS compute damage/atom): 1 - sum_unbroken V_j / sum_all V_j.
std::vector<double> damage(const Bonds& bonds, const Body& b);
// The same, given bonds.broken_count().
std::vector<double> damage(const Bonds& bonds, const Body& b, std::size_t broken);

}  // namespace cg::pd
