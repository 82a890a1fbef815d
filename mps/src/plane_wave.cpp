#include "mps/plane_wave.hpp"

#include <cmath>
#include <numbers>
#include <vector>

#include "mps/solver.hpp"
#include "wave/cli.hpp"

namespace wave::mps {

PlaneWaveOffset plane_wave_offset(Variant variant, PlaneWaveSource source, double l0, double courant, double D,
                                  const wave::Material& material, Stabilisation stabilisation) {
    if (source != PlaneWaveSource::row && variant == Variant::seed)
        throw BadInput("plane wave: the face source and the face lattice need a variant");
    if (stabilisation == Stabilisation::axis && variant != Variant::drp)
        throw BadInput("plane wave: the axis moduli need the drp variant");
    ModelSettings s;
    s.variant = variant;
    s.stabilisation = stabilisation;
    s.l0 = l0;
    if (source == PlaneWaveSource::lattice) s.boundary = Boundary::face;
    s.material = material;
    const double cP = std::sqrt(s.material.C33 / s.material.rho), T = 0.5e-6, tend = D / cP + 1.2 * T;
    // Half width: a disturbance from a side face (at most the fastest speed, c_P along x1 or x3)
    // does not reach the centre by tend.
    const double c_fast = std::sqrt(std::max(s.material.C11, s.material.C33) / s.material.rho);
    s.n1 = 2 * static_cast<std::int64_t>((c_fast * tend + 10 * s.l0) / s.l0);
    s.n3 = static_cast<std::int64_t>((D + cP * 1.2 * T) / s.l0) + 20;
    Operator op(s);
    const auto n = static_cast<std::size_t>(op.size());
    std::vector<double> u1(n, 0), u3(n, 0), v1(n, 0), v3(n, 0), a1(n), a3(n);
    const double dt = courant * stable_dt(s, 96).dt.dt_max;
    auto src = [&](double t) { return (t <= 0 || t >= T) ? 0.0 : 0.25e-6 * (1 - std::cos(2 * std::numbers::pi * t / T)); };
    const std::int64_t ic = s.n1 / 2;
    const double kr = D / s.l0 - lattice_position(s.boundary, 0, 1.0);  // the row (fractional) at depth D
    const auto k0 = static_cast<std::int64_t>(std::floor(kr));
    const double fr = kr - static_cast<double>(k0);
    const bool face = source == PlaneWaveSource::face;
    std::vector<double> tt, uu;
    for (std::int64_t step = 0; static_cast<double>(step) * dt < tend; ++step) {
        const double t = static_cast<double>(step) * dt;
        tt.push_back(t);
        uu.push_back((1 - fr) * u3[k0 * s.n1 + ic] + fr * u3[(k0 + 1) * s.n1 + ic]);
        op.acceleration(u1, u3, a1, a3);
        (void)symplectic_euler(dt, a1, a3, v1, v3, u1, u3);
        for (std::int64_t i = 0; i < s.n1; ++i)  // the solver's source treatments (solver.cpp)
            u3[i] = face ? (src(t + dt) + 0.5 * u3[i + s.n1]) / 1.5 : src(t + dt);
    }
    auto err = [&](double sh) {
        double e = 0, r = 0;
        for (std::size_t q = 0; q < tt.size(); ++q) {
            const double ex = src(tt[q] - D / cP + sh);
            e += (uu[q] - ex) * (uu[q] - ex), r += ex * ex;
        }
        return std::sqrt(e / r);
    };
    PlaneWaveOffset out;
    double ebest = err(0.0);
    for (int q = -400; q <= 400; ++q) {  // shifts of -40 .. 40 ns by 0.1 ns
        const double sh = 0.1e-9 * q, e = err(sh);
        if (e < ebest) ebest = e, out.shift_s = sh;
    }
    out.shift_l0_cp = out.shift_s * cP / s.l0;
    out.rel_l2 = err(0.0);
    out.rel_l2_shifted = ebest;
    out.dt = dt;
    out.n1 = s.n1, out.n3 = s.n3;
    return out;
}

}  // namespace wave::mps
