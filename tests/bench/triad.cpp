// STREAM-style triad, a[i] = b[i] + 3 c[i], over three arrays far larger
// than the caches: the machine's sustainable memory bandwidth, for the
// traffic benchmark of the explicit connection loop (traffic_bench.sh).
// A benchmark program, not product code.
//   triad THREADS [MEGABYTES_PER_ARRAY] [REPEATS]
// Prints the best and median GB/s over the repeats, counting 24 bytes an
// element (two reads and a write; write-allocate traffic not counted, as
// STREAM does not).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>
#include <vector>

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: triad THREADS [MEGABYTES_PER_ARRAY] [REPEATS]\n");
    return 2;
  }
  const int threads = std::atoi(argv[1]);
  const long megabytes = argc > 2 ? std::atol(argv[2]) : 64;
  const int repeats = argc > 3 ? std::atoi(argv[3]) : 15;
  if (threads < 1 || threads > 64 || megabytes < 1 || megabytes > 4096 || repeats < 1 || repeats > 1000) {
    std::fprintf(stderr, "triad: THREADS 1..64, MEGABYTES_PER_ARRAY 1..4096, REPEATS 1..1000\n");
    return 2;
  }
  const std::size_t n = static_cast<std::size_t>(megabytes) * 1024 * 1024 / sizeof(double);
  std::vector<double> a(n), b(n), c(n);
  // Each thread first touches its own part (the pages land near it).
  const auto part = [&](int t, auto&& f) {
    const std::size_t lo = n * t / threads, hi = n * (t + 1) / threads;
    f(lo, hi);
  };
  const auto parallel = [&](auto&& f) {
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back([&, t] { part(t, f); });
    part(0, f);
    for (std::thread& th : pool) th.join();
  };
  parallel([&](std::size_t lo, std::size_t hi) {
    for (std::size_t i = lo; i < hi; ++i) {
      a[i] = 0.0;
      b[i] = 1.0 + static_cast<double>(i % 7);
      c[i] = 2.0;
    }
  });
  std::vector<double> rates;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    parallel([&](std::size_t lo, std::size_t hi) {
      double* __restrict pa = a.data();
      const double* __restrict pb = b.data();
      const double* __restrict pc = c.data();
      for (std::size_t i = lo; i < hi; ++i) pa[i] = pb[i] + 3.0 * pc[i];
    });
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    rates.push_back(24.0 * static_cast<double>(n) / s * 1e-9);
  }
  std::sort(rates.begin(), rates.end());
  double check = 0.0;
  for (std::size_t i = 0; i < n; i += 4096) check += a[i];
  std::printf("triad threads %d arrays %ld MB: best %.1f GB/s, median %.1f GB/s (check %.0f)\n", threads, megabytes,
              rates.back(), rates[rates.size() / 2], check);
  return 0;
}
