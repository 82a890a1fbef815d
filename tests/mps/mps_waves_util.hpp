#pragma once
// Helper for the wave-speed tests: wave speeds of the time-stepped MPS (tier: cross-method, analytic, tiers::cross_method): plane P and S pulses run through
// the real kernels and symplectic Euler on a wide steel lattice, the arrival measured where the
// pulse peak passes a depth 100 l0 below its start on the centre column (before the disturbance
// from the side faces, which travels at c_P, reaches it).
#include <cmath>

#include "mps/model.hpp"
#include "mps/solver.hpp"
#include "mps_test_util.hpp"

namespace wave::mps::testing {

// Start a pulse f(x3 - z0) = exp(-(x3 - z0)^2 / 2 s^2) in component `comp` (0: u1, an S wave;
// 1: u3, a P wave) moving down at speed c (v = -c f'), step, and return the measured speed from
// the time the peak passes z0 + L, L = path_l0 l0 (peak depth from a parabola through the three largest samples).
inline double measured_speed(Rotation rot, int comp, double c, double path_l0) {
    const std::int64_t n1 = 2 * static_cast<std::int64_t>(1.9 * path_l0) + 40, n3 = static_cast<std::int64_t>(path_l0) + 100;
    ModelSettings s = lattice(n1, n3, NeighbourPath::stencil, rot);
    const double l0 = s.l0, sig = 8.0 * l0, z0 = 50.0 * l0, L = path_l0 * l0;
    Operator op(s);
    const auto n = static_cast<std::size_t>(op.size());
    std::vector<double> u1(n, 0.0), u3(n, 0.0), v1(n, 0.0), v3(n, 0.0), a1(n), a3(n);
    for (std::size_t p = 0; p < n; ++p) {
        const double z = op.x3()[p] - z0, f = 1e-9 * std::exp(-z * z / (2 * sig * sig));
        (comp == 0 ? u1 : u3)[p] = f;
        (comp == 0 ? v1 : v3)[p] = c * z / (sig * sig) * f;  // -c f'
    }
    const double dt = 0.5 * stable_dt(s, 64).dt.dt_max;
    const std::vector<double>& u = comp == 0 ? u1 : u3;
    auto peak_depth = [&]() {
        const std::int64_t i = n1 / 2;
        std::int64_t kb = 1;
        for (std::int64_t k = 1; k < n3 - 1; ++k)
            if (u[k * n1 + i] > u[kb * n1 + i]) kb = k;
        const double fm = u[(kb - 1) * n1 + i], f0 = u[kb * n1 + i], fp = u[(kb + 1) * n1 + i];
        return op.x3()[kb * n1 + i] + 0.5 * l0 * (fm - fp) / (fm - 2 * f0 + fp);
    };
    double t = 0.0, z_prev = peak_depth();
    for (int step = 0; step < 100000; ++step) {
        op.acceleration(u1, u3, a1, a3);
        (void)symplectic_euler(dt, a1, a3, v1, v3, u1, u3);
        t += dt;
        const double z = peak_depth();
        if (z >= z0 + L) {
            const double t_cross = t - dt * (z - (z0 + L)) / (z - z_prev);  // linear in between
            return L / t_cross;
        }
        z_prev = z;
    }
    return NAN;
}

}  // namespace wave::mps::testing

