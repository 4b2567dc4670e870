#include "cg/homogenize/homogenize.hpp"

#include <fftw3.h>

#include <cmath>
#include <complex>
#include <map>
#include <mutex>
#include <sstream>
#include <unordered_map>

#include "cg/core/error.hpp"
#include "cg/core/progress.hpp"

namespace cg::homogenize {

using body::Body;
using body::FamilyBond;
using body::Grid;

namespace {
std::mutex fftw_plan_mutex;  // FFTW planning is not thread-safe

// Bond classes: family bonds that differ only in weight are one class.
std::string class_key(const FamilyBond& b, double q) {
  std::ostringstream s;
  s << b.ti << ',' << b.tj << ',' << b.scale;
  for (int c = 0; c < 3; ++c) s << ',' << std::llround(b.xi[c] / q);
  for (int c = 0; c < 6; ++c) s << ',' << b.cov[c];
  return s.str();
}

}  // namespace

std::array<double, 3> default_spacing(const Body& in) {
  const int dim = in.dimension;
  double measure = 1;
  for (int d = 0; d < dim; ++d) measure *= in.box.len[static_cast<std::size_t>(d)];
  const double per_node = dim == 3 ? 4.0 : 2.0;
  const double target = std::pow(per_node * measure / static_cast<double>(in.nodes()), 1.0 / dim);
  std::array<double, 3> h{0, 0, 0};
  for (int d = 0; d < dim; ++d) {
    const double L = in.box.len[static_cast<std::size_t>(d)];
    h[static_cast<std::size_t>(d)] = L / static_cast<double>(std::max(1L, std::lround(L / target)));
  }
  return h;
}

namespace {

Grid make_grid(const Body& in, const HomogenizeOptions& opt) {
  if (in.box.triclinic()) throw UsageError("cg-homogenize: triclinic boxes are not supported (orthogonal grids only)");
  Grid g;
  g.dimension = in.dimension;
  for (int d = 0; d < 3; ++d) {
    g.periodic[d] = in.box.periodic[d];
    g.lo[d] = in.box.lo[d];
    if (d >= in.dimension) {
      g.n[d] = 1;
      g.h[d] = in.box.len[d];
      continue;
    }
    const double h = opt.spacing[d];
    if (!(h > 0) || !std::isfinite(h)) throw UsageError("spacing: node spacing must be positive");
    const double L = in.box.len[d];
    const double r = L / h;
    if (!(r < 2147483647.0))  // node indices are 32-bit
      throw UsageError("spacing: " + format_value(h) + " gives " + format_value(r) + " nodes along dimension " +
                       std::to_string(d) + " (more than 2^31 - 1)");
    const long n = std::max(1L, std::lround(r));
    if (in.box.periodic[d] && std::abs(r - static_cast<double>(n)) > 1e-4 * r)
      throw UsageError("spacing: " + std::to_string(h) + " does not divide the periodic box length " +
                       std::to_string(L) + " along dimension " + std::to_string(d) + " (use L/n)");
    g.n[d] = static_cast<int>(n);
    g.h[d] = L / static_cast<double>(n);
  }
  const double nodes = static_cast<double>(g.n[0]) * g.n[1] * g.n[2];
  if (!(nodes < 2147483647.0))
    throw UsageError("spacing: the grid would have " + format_value(nodes) + " nodes (more than 2^31 - 1)");
  return g;
}

// Minimum-image offset along a grid dimension.
double wrap(double q, double L, bool periodic) {
  if (!periodic) return q;
  return q - L * std::round(q / L);
}
}  // namespace

std::vector<double> kernel_on_grid(const Weighting& phi, const Grid& g) {
  std::vector<double> k(g.size());
  double s = 0;
  for (std::size_t I = 0; I < g.size(); ++I) {
    const auto m = g.index(I);
    std::array<double, 3> q{};
    for (int d = 0; d < 3; ++d) q[d] = wrap(m[d] * g.h[d], g.n[d] * g.h[d], true);
    k[I] = phi.value(q);
    s += k[I];
  }
  if (!(s > 0))
    throw UsageError(
        "weighting.region: no grid offset inside the averaging region (region smaller than the node spacing)");
  for (auto& v : k) v /= s;
  return k;
}

void convolve_periodic(std::vector<double>& f, const std::array<int, 3>& n, const std::vector<double>& kernel) {
  const std::size_t N = static_cast<std::size_t>(n[0]) * n[1] * n[2];
  if (f.size() != N || kernel.size() != N) throw Error("convolve_periodic: field and kernel sizes differ");
  // FFTW wants row-major with the last index fastest: our index is i + n0 (j + n1 k), so the
  // logical dims are (n2, n1, n0).
  const int nz = n[2], ny = n[1], nx = n[0];
  const std::size_t nc = static_cast<std::size_t>(nz) * ny * (nx / 2 + 1);
  std::vector<double> a(f), b(kernel);
  fftw_complex* A = fftw_alloc_complex(nc);
  fftw_complex* B = fftw_alloc_complex(nc);
  fftw_plan pa, pb, pi;
  {
    std::lock_guard<std::mutex> lock(fftw_plan_mutex);
    pa = fftw_plan_dft_r2c_3d(nz, ny, nx, a.data(), A, FFTW_ESTIMATE);
    pb = fftw_plan_dft_r2c_3d(nz, ny, nx, b.data(), B, FFTW_ESTIMATE);
    pi = fftw_plan_dft_c2r_3d(nz, ny, nx, A, a.data(), FFTW_ESTIMATE);
  }
  fftw_execute(pa);
  fftw_execute(pb);
  const double scale = 1.0 / static_cast<double>(N);
  for (std::size_t i = 0; i < nc; ++i) {
    const double re = A[i][0] * B[i][0] - A[i][1] * B[i][1];
    const double im = A[i][0] * B[i][1] + A[i][1] * B[i][0];
    A[i][0] = re * scale;
    A[i][1] = im * scale;
  }
  fftw_execute(pi);
  {
    std::lock_guard<std::mutex> lock(fftw_plan_mutex);
    fftw_destroy_plan(pa);
    fftw_destroy_plan(pb);
    fftw_destroy_plan(pi);
  }
  fftw_free(A);
  fftw_free(B);
  f = std::move(a);
}

namespace {

using NodeWeights = std::vector<std::pair<std::size_t, double>>;  // (grid node I, weight)

// Family bonds grouped into classes (bonds that differ only in weight): the representatives
// (weight 0) and each family bond's class.
struct BondClasses {
  std::vector<FamilyBond> rep;
  std::vector<std::size_t> of_family;
};

BondClasses bond_classes(const Body& in) {
  const double q = 1e-9 * std::max(in.horizon, 1e-300);
  BondClasses c;
  std::unordered_map<std::string, std::size_t> index;
  c.of_family.assign(in.family.size(), 0);
  for (std::size_t f = 0; f < in.family.size(); ++f) {
    auto it = index.find(class_key(in.family[f], q));
    if (it == index.end()) {
      it = index.emplace(class_key(in.family[f], q), c.rep.size()).first;
      FamilyBond rep = in.family[f];
      rep.weight = 0;
      rep.partner = -1;
      c.rep.push_back(rep);
    }
    c.of_family[f] = it->second;
  }
  return c;
}

void check_dimension(const Body& in, const Weighting& phi) {
  if (phi.dimension() != in.dimension)
    throw UsageError("weighting: dimension " + std::to_string(phi.dimension()) + " differs from the body's " +
                     std::to_string(in.dimension));
}

void check_region(const Body& in, const Weighting& phi, const Grid& g) {
  for (int d = 0; d < in.dimension; ++d)
    if (g.periodic[d] && 2 * phi.half_width()[d] > in.box.len[d] * (1 + 1e-12))
      throw UsageError("weighting.region: the averaging region is wider than the periodic box");
}

// "auto" -> fft (periodic pair-family body with few classes) or direct; refuses impossible choices.
std::string choose_method(const Body& in, const Grid& g, const HomogenizeOptions& opt, std::size_t classes) {
  bool all_periodic = true;
  for (int d = 0; d < in.dimension; ++d) all_periodic = all_periodic && g.periodic[d];
  std::string method = opt.method;
  if (method == "auto") method = (!in.embedded && all_periodic && classes + 1 <= opt.max_fft_fields) ? "fft" : "direct";
  if (in.embedded && method != "direct")
    throw UsageError("method: EAM bodies (linearized bonds) are homogenized with direct sums only");
  if (method == "fft" && !all_periodic) throw UsageError("method: fft needs a periodic box (use direct)");
  if (method != "fft" && method != "direct") throw UsageError("method: expected auto, fft or direct");
  return method;
}

std::size_t linear_index(const Grid& g, const std::array<int, 3>& m) {
  return static_cast<std::size_t>(m[0]) +
         static_cast<std::size_t>(g.n[0]) *
             (static_cast<std::size_t>(m[1]) + static_cast<std::size_t>(g.n[1]) * static_cast<std::size_t>(m[2]));
}

// The grid-node weights phi(x_I - x_k) V_I of input node k over phi's support, unnormalized, each
// node once (offsets beyond a periodic box wrap onto the same node).
std::map<std::size_t, double> direct_weights(const Body& in, const Weighting& phi, const Grid& g,
                                             const std::array<int, 3>& reach, std::size_t k) {
  const double VI = g.cell_measure();
  std::array<int, 3> c{0, 0, 0};
  for (int d = 0; d < in.dimension; ++d) c[d] = static_cast<int>(std::floor((in.x[3 * k + d] - g.lo[d]) / g.h[d]));
  std::map<std::size_t, double> acc;
  for (int i = -reach[0]; i <= reach[0]; ++i)
    for (int j = -reach[1]; j <= reach[1]; ++j)
      for (int l = -reach[2]; l <= reach[2]; ++l) {
        std::array<int, 3> m{c[0] + i, c[1] + j, c[2] + l};
        std::array<double, 3> dq{};
        bool inside = true;
        for (int d = 0; d < 3; ++d) {
          if (d >= in.dimension) {
            m[d] = 0;
            continue;
          }
          const double xI = g.lo[d] + (m[d] + 0.5) * g.h[d];
          dq[d] = wrap(xI - in.x[3 * k + d], g.n[d] * g.h[d], g.periodic[d]);
          if (g.periodic[d]) {
            m[d] %= g.n[d];
            if (m[d] < 0) m[d] += g.n[d];
          } else if (m[d] < 0 || m[d] >= g.n[d]) {
            inside = false;
          }
        }
        if (!inside) continue;
        const double v = phi.value(dq);
        if (v <= 0) continue;
        acc[linear_index(g, m)] = v * VI;
      }
  return acc;
}

// What the input nodes deposit on the grid: node masses, family weights per class, and (direct
// sums) the normalized weights a_kI of every input node.
struct Deposit {
  std::vector<double> mass;
  std::vector<std::map<std::size_t, double>> fam;
  std::vector<NodeWeights> a;
};

Deposit deposit_direct(const Body& in, const Weighting& phi, const Grid& g, const BondClasses& cls) {
  const std::size_t NI = g.size(), Nk = in.nodes();
  const double VI = g.cell_measure();
  std::array<int, 3> reach{0, 0, 0};
  for (int d = 0; d < in.dimension; ++d) reach[d] = static_cast<int>(std::ceil(phi.half_width()[d] / g.h[d])) + 1;
  std::vector<NodeWeights> a(Nk);
  long empty = -1;
#pragma omp parallel for schedule(dynamic, 16)
  for (std::size_t k = 0; k < Nk; ++k) {
    const std::map<std::size_t, double> acc = direct_weights(in, phi, g, reach, k);
    double s = 0;
    for (const auto& [I, v] : acc) s += v;
    if (!(s > 0)) {
#pragma omp critical
      empty = static_cast<long>(k);
      continue;
    }
    for (auto& [I, v] : acc) a[k].push_back({I, v / s});
  }
  if (empty >= 0)
    throw UsageError("weighting.region: input node " + std::to_string(empty) +
                     " has no grid node inside its averaging region (region smaller than the node spacing)");
  Deposit dep{std::vector<double>(NI, 0.0), std::vector<std::map<std::size_t, double>>(NI), {}};
  for (std::size_t k = 0; k < Nk; ++k)
    for (const auto& [I, w] : a[k]) {
      dep.mass[I] += w * in.mass[k];
      if (in.embedded) continue;  // EAM: the linear bonds are spread later, not the pair family
      for (auto f = static_cast<std::size_t>(in.family_offsets[k]);
           f < static_cast<std::size_t>(in.family_offsets[k + 1]); ++f)
        dep.fam[I][cls.of_family[f]] += w * in.family[f].weight * in.volume[k] / VI;
    }
  dep.a = std::move(a);
  return dep;
}

// Cloud-in-cell weights of input node k on the 2^d grid nodes around it (periodic grid).
NodeWeights cic_weights(const Body& in, const Grid& g, std::size_t k) {
  std::array<int, 3> c{0, 0, 0};
  std::array<double, 3> t{0, 0, 0};
  for (int d = 0; d < in.dimension; ++d) {
    const double s = (in.x[3 * k + d] - g.lo[d]) / g.h[d] - 0.5;
    c[d] = static_cast<int>(std::floor(s));
    t[d] = s - c[d];
    if (t[d] < 1e-12) t[d] = 0;
    if (t[d] > 1 - 1e-12) t[d] = 0, c[d] += 1;
  }
  NodeWeights w;
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      for (int l = 0; l < 2; ++l) {
        const std::array<int, 3> o{i, j, l};
        double wt = 1;
        std::array<int, 3> m{0, 0, 0};
        for (int d = 0; d < 3; ++d) {
          if (d >= in.dimension) {
            if (o[d]) wt = 0;
            continue;
          }
          wt *= o[d] ? t[d] : 1 - t[d];
          m[d] = ((c[d] + o[d]) % g.n[d] + g.n[d]) % g.n[d];
        }
        if (wt == 0) continue;
        w.push_back({linear_index(g, m), wt});
      }
  return w;
}

// Cloud-in-cell deposit, then one periodic FFT convolution per field (mass + classes).
Deposit deposit_fft(const Body& in, const Weighting& phi, const Grid& g, const BondClasses& cls) {
  const std::size_t NI = g.size(), Nk = in.nodes();
  const double VI = g.cell_measure();
  const std::vector<double> kern = kernel_on_grid(phi, g);
  std::vector<NodeWeights> w(Nk);
  for (std::size_t k = 0; k < Nk; ++k) w[k] = cic_weights(in, g, k);
  Deposit dep{std::vector<double>(NI, 0.0), std::vector<std::map<std::size_t, double>>(NI), {}};
  for (std::size_t k = 0; k < Nk; ++k)
    for (const auto& [I, wt] : w[k]) dep.mass[I] += wt * in.mass[k];
  convolve_periodic(dep.mass, g.n, kern);
  // Class fields, deposited together, convolved in parallel.
  const std::size_t C = cls.rep.size();
  std::vector<std::vector<double>> F(C, std::vector<double>(NI, 0.0));
  for (std::size_t k = 0; k < Nk; ++k)
    for (auto f = static_cast<std::size_t>(in.family_offsets[k]);
         f < static_cast<std::size_t>(in.family_offsets[k + 1]); ++f)
      for (const auto& [I, wt] : w[k]) F[cls.of_family[f]][I] += wt * in.family[f].weight * in.volume[k] / VI;
#pragma omp parallel for schedule(dynamic, 1)
  for (std::size_t c = 0; c < C; ++c) convolve_periodic(F[c], g.n, kern);
  for (std::size_t c = 0; c < C; ++c) {
    double fmax = 0;
    for (double v : F[c]) fmax = std::max(fmax, std::abs(v));
    for (std::size_t I = 0; I < NI; ++I)
      if (std::abs(F[c][I]) > 1e-14 * fmax) dep.fam[I][c] = F[c][I];  // drop FFT round-off noise
  }
  return dep;
}

// The output body's nodes (grid nodes with their masses) and pair families, before its bonds.
Body grid_body(const Body& in, const Grid& g, const Deposit& dep, const BondClasses& cls) {
  const std::size_t NI = g.size();
  Body out;
  out.units = in.units;
  out.dimension = in.dimension;
  out.box = in.box;
  out.kind = "homogenized";
  out.potential = in.potential;
  out.history = in.history;
  out.temperature = in.temperature;
  out.state = in.state;  // one state term per body: a modulus per volume, the same on any grid
  out.state_modulus = in.state_modulus;
  out.state_stress = in.state_stress;
  out.node_spacing = *std::max_element(g.h.begin(), g.h.begin() + in.dimension);
  out.grid_shape = g.n;
  out.grid_spacing = g.h;
  out.x.resize(3 * NI);
  for (std::size_t I = 0; I < NI; ++I) {
    const auto p = g.position(I);
    for (int d = 0; d < 3; ++d) out.x[3 * I + d] = p[d];
  }
  out.volume.assign(NI, g.cell_measure());
  out.mass = dep.mass;
  out.family_offsets.assign(NI + 1, 0);
  for (std::size_t I = 0; I < NI; ++I) {
    for (const auto& [c, wt] : dep.fam[I]) {
      FamilyBond b = cls.rep[c];
      b.weight = wt;
      out.family.push_back(b);
    }
    out.family_offsets[I + 1] = static_cast<std::int64_t>(out.family.size());
  }
  return out;
}

// EAM: spread the atomistic linear bonds (force-constant micromoduli) like a family: node I gets
// terms at zeta_b with g = a_kI V_k V_j f0_b / V_I, K = a_kI V_k V_j C_b / V_I.
void spread_linear_bonds(const Body& in, const Grid& g, const std::vector<NodeWeights>& a, Body& out) {
  const std::size_t NI = g.size(), Nk = in.nodes();
  const double VI = g.cell_measure();
  out.embedded = true;
  out.embedding.assign(NI, 0.0);
  std::vector<NodeWeights> by_node(NI);  // (k, a_kI)
  for (std::size_t k = 0; k < Nk; ++k)
    for (const auto& [I, w] : a[k]) {
      by_node[I].push_back({k, w});
      if (!in.embedding.empty()) out.embedding[I] += w * in.embedding[k];
    }
  const double qz = 1e-9 * std::max(in.horizon, 1e-300);
  body::grid_bonds_from_terms(out, g, [&](std::size_t I, std::vector<body::LinearTerm>& list) {
    std::map<std::array<long long, 3>, std::size_t> where;
    for (const auto& [k, w] : by_node[I])
      for (auto e = static_cast<std::size_t>(in.offsets[k]); e < static_cast<std::size_t>(in.offsets[k + 1]); ++e) {
        const Eigen::Vector3d z(in.zeta[3 * e], in.zeta[3 * e + 1], in.zeta[3 * e + 2]);
        const std::array<long long, 3> key{std::llround(z[0] / qz), std::llround(z[1] / qz), std::llround(z[2] / qz)};
        auto it = where.find(key);
        if (it == where.end()) {
          it = where.emplace(key, list.size()).first;
          body::LinearTerm t;
          t.xi = z;
          list.push_back(t);
        }
        const double c = w * in.volume[k] * in.volume[static_cast<std::size_t>(in.partner[e])] / VI;
        body::LinearTerm& t = list[it->second];
        t.g += c * Eigen::Vector3d(in.f0[3 * e], in.f0[3 * e + 1], in.f0[3 * e + 2]);
        t.K += c * Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(&in.C[9 * e]);
      }
  });
}

std::string history_line(const Weighting& phi, const Grid& g, int dim, const std::string& method, std::size_t classes,
                         double horizon) {
  std::ostringstream h;
  h << "cg-homogenize: " << phi.describe() << ", grid";
  for (int d = 0; d < dim; ++d) h << (d ? "x" : " ") << g.n[d];
  h << " spacing";
  for (int d = 0; d < dim; ++d) h << ' ' << g.h[d];
  h << ", " << method << ", " << classes << " bond classes, horizon " << horizon;
  return h.str();
}

}  // namespace

Body homogenize_body(const Body& in, const Weighting& phi, const HomogenizeOptions& opt, HomogenizeReport* report) {
  check_dimension(in, phi);
  const Grid g = make_grid(in, opt);
  check_region(in, phi, g);
  const BondClasses cls = bond_classes(in);
  const std::string method = choose_method(in, g, opt, cls.rep.size());
  const Deposit dep = method == "direct" ? deposit_direct(in, phi, g, cls) : deposit_fft(in, phi, g, cls);
  Body out = grid_body(in, g, dep, cls);
  if (!in.embedded)
    body::grid_bonds_from_family(out, g, opt.quadrature);
  else
    spread_linear_bonds(in, g, dep.a, out);
  if (out.nbonds() == 0)
    throw UsageError(
        "spacing: the node grid leaves the homogenized body without bonds (spacing too coarse for the "
        "horizon " +
        std::to_string(in.horizon) + ")");
  out.horizon = in.horizon;  // of the family; node-pair bonds reach up to horizon + sqrt(d) h
  out.history.push_back(history_line(phi, g, in.dimension, method, cls.rep.size(), out.horizon));
  if (report) {
    report->method = method;
    report->classes = cls.rep.size();
    report->grid = g;
  }
  return out;
}

}  // namespace cg::homogenize
