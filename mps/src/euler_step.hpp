// (S13-S14) one particle's symplectic Euler update, written once for every loop that updates:
// v <- v + dt a, u^{n+1} = u + dt v, and the energy sums' terms v_old . v_new and u . a.
// kernels.cpp compiles it without FMA contraction (every clone rounds as the baseline update); the
// composite sweep (composite_kernels.cpp) with it.
#pragma once

namespace wave::mps::detail {

[[gnu::always_inline]] inline void euler_particle(double dt, double a1, double a3, double& v1, double& v3, double u1,
                                                  double u3, double& un1, double& un3, double& v2, double& ua) {
    ua += u1 * a1 + u3 * a3;
    const double w1 = v1 + dt * a1, w3 = v3 + dt * a3;  // (S13)
    v2 += v1 * w1 + v3 * w3;
    v1 = w1;
    v3 = w3;
    un1 = u1 + dt * w1;  // (S14)
    un3 = u3 + dt * w3;
}

}  // namespace wave::mps::detail
