// The central-difference update of the semi-discrete system M u'' + K u = f (formulation.md §4,
// §5): u^{n+1} = 2 u^n - u^{n-1} + dt^2 M^-1 (f^n - K u^n), a kernel over spans (no state, no I/O).
#pragma once

#include <cstddef>
#include <span>

namespace wave::fem {

struct StepSums {
    double strain = 0.0;   // 1/2 u^n . K u^n
    double kinetic = 0.0;  // 1/2 v^n . M v^n, v^n = (u^{n+1} - u^{n-1}) / (2 dt)
};

// `prev_to_next` holds u^{n-1} on entry and u^{n+1} on return (in place: each entry is read once
// and then written). `load` is f^n / f_scale (empty: no load). With `zero_ku`, K u^n is zeroed as
// it is read (the next step's K u is added into it: ElasticOperator::vmult_into_zero), which
// spares that step a pass over the vector. Threads over the entries.
inline StepSums central_difference_update(std::span<const double> u, std::span<double> ku,
                                          std::span<const double> mass,
                                          std::span<const double> inv_mass,
                                          std::span<const double> load, double f_scale, double dt,
                                          std::span<double> prev_to_next, int threads,
                                          bool zero_ku = false) {
    const std::size_t n = u.size();
    const double dt2 = dt * dt;
    const double kin = 0.125 / dt2;  // 1/2 m ((a - b) / (2 dt))^2 = m (a - b)^2 / (8 dt^2)
    const bool loaded = !load.empty();
    double strain = 0.0, kinetic = 0.0;
#pragma omp parallel for num_threads(threads) schedule(static) reduction(+ : strain, kinetic)
    for (std::size_t i = 0; i < n; ++i) {
        const double k = ku[i];
        if (zero_ku) ku[i] = 0.0;
        const double force = (loaded ? f_scale * load[i] : 0.0) - k;
        const double prev = prev_to_next[i];
        const double next = 2.0 * u[i] - prev + dt2 * inv_mass[i] * force;
        prev_to_next[i] = next;
        strain += u[i] * k;
        kinetic += mass[i] * (next - prev) * (next - prev);
    }
    return {0.5 * strain, kin * kinetic};
}

}  // namespace wave::fem
