// The time-integration kernel shared by every variant; the operators' passes are in
// seed_kernels.cpp, variational_kernels.cpp and lsmps_kernels.cpp.
#include "mps/kernels.hpp"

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

}  // namespace wave::mps
