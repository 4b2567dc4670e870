// This machine's limits for the bond loop's roofline (docs/benchmarks-pd.md): the read bandwidth
// of a 1 GiB array (a vectorized sum, best of 5) and the FP64 multiply-add throughput (12
// independent chains of 512-bit FMAs per thread, best of 3), on 1 and 2 threads.
// Built and run by benchmarks/pd/machine_limits.sh (g++ -O3 -ffast-math -march=native -fopenmp).
#include <immintrin.h>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Best read bandwidth [GB/s] of a sum over a (1 GiB) on T threads; `sink` keeps the sums live.
double read_bandwidth(const std::vector<double>& a, int T, double& sink) {
  double best = 1e30;
  for (int r = 0; r < 5; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    double tot = 0;
#pragma omp parallel for num_threads(T) reduction(+ : tot) schedule(static)
    for (std::size_t i = 0; i < a.size(); ++i) tot += a[i];
    best = std::min(best, seconds_since(t0));
    sink += tot;
  }
  return static_cast<double>(a.size() * sizeof(double)) / best / 1e9;
}

// Best FP64 FMA throughput [GFLOP/s, 2 flops per multiply-add] on T threads.
double fma_throughput(int T, double& sink) {
  constexpr long kIter = 200000000 / 12;
  double best = 1e30;
  for (int r = 0; r < 3; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    double out = 0;
#pragma omp parallel num_threads(T) reduction(+ : out)
    {
      __m512d x[12];
      for (int k = 0; k < 12; ++k) x[k] = _mm512_set1_pd(1.0 + k * 1e-9);
      const __m512d m = _mm512_set1_pd(0.999999999), c = _mm512_set1_pd(1e-9);
      for (long i = 0; i < kIter; ++i)
        for (int k = 0; k < 12; ++k) x[k] = _mm512_fmadd_pd(x[k], m, c);
      for (int k = 0; k < 12; ++k) out += _mm512_reduce_add_pd(x[k]);
    }
    best = std::min(best, seconds_since(t0));
    sink += out;
  }
  return T * static_cast<double>(kIter) * 12 * 8 * 2 / best / 1e9;
}

}  // namespace

int main() {
  const std::vector<double> a((std::size_t{1} << 30) / sizeof(double), 1.0);
  double sink = 0;
  for (int T : {1, 2}) {
    const double bw = read_bandwidth(a, T, sink), fl = fma_throughput(T, sink);
    std::printf("| %d | %.1f | %.1f |\n", T, bw, fl);
  }
  std::fprintf(stderr, "(checksum %g)\n", sink);
}
