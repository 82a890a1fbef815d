// The time-integration kernel shared by every variant; the operators' passes are in
// seed_kernels.cpp, variational_kernels.cpp and lsmps_kernels.cpp.
#include "mps/kernels.hpp"

#include <omp.h>

#include <algorithm>

#include "euler_step.hpp"
#include "stencil_plan.hpp"

namespace wave::mps {

UpdateSums symplectic_euler(double dt, std::span<const double> a1, std::span<const double> a3,
                            std::span<double> v1, std::span<double> v3, std::span<double> u1,
                            std::span<double> u3) {
    const auto n = static_cast<std::int64_t>(u1.size());
    double v2 = 0.0, ua = 0.0;
#pragma omp parallel for simd schedule(static) reduction(+ : v2, ua)
    for (std::int64_t p = 0; p < n; ++p) {
        ua += u1[p] * a1[p] + u3[p] * a3[p];
        const double w1 = v1[p] + dt * a1[p], w3 = v3[p] + dt * a3[p];  // (S13)
        v2 += v1[p] * w1 + v3[p] * w3;
        v1[p] = w1;
        v3[p] = w3;
        u1[p] += dt * v1[p];  // (S14)
        u3[p] += dt * v3[p];
    }
    return {v2, ua};
}

// Multi-versioned like the stencil rows (stencil_plan.hpp), so the fused tiles' update runs in
// the CPU's widest vectors; this file is compiled with -ffp-contract=off, so that no clone contracts
// v + dt a into an FMA: every clone rounds as the baseline symplectic_euler does.
WAVE_MPS_CLONES UpdateSums symplectic_euler_range(double dt, const double* __restrict a1, const double* __restrict a3,
                                  double* __restrict v1, double* __restrict v3, const double* __restrict u1,
                                  const double* __restrict u3, double* __restrict un1, double* __restrict un3,
                                  std::int64_t count) {
    double v2 = 0.0, ua = 0.0;
#pragma omp simd reduction(+ : v2, ua)
    for (std::int64_t p = 0; p < count; ++p)
        detail::euler_particle(dt, a1[p], a3[p], v1[p], v3[p], u1[p], u3[p], un1[p], un3[p], v2, ua);
    return {v2, ua};
}

UpdateSums symplectic_euler_to(double dt, std::span<const double> a1, std::span<const double> a3,
                               std::span<double> v1, std::span<double> v3, std::span<const double> u1,
                               std::span<const double> u3, std::span<double> un1, std::span<double> un3) {
    const auto n = static_cast<std::int64_t>(u1.size());
    double v2 = 0.0, ua = 0.0;
#pragma omp parallel reduction(+ : v2, ua)
    {
        // Contiguous blocks of whole cache lines per thread.
        const std::int64_t nt = omp_get_num_threads(), t = omp_get_thread_num();
        const std::int64_t b = (n * t / nt) & ~std::int64_t{7}, e = t + 1 == nt ? n : (n * (t + 1) / nt) & ~std::int64_t{7};
        const UpdateSums s = symplectic_euler_range(dt, a1.data() + b, a3.data() + b, v1.data() + b, v3.data() + b,
                                                    u1.data() + b, u3.data() + b, un1.data() + b, un3.data() + b, e - b);
        v2 += s.v2, ua += s.ua;
    }
    return {v2, ua};
}

UpdateSums symplectic_euler_indexed(double dt, std::span<const std::int64_t> index, std::span<const double> a1,
                                    std::span<const double> a3, std::span<double> v1, std::span<double> v3,
                                    std::span<const double> u1, std::span<const double> u3, std::span<double> un1,
                                    std::span<double> un3) {
    // The arithmetic of symplectic_euler_range per particle (this file contracts no FMA), in parallel.
    double v2 = 0.0, ua = 0.0;
    const auto count = static_cast<std::int64_t>(index.size());
#pragma omp parallel for schedule(static) reduction(+ : v2, ua)
    for (std::int64_t e = 0; e < count; ++e) {
        const auto p = static_cast<std::size_t>(index[static_cast<std::size_t>(e)]);
        detail::euler_particle(dt, a1[p], a3[p], v1[p], v3[p], u1[p], u3[p], un1[p], un3[p], v2, ua);
    }
    return {v2, ua};
}

void reserve_tiles(TileScratch& ts, std::int64_t rows, std::size_t doubles, int threads) {
    ts.rows = rows;
    ts.thread.assign(static_cast<std::size_t>(std::max(1, threads)), std::vector<double>(doubles, 0.0));
}

}  // namespace wave::mps
