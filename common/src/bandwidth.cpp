#include "wave/bandwidth.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <memory>

namespace wave {

TriadResult measure_triad_bandwidth(std::size_t n, int threads, int repeats) {
    const int nt = threads > 0 ? threads : omp_get_max_threads();
    std::unique_ptr<double[]> a(new double[n]), b(new double[n]), c(new double[n]);
    const auto len = static_cast<std::ptrdiff_t>(n);
    // First touch by the threads that will use the pages.
#pragma omp parallel for schedule(static) num_threads(nt)
    for (std::ptrdiff_t i = 0; i < len; ++i) {
        a[i] = 0.0;
        b[i] = 1.0;
        c[i] = 2.0;
    }
    double best = 1e300;
    const double s = 3.0;
    for (int r = 0; r < repeats; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
#pragma omp parallel for schedule(static) num_threads(nt)
        for (std::ptrdiff_t i = 0; i < len; ++i) a[i] = b[i] + s * c[i];
        const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        best = std::min(best, dt);
    }
    // Keep the result observable so the loop is not removed.
    volatile double sink = a[n / 2];
    (void)sink;
    return {24.0 * static_cast<double>(n) / best, nt, n};
}

}  // namespace wave
