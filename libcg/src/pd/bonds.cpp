#include "cg/pd/bonds.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstring>

#include <omp.h>

#include <Eigen/Dense>

#if defined(__x86_64__)
// GCC 12's AVX-512 intrinsics build their "undefined" operand from a self-initialised variable
// (GCC bug 105593, fixed in GCC 13): -W(maybe-)uninitialized would report each inlined use.
#if !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
#include <immintrin.h>
#if !defined(__clang__)
#pragma GCC diagnostic pop
#endif
#endif

#include "cell_bins.hpp"
#include "cg/core/error.hpp"
#include "cg/core/memory.hpp"
#include "cg/pd/model.hpp"
#include "memory.hpp"
#include "node_sums.hpp"

namespace cg::pd {

std::size_t Bonds::broken_count() const {
  std::size_t n = 0;
  const auto m = static_cast<std::int64_t>(size());
  if (coded()) {
    const std::uint8_t* c = code.data();
#pragma omp parallel for schedule(static) reduction(+ : n) if (m >= (std::int64_t{1} << 20))
    for (std::int64_t k = 0; k < m; ++k) n += c[k] >> 7;
    return n;
  }
  const double* r = r0.data();
#pragma omp parallel for schedule(static) reduction(+ : n) if (m >= (std::int64_t{1} << 20))
  for (std::int64_t k = 0; k < m; ++k) n += std::signbit(r[k]) ? 1 : 0;
  return n;
}

std::vector<std::uint8_t> Bonds::broken_flags() const {
  std::vector<std::uint8_t> f(size());
  for (std::size_t k = 0; k < size(); ++k) f[k] = is_broken(k) ? 1 : 0;
  return f;
}

void Bonds::set_broken_flags(const std::vector<std::uint8_t>& flags) {
  if (flags.size() != size())
    throw Error("broken flags: " + std::to_string(flags.size()) + " values for " + std::to_string(size()) + " bonds");
  for (std::size_t k = 0; k < size(); ++k) {
    if (coded())
      code[k] = static_cast<std::uint8_t>((code[k] & (kBrokenCode - 1)) | (flags[k] ? kBrokenCode : 0));
    else
      r0[k] = flags[k] ? -std::fabs(r0[k]) : std::fabs(r0[k]);
  }
}

void Bonds::decode_lengths() {
  if (!coded()) return;
  std::vector<double> r;
  resize_populated(r, size());  // mapped in parallel, written once below
  const auto m = static_cast<std::int64_t>(size());
#pragma omp parallel for schedule(static) if (m >= (std::int64_t{1} << 20))
  for (std::int64_t k = 0; k < m; ++k)
    r[static_cast<std::size_t>(k)] = signed_length(code[static_cast<std::size_t>(k)], lengths.data());
  r0 = std::move(r);
  code = {};
  lengths = {};
}

std::size_t Bonds::bytes() const {
  return offsets.size() * sizeof(std::int64_t) + partner.size() * sizeof(std::int32_t) + r0.size() * sizeof(double) +
         code.size() + lengths.size() * sizeof(double) + origin.size() * sizeof(std::int64_t) + image.size() +
         row_shifted.size();
}

namespace {
bool g_use_images = true;
}  // namespace

void use_bond_images(bool on) { g_use_images = on; }

int image_code(double dx, double dy, double dz, const Periodicity& per) {
  const double d[3] = {dx, dy, dz};
  int n[3];
  for (int c = 0; c < 3; ++c) {
    const double m = per.p[c] ? round_small(d[c] / per.len[c]) : 0.0;  // as Periodicity::apply
    if (std::abs(m) > 1.0) return -1;
    n[c] = static_cast<int>(m);
  }
  return image_pack(n[0], n[1], n[2]);
}

bool set_images(Bonds& bonds, const double* x0, const Periodicity& per) {
  const std::size_t n = bonds.nodes();
  if (per.any && g_use_images && bonds.image.size() == bonds.size() && bonds.row_shifted.size() == n)
    return true;  // set by build_bonds from the same reference positions
  bonds.image.clear();
  bonds.row_shifted.clear();
  if (!per.any || !g_use_images) return false;
  std::vector<std::uint8_t> img(bonds.size()), rows(n, 0);
  int bad = 0;
#pragma omp parallel for schedule(static) reduction(| : bad) if (n >= kOmpMinNodes)
  for (std::size_t i = 0; i < n; ++i) {
    std::uint8_t shifted = 0;
    for (auto k = static_cast<std::size_t>(bonds.offsets[i]); k < static_cast<std::size_t>(bonds.offsets[i + 1]); ++k) {
      const auto j = static_cast<std::size_t>(bonds.partner[k]);
      const int c =
          image_code(x0[3 * i] - x0[3 * j], x0[3 * i + 1] - x0[3 * j + 1], x0[3 * i + 2] - x0[3 * j + 2], per);
      bad |= c < 0 ? 1 : 0;
      img[k] = static_cast<std::uint8_t>(c < 0 ? kNoShift : c);
      shifted |= img[k] != kNoShift ? 1 : 0;
    }
    rows[i] = shifted;
  }
  if (bad != 0) return false;
  bonds.image = std::move(img);
  bonds.row_shifted = std::move(rows);
  return true;
}

Periodicity periodicity(const Box& box) {
  Periodicity p;
  for (int d = 0; d < 3; ++d) {
    p.p[d] = box.periodic[static_cast<std::size_t>(d)];
    p.len[d] = box.len[static_cast<std::size_t>(d)];
    p.any = p.any || p.p[d];
  }
  return p;
}

namespace {

// The cell list of the bond search over x0: cells >= delta / K with a stencil of +-K cells. K = 2
// tests ~40% fewer candidates than K = 1 (125 cells of delta/2 against 27 of delta); K = 1 when
// the cells would outnumber the nodes by far (a sparse body in a large bounding box). Positions
// and indices in cell order: the candidates of a run of cells are contiguous, so the distance
// loop vectorizes and the horizon test (true for ~1 candidate in 6, unpredictable for a branch)
// compacts branch-free.
struct BondSearch {
  BondSearch(const Body& body, double delta);
  const Body& b;
  Periodicity per;
  // Periodic axes the stencil covers whole (no image known per cell), or with nodes outside the
  // box (their cell is wrapped, their position not): minimum image per candidate.
  Periodicity rest;
  std::array<double, 3> lo{}, hi{}, cs{};
  std::array<long, 3> nc{};
  long K = 2;
  CellBins bins;
  std::vector<double> xs;         // positions in cell order
  std::vector<std::int32_t> ids;  // node indices in cell order
  double d2 = 0;                  // delta^2
  std::size_t max_cand = 0;       // candidates of one node at most

  long cell_of(std::size_t i, std::size_t d) const {
    double q = (b.x[3 * i + d] - lo[d]) / cs[d];
    long c = static_cast<long>(std::floor(q));
    if (per.p[d]) c = ((c % nc[d]) + nc[d]) % nc[d];
    return std::clamp(c, 0L, nc[d] - 1);
  }
  // The stencil's cells [a, z] along axis d around cell c.
  void range(long c, std::size_t d, long& a, long& z) const {
    a = c - K;
    z = c + K;
    if (per.p[d] && nc[d] < 2 * K + 1) {
      a = 0;
      z = nc[d] - 1;
    }  // whole axis: no cell twice
    if (!per.p[d]) {
      a = std::max(a, 0L);
      z = std::min(z, nc[d] - 1);
    }
  }
  // Calls run(q0, q1, s) for the runs of candidates (cell order) of node i's stencil, s the
  // image shift n L of the run (a stencil cell past the box is the far cell's image): its cells
  // are distinct, so no pair twice; along x, cells consecutive in memory form one run.
  template <class Run>
  __attribute__((always_inline)) void stencil(std::size_t i, Run&& run) const;  // inlined into the clones below
  // Calls body(r2, id, m, s) for each run of node i's candidates: their squared distances (into
  // the scratch dd) and node indices, m of them, and the run's image shift s (as stencil's).
  template <class F>
  __attribute__((always_inline)) void candidates(std::size_t i, double* dd, F&& body) const {
    stencil(i, [&](std::size_t q0, std::size_t q1, const double* s) {
      squared_distances_shifted(b.x[3 * i], b.x[3 * i + 1], b.x[3 * i + 2], xs.data() + 3 * q0, q1 - q0, s, rest, dd);
      body(static_cast<const double*>(dd), ids.data() + q0, q1 - q0, s);
    });
  }

 private:
  void choose_cells(double delta);
  void bin_in_cell_order();
  void find_minimum_image_axes();
};

BondSearch::BondSearch(const Body& body, double delta) : b(body), per(periodicity(body.box)), d2(delta * delta) {
  const std::size_t n = b.nodes();
  for (std::size_t d = 0; d < 3; ++d) {
    lo[d] = 1e300;
    hi[d] = -1e300;
    for (std::size_t i = 0; i < n; ++i) {
      lo[d] = std::min(lo[d], b.x[3 * i + d]);
      hi[d] = std::max(hi[d], b.x[3 * i + d]);
    }
    if (per.p[d]) {
      lo[d] = b.box.lo[d];
      hi[d] = b.box.lo[d] + b.box.len[d];
    }
  }
  choose_cells(delta);
  bin_in_cell_order();
  find_minimum_image_axes();
}

void BondSearch::choose_cells(double delta) {
  const std::size_t n = b.nodes();
  for (;; K = 1) {
    double total = 1;
    const double w = delta / static_cast<double>(K);
    for (std::size_t d = 0; d < 3; ++d) {
      const double L = std::max(hi[d] - lo[d], delta);
      nc[d] = std::max(1L, static_cast<long>(std::floor(L / w)));
      if (!per.p[d]) nc[d] += 1;
      nc[d] = std::min(nc[d], 1024L);
      cs[d] = per.p[d] ? L / static_cast<double>(nc[d]) : std::max(w, L / static_cast<double>(nc[d]));
      total *= static_cast<double>(nc[d]);
    }
    if (K == 1 || total <= 8.0 * static_cast<double>(n) + 64) break;
  }
}

void BondSearch::bin_in_cell_order() {
  const std::size_t n = b.nodes();
  const std::size_t ncell = static_cast<std::size_t>(nc[0] * nc[1] * nc[2]);
  bins = bin_nodes(n, ncell, [&](std::size_t i) {
    return static_cast<std::size_t>((cell_of(i, 2) * nc[1] + cell_of(i, 1)) * nc[0] + cell_of(i, 0));
  });
  xs.resize(3 * n);
  ids.resize(n);
  for (std::size_t q = 0; q < n; ++q) {
    const std::size_t i = bins.items[q];
    ids[q] = static_cast<std::int32_t>(i);
    for (std::size_t d = 0; d < 3; ++d) xs[3 * q + d] = b.x[3 * i + d];
  }
  std::size_t max_cell = 0;
  for (std::size_t c = 0; c < ncell; ++c) max_cell = std::max(max_cell, bins.head[c + 1] - bins.head[c]);
  max_cand = max_cell * static_cast<std::size_t>((2 * K + 1) * (2 * K + 1) * (2 * K + 1));
}

void BondSearch::find_minimum_image_axes() {
  const std::size_t n = b.nodes();
  rest = per;
  rest.any = false;
  for (std::size_t d = 0; d < 3; ++d) {
    bool inside = true;
    for (std::size_t i = 0; i < n && per.p[d]; ++i) {
      const double q = std::floor((b.x[3 * i + d] - lo[d]) / cs[d]);  // as cell_of, before wrapping
      inside = inside && q >= 0 && q < static_cast<double>(nc[d]);
    }
    rest.p[d] = per.p[d] && (nc[d] < 2 * K + 1 || !inside);
    rest.any = rest.any || rest.p[d];
  }
}

template <class Run>
__attribute__((always_inline)) inline void BondSearch::stencil(std::size_t i, Run&& run) const {
  const auto& head = bins.head;
  long ax, zx, ay, zy, az, zz;
  range(cell_of(i, 0), 0, ax, zx);
  range(cell_of(i, 1), 1, ay, zy);
  range(cell_of(i, 2), 2, az, zz);
  auto wrap = [](long k, long m) { return k < 0 ? k + m : k >= m ? k - m : k; };
  auto shift = [&](long k, std::size_t d) {
    return rest.p[d] ? 0.0 : k < 0 ? -per.len[d] : k >= nc[d] ? per.len[d] : 0.0;
  };
  const bool xrun = ax >= 0 && zx < nc[0];
  double s[3] = {0, 0, 0};
  for (long kz = az; kz <= zz; ++kz)
    for (long ky = ay; ky <= zy; ++ky) {
      const auto base = static_cast<std::size_t>((wrap(kz, nc[2]) * nc[1] + wrap(ky, nc[1])) * nc[0]);
      s[1] = shift(ky, 1);
      s[2] = shift(kz, 2);
      if (xrun) {
        s[0] = 0;
        run(head[base + static_cast<std::size_t>(ax)], head[base + static_cast<std::size_t>(zx) + 1], s);
      } else {
        for (long kx = ax; kx <= zx; ++kx) {
          const std::size_t c = base + static_cast<std::size_t>(wrap(kx, nc[0]));
          s[0] = shift(kx, 0);
          run(head[c], head[c + 1], s);
        }
      }
    }
}

void check_box_fits_horizon(const Body& b, const Periodicity& per, double delta) {
  for (int d = 0; d < 3; ++d)
    if (per.p[d] && per.len[d] < 2 * delta)
      throw Error(b.source + ": periodic box length " + std::to_string(per.len[d]) + " along " + "xyz"[d] +
                  " is shorter than twice the horizon " + std::to_string(delta));
}

// The per-node work of the two passes, compiled for AVX2 and for the baseline and chosen when
// the library loads (target_clones, an ifunc): the candidates' distance loops run 4 wide
// instead of 2. Neither clone has FMA, so both compute the same squared distances bit for bit
// and the bonds do not depend on the CPU. (Separate functions: OpenMP outlines a parallel region
// into a function without its enclosing function's target.)
#define CG_PD_SEARCH_CLONES __attribute__((target_clones("avx2", "default")))

// The bonds of row i (partners j > i within the horizon).
CG_PD_SEARCH_CLONES std::int64_t row_count(const BondSearch& bs, std::size_t i, double* dd) {
  const auto ii = static_cast<std::int32_t>(i);
  const double d2 = bs.d2;
  std::int64_t c = 0;
  bs.candidates(i, dd,
                [&](const double* __restrict r2, const std::int32_t* __restrict id, std::size_t m, const double*) {
                  for (std::size_t q = 0; q < m; ++q) c += (r2[q] <= d2) & (id[q] > ii);
                });
  return c;
}

// The image code (Bonds::image) of a run of candidates shifted by s = n L (n in {-1, 0, 1} per axis).
std::int64_t run_code(const double* s) {
  auto n = [](double v) { return v > 0 ? 1 : v < 0 ? -1 : 0; };
  return image_pack(n(s[0]), n(s[1]), n(s[2]));
}

// Row i's hits as keys partner << 8 | image code of their stencil run (kNoShift unless `known`),
// in candidate order, into out; returns how many.
CG_PD_SEARCH_CLONES std::size_t row_hits(const BondSearch& bs, std::size_t i, double* dd, std::int64_t* __restrict out,
                                         bool known) {
  const auto ii = static_cast<std::int32_t>(i);
  const double d2 = bs.d2;
  std::size_t cnt = 0;
  bs.candidates(i, dd,
                [&](const double* __restrict r2, const std::int32_t* __restrict id, std::size_t m, const double* s) {
                  const std::int64_t code = known ? run_code(s) : kNoShift;
                  for (std::size_t q = 0; q < m; ++q) {  // write always, advance on a hit
                    out[cnt] = static_cast<std::int64_t>(id[q]) << 8 | code;
                    cnt += static_cast<std::size_t>((r2[q] <= d2) & (id[q] > ii));
                  }
                });
  return cnt;
}

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
// AVX-512 forms of row_count and row_hits for stencils whose candidates' images are all their
// runs' (no axis in bs.rest): 8 candidates per vector, a run's last ones under a mask, the hits
// compacted with one compress store, no scratch round trip. The squared distance is the clones'
// expression, ((x_i - p) - s)^2 summed over x, y, z in that order, with contraction off (no
// FMA), so the bonds are the same bits as on every other CPU (pdPeriodic.SearchEqualsEveryPair).
#pragma GCC push_options
#pragma GCC target("avx512f,avx512dq,avx512vl")
#pragma GCC optimize("fp-contract=off")

// Visits node i's candidates 8 at a time: body(mask of the hits, their 8 indices, run shift).
template <class F>
__attribute__((always_inline)) inline void hits512(const BondSearch& bs, std::size_t i, F&& body) {
  const double* x = bs.b.x.data();
  const __m512d xi = _mm512_set1_pd(x[3 * i]), yi = _mm512_set1_pd(x[3 * i + 1]), zi = _mm512_set1_pd(x[3 * i + 2]);
  const __m512d d2 = _mm512_set1_pd(bs.d2);
  const __m256i ii = _mm256_set1_epi32(static_cast<std::int32_t>(i));
  // Positions (x y z) of candidates q .. q+7 in three vectors a | b | c: x at 0, 3, .., 21.
  const __m512i ix = _mm512_setr_epi64(0, 3, 6, 9, 12, 15, 2, 5), iy = _mm512_setr_epi64(1, 4, 7, 10, 13, 0, 3, 6),
                iz = _mm512_setr_epi64(2, 5, 8, 11, 14, 1, 4, 7);
  bs.stencil(i, [&](std::size_t q0, std::size_t q1, const double* s) {
    const __m512d sx = _mm512_set1_pd(s[0]), sy = _mm512_set1_pd(s[1]), sz = _mm512_set1_pd(s[2]);
    for (std::size_t q = q0; q < q1; q += 8) {
      const std::size_t m = std::min<std::size_t>(8, q1 - q);
      const std::size_t e = 3 * m;  // doubles to read
      auto mk = [](std::size_t k) { return static_cast<__mmask8>(k >= 8 ? 0xff : (1u << k) - 1); };
      const double* p = bs.xs.data() + 3 * q;
      const __m512d a = _mm512_maskz_loadu_pd(mk(e), p);
      const __m512d b = _mm512_maskz_loadu_pd(mk(e > 8 ? e - 8 : 0), p + 8);
      const __m512d c = _mm512_maskz_loadu_pd(mk(e > 16 ? e - 16 : 0), p + 16);
      const __m512d X = _mm512_mask_permutexvar_pd(_mm512_permutex2var_pd(a, ix, b), 0xc0, ix, c);
      const __m512d Y = _mm512_mask_permutexvar_pd(_mm512_permutex2var_pd(a, iy, b), 0xe0, iy, c);
      const __m512d Z = _mm512_mask_permutexvar_pd(_mm512_permutex2var_pd(a, iz, b), 0xe0, iz, c);
      const __m512d dx = _mm512_sub_pd(_mm512_sub_pd(xi, X), sx), dy = _mm512_sub_pd(_mm512_sub_pd(yi, Y), sy),
                    dz = _mm512_sub_pd(_mm512_sub_pd(zi, Z), sz);
      const __m512d r2 =
          _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)), _mm512_mul_pd(dz, dz));
      const __mmask8 lanes = mk(m);
      const __m256i id = _mm256_maskz_loadu_epi32(lanes, bs.ids.data() + q);
      const __mmask8 hit = _mm512_mask_cmp_pd_mask(lanes, r2, d2, _CMP_LE_OQ) & _mm256_cmpgt_epi32_mask(id, ii);
      body(hit, id, s);
    }
  });
}

__attribute__((noinline)) std::int64_t row_count512(const BondSearch& bs, std::size_t i) {
  std::int64_t c = 0;
  hits512(bs, i, [&](__mmask8 hit, __m256i, const double*) { c += __builtin_popcount(hit); });
  return c;
}

// As row_hits: keys partner << 8 | the image code of the run (kNoShift unless `known`).
__attribute__((noinline)) std::size_t row_hits512(const BondSearch& bs, std::size_t i, std::int64_t* __restrict out,
                                                  bool known) {
  std::size_t cnt = 0;
  hits512(bs, i, [&](__mmask8 hit, __m256i id, const double* s) {
    const __m512i code = _mm512_set1_epi64(known ? run_code(s) : kNoShift);
    const __m512i key = _mm512_or_si512(_mm512_slli_epi64(_mm512_cvtepi32_epi64(id), 8), code);
    _mm512_mask_compressstoreu_epi64(out + cnt, hit, key);
    cnt += static_cast<std::size_t>(__builtin_popcount(hit));
  });
  return cnt;
}

// Sorts a row's n keys (>= 0, at most kRankSortMax) ascending into out by rank: a key's place is
// the number of smaller keys, counted 8 keys at a time against each key (n^2 / 8 compares, no
// branch on the data: the candidates come in stencil order, which the insertion sort pays for in
// mispredicted branches). False when two keys are equal (a place stays -1): never for a bond row,
// whose partners are distinct; the caller then sorts by insertion.
constexpr std::size_t kRankSortMax = 256;
__attribute__((noinline)) bool sort_row512(const std::int64_t* __restrict k, std::size_t n,
                                           std::int64_t* __restrict out) {
  const __m512i one = _mm512_set1_epi64(1);
  for (std::size_t r = 0; r < n; ++r) out[r] = -1;
  for (std::size_t a = 0; a < n; a += 8) {
    const std::size_t m = std::min<std::size_t>(8, n - a);
    const __m512i key = _mm512_maskz_loadu_epi64(static_cast<__mmask8>((1u << m) - 1), k + a);
    __m512i rank = _mm512_setzero_si512();
    for (std::size_t b = 0; b < n; ++b)
      rank = _mm512_mask_add_epi64(rank, _mm512_cmplt_epi64_mask(_mm512_set1_epi64(k[b]), key), rank, one);
    alignas(64) std::int64_t rk[8];
    _mm512_store_si512(rk, rank);
    for (std::size_t l = 0; l < m; ++l) out[rk[l]] = k[a + l];
  }
  for (std::size_t r = 0; r < n; ++r)
    if (out[r] < 0) return false;
  return true;
}

#pragma GCC pop_options

// With the AVX-512 bond kernels (kernel_isa(): the CPU's, CG_PD_ISA or use_kernel_isa), so one
// choice picks both; generic or avx2 keeps the clones.
bool search512(const BondSearch& bs) { return !bs.rest.any && kernel_isa() == "avx512"; }
#else
bool search512(const BondSearch&) { return false; }
constexpr std::size_t kRankSortMax = 0;
bool sort_row512(const std::int64_t*, std::size_t, std::int64_t*) { return false; }
std::int64_t row_count512(const BondSearch&, std::size_t) { return 0; }
std::size_t row_hits512(const BondSearch&, std::size_t, std::int64_t*, bool) { return 0; }
#endif

// Pass 1: bo.offsets from the bonds of each row.
void count_rows(const BondSearch& bs, Bonds& bo) {
  const std::size_t n = bs.b.nodes();
  bo.offsets.assign(n + 1, 0);
  const bool v512 = search512(bs);
#pragma omp parallel if (n >= kOmpMinNodes)
  {
    std::vector<double> dd(bs.max_cand);
#pragma omp for schedule(static)
    for (std::size_t i = 0; i < n; ++i) bo.offsets[i + 1] = v512 ? row_count512(bs, i) : row_count(bs, i, dd.data());
  }
  for (std::size_t i = 0; i < n; ++i) bo.offsets[i + 1] += bo.offsets[i];
}

// A thread's codes of the reference lengths it has met (Bonds::code): a bond's code is the index
// of its exact length (bit pattern) among them, found in a 32-slot hash table (half full at
// most: ~1 probe; a compare per table entry cost the fill pass 40%); `full` once a length finds
// no free code. A zero length (an error the caller reports) gets code 0.
struct LengthCodes {
  static constexpr std::size_t kSlots = 2 * Bonds::kMaxLengths;
  std::uint64_t key[kSlots] = {};  // a length's bits; 0: free (no length is +0 here)
  std::uint8_t val[kSlots] = {};
  double len[Bonds::kMaxLengths] = {};
  std::size_t n = 0;
  bool full = false;
  std::uint8_t code_of(double r) {
    std::uint64_t bits;
    std::memcpy(&bits, &r, sizeof bits);
    if (bits == 0) return 0;
    for (std::size_t h = (bits * 0x9E3779B97F4A7C15ull) >> 59;; h = (h + 1) % kSlots) {  // 5 bits: 32 slots
      if (key[h] == bits) return val[h];
      if (key[h] != 0) continue;
      if (n == Bonds::kMaxLengths) {
        full = true;
        return 0;
      }
      key[h] = bits;
      val[h] = static_cast<std::uint8_t>(n);
      len[n] = r;
      return static_cast<std::uint8_t>(n++);
    }
  }
};

// Writes row i of the bonds from its hits, keys = partner << 8 | image code of the stencil run
// that found it, sorted. With `known` (no axis in bs.rest: every candidate's image is its run's)
// the code is the key's and the bond vector (x_i - x_j) - n L; else the minimum image per bond,
// from image_code() and Periodicity::apply. The same bits either way: n L is exact, and a bond
// within the horizon (at most half a box length) has one image, the minimum one.
// The lengths go to bo.code through `codes` when it is given, else to bo.r0.
// Returns 1 when a bond has no image code (farther than a box length), or'ed with 2 for a zero r0.
int fill_row(const BondSearch& bs, std::size_t i, const std::int64_t* keys, std::size_t cnt, Bonds& bo, bool images,
             bool known, LengthCodes* codes) {
  const double* x = bs.b.x.data();
  const double xi = x[3 * i], yi = x[3 * i + 1], zi = x[3 * i + 2];
  const auto k0 = static_cast<std::size_t>(bo.offsets[i]);
  std::uint8_t shifted = 0;
  int flags = 0;
  for (std::size_t k = 0; k < cnt; ++k) {
    const auto j = static_cast<std::size_t>(keys[k] >> 8);
    double dx = xi - x[3 * j], dy = yi - x[3 * j + 1], dz = zi - x[3 * j + 2];
    if (images) {
      const int c = known ? static_cast<int>(keys[k] & 0xff) : image_code(dx, dy, dz, bs.per);
      flags |= c < 0 ? 1 : 0;
      bo.image[k0 + k] = static_cast<std::uint8_t>(c < 0 ? kNoShift : c);
      shifted |= bo.image[k0 + k] != kNoShift ? 1 : 0;
    }
    if (known) {
      const int c = static_cast<int>(keys[k] & 0xff);
      dx -= bs.per.len[0] * static_cast<double>(image_n(c, 0));
      dy -= bs.per.len[1] * static_cast<double>(image_n(c, 1));
      dz -= bs.per.len[2] * static_cast<double>(image_n(c, 2));
    } else if (bs.per.any) {
      bs.per.apply(dx, dy, dz);
    }
    bo.partner[k0 + k] = static_cast<std::int32_t>(j);
    const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
    if (codes != nullptr)
      bo.code[k0 + k] = codes->code_of(r);
    else
      bo.r0[k0 + k] = r;
    flags |= r > 0 ? 0 : 2;
  }
  if (images) bo.row_shifted[i] = shifted;
  return flags;
}

// Sorts a row's keys (distinct) ascending: insertion sort, whose inner loop's exit is the one
// unpredictable branch per key, for rows of up to a few hundred keys (std::sort mispredicts
// several times per key on the search's candidate order); std::sort above.
void sort_row(std::int64_t* k, std::size_t n) {
  if (n > 256) {
    std::sort(k, k + n);
    return;
  }
  for (std::size_t a = 1; a < n; ++a) {
    const std::int64_t v = k[a];
    std::size_t b = a;
    for (; b > 0 && k[b - 1] > v; --b) k[b] = k[b - 1];
    k[b] = v;
  }
}

// A row's keys sorted ascending: by rank into `sorted` with the AVX-512 search, else (and for
// equal keys) in place by sort_row. Returns where they are.
const std::int64_t* sort_keys(std::int64_t* row, std::size_t cnt, std::int64_t* sorted, bool v512) {
  if (v512 && cnt <= kRankSortMax && sort_row512(row, cnt, sorted)) return sorted;
  sort_row(row, cnt);
  return row;
}

// The codes of chunk t's rows [row[t], row[t + 1]) re-indexed from its table to the union of all
// chunks' tables (ascending), which becomes bo.lengths; false when the union has more than
// kMaxLengths lengths or a table overflowed.
bool merge_length_codes(const std::vector<LengthCodes>& tables, const std::vector<std::size_t>& row, Bonds& bo) {
  std::vector<double> all;
  for (const auto& t : tables) {
    if (t.full) return false;
    all.insert(all.end(), t.len, t.len + t.n);
  }
  std::sort(all.begin(), all.end());
  all.erase(std::unique(all.begin(), all.end()), all.end());
  if (all.size() > Bonds::kMaxLengths) return false;
  const auto T = static_cast<std::int64_t>(tables.size());
#pragma omp parallel for schedule(static) if (T > 1)
  for (std::int64_t t = 0; t < T; ++t) {
    const LengthCodes& lc = tables[static_cast<std::size_t>(t)];
    std::uint8_t to[Bonds::kMaxLengths] = {};
    for (std::size_t k = 0; k < lc.n; ++k)
      to[k] = static_cast<std::uint8_t>(std::lower_bound(all.begin(), all.end(), lc.len[k]) - all.begin());
    const auto a = static_cast<std::size_t>(bo.offsets[row[static_cast<std::size_t>(t)]]);
    const auto z = static_cast<std::size_t>(bo.offsets[row[static_cast<std::size_t>(t) + 1]]);
    for (std::size_t k = a; k < z; ++k) bo.code[k] = to[bo.code[k]];
  }
  bo.lengths = std::move(all);
  return true;
}

// Pass 2: each row written in place (partners ascending, r0 in partner order by the tested
// expression r0^2 <= delta^2), so the result does not depend on the thread count. On periodic
// bodies also each bond's image code (Bonds::image), so no second pass over the bonds is needed.
// With `coded`, the lengths go to bo.code (one chunk of rows per thread, each coding its rows
// with its own table, then the codes are merged); returns 4 when they do not fit (more than
// kMaxLengths lengths: the threads stop at once), else 0, or'ed with 1 when a bond has no image
// code and 2 for a zero r0.
int fill_rows(const BondSearch& bs, Bonds& bo, bool coded) {
  const std::size_t n = bs.b.nodes();
  const bool images = bs.per.any && g_use_images;
  const bool known = bs.per.any && !bs.rest.any;
  if (images) {
    resize_populated(bo.image, bo.partner.size());
    bo.row_shifted.resize(n);
  }
  int flags = 0;
  const bool v512 = search512(bs);
  const auto T = static_cast<std::size_t>(n >= kOmpMinNodes ? omp_get_max_threads() : 1);
  std::vector<LengthCodes> tables(coded ? T : 0);
  std::vector<std::size_t> row(T + 1);
  for (std::size_t t = 0; t <= T; ++t) row[t] = n * t / T;
  std::atomic<bool> overflow{false};
#pragma omp parallel num_threads(static_cast <int>(T)) if (T > 1) reduction(| : flags)
  {
    std::vector<double> dd(bs.max_cand);
    std::vector<std::int64_t> keys(bs.max_cand), sorted(v512 ? bs.max_cand : 0);
#pragma omp for schedule(static, 1)
    for (std::size_t t = 0; t < T; ++t) {
      LengthCodes* codes = coded ? &tables[t] : nullptr;
      for (std::size_t i = row[t]; i < row[t + 1]; ++i) {
        const std::size_t cnt =
            v512 ? row_hits512(bs, i, keys.data(), known) : row_hits(bs, i, dd.data(), keys.data(), known);
        flags |= fill_row(bs, i, sort_keys(keys.data(), cnt, sorted.data(), v512), cnt, bo, images, known, codes);
        if (codes != nullptr && codes->full) overflow.store(true, std::memory_order_relaxed);
        if (coded && overflow.load(std::memory_order_relaxed)) break;
      }
    }
  }
  if (coded && (overflow.load() || !merge_length_codes(tables, row, bo))) return 4;
  if ((flags & 1) != 0) {  // some bond has no code: the minimum image per bond (as set_images)
    bo.image.clear();
    bo.row_shifted.clear();
  }
  return flags;
}

}  // namespace

Bonds build_bonds(const Body& b, double delta) {
  check_box_fits_horizon(b, periodicity(b.box), delta);
  const BondSearch bs(b, delta);
  // Two passes, count then fill: the bond arrays are allocated once at their final size and
  // populated in one call (no growth copies, no page fault per page: cg/core/memory.hpp).
  Bonds bo;
  count_rows(bs, bo);
  const auto nb = static_cast<std::size_t>(bo.offsets[b.nodes()]);
  // Up to 12 bytes stored per bond, and the model's data (up to ~100 bytes for linear_tensor).
  check_fits_in_memory(static_cast<double>(nb) * 112, b.source + ": horizon " + format_value(delta),
                       "the " + std::to_string(nb) + " bonds it makes");
  resize_populated(bo.partner, nb);
  // Lattice bodies: coded lengths (1 B per bond); other bodies overflow the codes within their
  // first rows, and the rows are written again with r0 (8 B per bond).
  resize_populated(bo.code, nb);
  int flags = fill_rows(bs, bo, true);
  if ((flags & 4) != 0) {
    bo.code = {};
    resize_populated(bo.r0, nb);
    flags = fill_rows(bs, bo, false);
  }
  if ((flags & 2) != 0) throw Error(b.source + ": two nodes share the same reference position");
  if (bo.partner.empty())
    throw Error(b.source + ": horizon " + std::to_string(delta) + " is below the node spacing: no bonds");
  return bo;
}

namespace {

// A directed entry of a body's bonds keyed by (lower node, upper node, direction, vector); entry
// i -> j (i < j) pairs with the entry j -> i of the opposite vector.
struct DirectedEntry {
  std::int32_t lo, hi;
  std::uint8_t rev;  // 0: listed in the row of lo (lo -> hi), 1: in the row of hi
  double key[3];     // the bond vector from lo to hi
  std::int64_t k;
};
double length(const DirectedEntry& x) {
  return std::sqrt(x.key[0] * x.key[0] + x.key[1] * x.key[1] + x.key[2] * x.key[2]);
}

// The body's entries sorted by (lo, hi, rev, k); entries of a node to its own image are counted.
std::vector<DirectedEntry> sorted_entries(const Body& b, std::size_t& self) {
  std::vector<DirectedEntry> e;
  e.reserve(b.nbonds());
  self = 0;
  for (std::size_t i = 0; i < b.nodes(); ++i)
    for (auto k = b.offsets[i]; k < b.offsets[i + 1]; ++k) {
      const auto ku = static_cast<std::size_t>(k);
      const auto j = b.partner[ku];
      const auto ii = static_cast<std::int32_t>(i);
      const double* z = &b.zeta[3 * ku];
      if (!(z[0] * z[0] + z[1] * z[1] + z[2] * z[2] > 0))
        throw Error(b.source + ": bond " + std::to_string(b.node_id(i)) + "-" +
                    std::to_string(b.node_id(static_cast<std::size_t>(j))) + " has zero length");
      if (j == ii) {
        ++self;
        continue;
      }
      if (j > ii)
        e.push_back(DirectedEntry{ii, j, 0, {z[0], z[1], z[2]}, k});
      else
        e.push_back(DirectedEntry{j, ii, 1, {-z[0], -z[1], -z[2]}, k});
    }
  std::sort(e.begin(), e.end(), [](const DirectedEntry& p, const DirectedEntry& q) {
    return p.lo != q.lo ? p.lo < q.lo : p.hi != q.hi ? p.hi < q.hi : p.rev != q.rev ? p.rev < q.rev : p.k < q.k;
  });
  return e;
}

struct ImagePair {
  double len;
  std::int64_t fw, rv;  // the forward and reverse entries (-1: none)
};

// The group e[q, z) of equal (lo, hi) holds the entries of one pair's few periodic images, its
// nf forward entries (rev 0) first: each forward entry takes the reverse entry of the nearest
// vector when it is its mirror (within 1e-9 |xi|); entries without a mirror are bonds of their
// own. Returned shortest first (the contact screen takes a pair's first bond as its nearest image).
std::vector<ImagePair> match_images(const std::vector<DirectedEntry>& e, std::size_t q, std::size_t z, std::size_t nf) {
  std::vector<char> used(z - q - nf, 0);
  std::vector<ImagePair> pairs;
  for (std::size_t a = q; a < q + nf; ++a) {
    const double len = length(e[a]);
    std::size_t best = z;
    double dev = 1e-9 * len;
    for (std::size_t r = q + nf; r < z; ++r) {
      double d = 0;
      for (int c = 0; c < 3; ++c) d = std::max(d, std::abs(e[a].key[c] - e[r].key[c]));
      if (!used[r - q - nf] && d <= dev) {
        dev = d;
        best = r;
      }
    }
    if (best < z) used[best - q - nf] = 1;
    pairs.push_back({len, e[a].k, best < z ? e[best].k : -1});
  }
  for (std::size_t r = q + nf; r < z; ++r)
    if (!used[r - q - nf]) pairs.push_back({length(e[r]), -1, e[r].k});
  std::stable_sort(pairs.begin(), pairs.end(),
                   [](const ImagePair& p1, const ImagePair& p2) { return p1.len < p2.len; });
  return pairs;
}

}  // namespace

Bonds bonds_from_body(const Body& b, std::size_t* self_image) {
  const std::size_t n = b.nodes();
  std::size_t self = 0;
  const std::vector<DirectedEntry> e = sorted_entries(b, self);
  if (self_image) *self_image = self;
  Bonds bo;
  bo.offsets.assign(n + 1, 0);
  for (std::size_t q = 0; q < e.size();) {
    std::size_t z = q, nf = 0;
    while (z < e.size() && e[z].lo == e[q].lo && e[z].hi == e[q].hi) nf += e[z++].rev == 0 ? 1 : 0;
    for (const ImagePair& p : match_images(e, q, z, nf)) {
      bo.partner.push_back(e[q].hi);
      bo.offsets[static_cast<std::size_t>(e[q].lo) + 1]++;
      bo.r0.push_back(p.len);
      bo.origin.push_back(p.fw);
      bo.origin.push_back(p.rv);
    }
    q = z;
  }
  for (std::size_t i = 0; i < n; ++i) bo.offsets[i + 1] += bo.offsets[i];
  return bo;
}

DirectedRows directed_rows(const Bonds& bonds) {
  const std::size_t n = bonds.nodes();
  DirectedRows d;
  d.offsets.assign(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i)
    for (auto k = bonds.offsets[i]; k < bonds.offsets[i + 1]; ++k) {
      d.offsets[i + 1]++;
      d.offsets[static_cast<std::size_t>(bonds.partner[static_cast<std::size_t>(k)]) + 1]++;
    }
  for (std::size_t i = 0; i < n; ++i) d.offsets[i + 1] += d.offsets[i];
  d.partner.resize(bonds.directed());
  d.bond.resize(bonds.directed());
  std::vector<std::int64_t> fill(d.offsets.begin(), d.offsets.end() - 1);
  // Rows come out ascending: entries j < i are written first (while scanning rows j < i), then
  // the row of i itself (partners j > i, ascending).
  for (std::size_t i = 0; i < n; ++i)
    for (auto k = bonds.offsets[i]; k < bonds.offsets[i + 1]; ++k) {
      const auto j = static_cast<std::size_t>(bonds.partner[static_cast<std::size_t>(k)]);
      d.partner[static_cast<std::size_t>(fill[j])] = static_cast<std::int32_t>(i);
      d.bond[static_cast<std::size_t>(fill[j]++)] = k;
    }
  for (std::size_t i = 0; i < n; ++i)
    for (auto k = bonds.offsets[i]; k < bonds.offsets[i + 1]; ++k) {
      d.partner[static_cast<std::size_t>(fill[i])] = bonds.partner[static_cast<std::size_t>(k)];
      d.bond[static_cast<std::size_t>(fill[i]++)] = k;
    }
  return d;
}

std::size_t precrack(Bonds& bonds, const Body& b, const double p0[3], const double u[3], const double w[3]) {
  // Segment-parallelogram intersection (solve p0 + a u + c w = x_i + t (x_j - x_i)).
  const Periodicity per = periodicity(b.box);
  std::size_t cut = 0;
  for (std::size_t i = 0; i < b.nodes(); ++i)
    for (auto k = static_cast<std::size_t>(bonds.offsets[i]); k < static_cast<std::size_t>(bonds.offsets[i + 1]); ++k) {
      const auto j = static_cast<std::size_t>(bonds.partner[k]);
      double d[3] = {b.x[3 * j] - b.x[3 * i], b.x[3 * j + 1] - b.x[3 * i + 1], b.x[3 * j + 2] - b.x[3 * i + 2]};
      if (per.any) per.apply(d[0], d[1], d[2]);
      const Eigen::Vector3d D(d[0], d[1], d[2]), U(u[0], u[1], u[2]), W(w[0], w[1], w[2]);
      const Eigen::Vector3d r(b.x[3 * i] - p0[0], b.x[3 * i + 1] - p0[1], b.x[3 * i + 2] - p0[2]);
      Eigen::Matrix3d M;
      M.col(0) = U;
      M.col(1) = W;
      M.col(2) = -D;
      if (std::abs(M.determinant()) < 1e-300) continue;
      const Eigen::Vector3d s = M.colPivHouseholderQr().solve(r);
      if (s[0] >= 0 && s[0] <= 1 && s[1] >= 0 && s[1] <= 1 && s[2] > 0 && s[2] < 1 && !bonds.is_broken(k)) {
        bonds.set_broken(k);
        ++cut;
      }
    }
  return cut;
}

std::vector<double> damage(const Bonds& bonds, const Body& b) { return damage(bonds, b, bonds.broken_count()); }

std::vector<double> damage(const Bonds& bonds, const Body& b, std::size_t broken) {
  const std::size_t n = b.nodes();
  // No broken bond: alive and all are the same sums in the same order, so every damage is
  // exactly 0 (one read of r0 instead of the gathers and scatters below).
  if (broken == 0) return std::vector<double>(n, 0.0);
  std::vector<double> all(n, 0.0), alive(n, 0.0), d(n, 0.0);
  // In the serial loop's order, in parallel (node_sums.hpp); branch-free (the broken flags are
  // unpredictable in a fracture zone).
  for_node_sums(bonds, [&](std::size_t i, std::size_t j, std::size_t k, bool own_i, bool own_j) {
    const double keep = bonds.is_broken(k) ? 0.0 : 1.0;
    if (own_i) {
      all[i] += b.volume[j];
      alive[i] += keep * b.volume[j];
    }
    if (own_j) {
      all[j] += b.volume[i];
      alive[j] += keep * b.volume[i];
    }
  });
  const auto m = static_cast<std::int64_t>(n);
#pragma omp parallel for schedule(static) if (n >= kOmpMinNodes)
  for (std::int64_t q = 0; q < m; ++q) {
    const auto i = static_cast<std::size_t>(q);
    d[i] = all[i] != 0.0 ? 1.0 - alive[i] / all[i] : 0.0;
  }
  return d;
}

}  // namespace cg::pd
