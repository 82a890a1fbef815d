// mps_plane_wave: the arrival-time offset of a plane P wave from a full-width displacement source
// (the diagnostic behind the variants' boundary finding). A steel lattice wide enough that nothing from its side faces reaches the
// centre column; u3 at depth D on the centre column against the exact s(t - D / c_P); the best
// time shift (positive: the MPS is early) and the rel-L2 before and after removing it.
//   mps_plane_wave VARIANT row|face L0 COURANT DEPTH
// A shift that does not change with DEPTH but scales with L0 is an offset of the wave's origin
// (source / boundary treatment), not a phase-speed error.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <string>
#include <vector>

#include <omp.h>

#include "mps/model.hpp"
#include "mps/solver.hpp"

using namespace wave::mps;

int main(int argc, char** argv) {
    if (argc < 6) {
        std::fprintf(stderr, "usage: mps_plane_wave seed|corrected|lsmps|drp row|face L0 COURANT DEPTH\n");
        return 2;
    }
    omp_set_num_threads(1);
    ModelSettings s;
    try {
        s.variant = parse_variant(argv[1]);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "mps_plane_wave: %s\n", e.what());
        return 2;
    }
    const bool face = std::string(argv[2]) == "face";
    if (face && s.variant == Variant::seed) {
        std::fprintf(stderr, "mps_plane_wave: face: only with a variant\n");
        return 2;
    }
    s.l0 = std::atof(argv[3]);
    const double courant = std::atof(argv[4]), D = std::atof(argv[5]);
    s.material = wave::Material{7850.0, 282.7e9, 121.1e9, 282.7e9, 80.8e9};
    const double cP = std::sqrt(s.material.C11 / s.material.rho), T = 0.5e-6, tend = D / cP + 1.2 * T;
    // Half width: a disturbance from a side face (at most c_P) does not reach the centre by tend.
    s.n1 = 2 * static_cast<std::int64_t>((cP * tend + 10 * s.l0) / s.l0);
    s.n3 = static_cast<std::int64_t>((D + cP * 1.2 * T) / s.l0) + 20;
    Operator op(s);
    const auto n = static_cast<std::size_t>(op.size());
    std::vector<double> u1(n, 0), u3(n, 0), v1(n, 0), v3(n, 0), a1(n), a3(n);
    const double dt = courant * stable_dt(s, 96).dt.dt_max;
    auto src = [&](double t) { return (t <= 0 || t >= T) ? 0.0 : 0.25e-6 * (1 - std::cos(2 * std::numbers::pi * t / T)); };
    const std::int64_t ic = s.n1 / 2;
    const double kr = D / s.l0 - 0.5;
    const auto k0 = static_cast<std::int64_t>(std::floor(kr));
    const double fr = kr - static_cast<double>(k0);
    std::vector<double> tt, uu;
    for (std::int64_t step = 0; static_cast<double>(step) * dt < tend; ++step) {
        const double t = static_cast<double>(step) * dt;
        tt.push_back(t);
        uu.push_back((1 - fr) * u3[k0 * s.n1 + ic] + fr * u3[(k0 + 1) * s.n1 + ic]);
        op.acceleration(u1, u3, a1, a3);
        (void)symplectic_euler(dt, a1, a3, v1, v3, u1, u3);
        for (std::int64_t i = 0; i < s.n1; ++i)  // the solver's two source treatments (solver.cpp)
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
    double best = 0.0, ebest = err(0.0);
    for (double sh = -40e-9; sh <= 40e-9; sh += 0.1e-9)
        if (err(sh) < ebest) ebest = err(sh), best = sh;
    std::printf("%s %s l0 = %g m, courant %g, depth %g m (lattice %lld x %lld, dt %.3g ns): rel-L2 %.4f; best shift "
                "%+.2f ns = %+.3f l0/c_P (positive: early); rel-L2 after the shift %.4f\n",
                argv[1], face ? "face" : "row", s.l0, courant, D, static_cast<long long>(s.n1),
                static_cast<long long>(s.n3), dt * 1e9, err(0.0), best * 1e9, best * cP / s.l0, ebest);
    return 0;
}
