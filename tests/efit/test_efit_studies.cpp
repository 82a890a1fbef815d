// EFIT against analytic travel times (Christoffel) and its convergence order, on finer grids.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "../tiers.hpp"
#include "efit_test_util.hpp"
#include "wave/material.hpp"

namespace {

namespace tiers = wave::tiers;
using namespace efit::testing;

// The arrival is the first crossing of this fraction of the peak of |u|.
constexpr double onset_fraction = 0.01;
// A second-order scheme's observed order on three consecutive grids, within the spread that the
// pre-asymptotic terms still leave at these h.
constexpr double order_min = 1.8;
constexpr double order_max = 2.2;

// Tier: cross-method (analytic, tiers::cross_method). The P arrival at A, 25 mm below the patch centre (the nearest patch
// point), first crossing of 1 % of the peak of |u|, within 1 % of 25 mm / c_P. The block is the
// steel plate's neighbourhood of the source and A (no face echo arrives before 5 us), on the
// scene grid of steel_plate (0.05 mm).
TEST(EfitStudies, SteelPArrivalAtA) {
    const wave::Scene s = wave::parse_scene_file(scene_file("test/efit_steel_arrival.toml"));
    const wave::Results r = run_scene(s);
    const double c_p = std::sqrt(s.material.C11 / s.material.rho);
    const double expected = 0.025 / c_p;
    const double measured = onset(trace(r, "A"), onset_fraction);
    std::printf("steel P at A: onset %.5g s, 25 mm / c_P = %.5g s, relative %.3g\n", measured, expected,
                measured / expected - 1.0);
    EXPECT_NEAR(measured / expected, 1.0, tiers::cross_method);
}

// Tier: cross-method (analytic, tiers::cross_method). CFRP, fibres along x1: the qP front reaches x1 = 50 +- 30 mm (2.5 mm
// below the top face) at the Christoffel time, distance / (qP group speed along that ray); a
// narrow patch makes the source point-like to well within 1 %.
TEST(EfitStudies, CfrpQpFrontAlongTheFibres) {
    const wave::Scene s = wave::parse_scene_file(scene_file("test/efit_cfrp_front.toml"));
    const wave::Results r = run_scene(s);
    for (const char* name : {"R", "L", "R20"}) {
        const auto& tr = trace(r, name);
        const wave::Receiver* rc = nullptr;
        for (const auto& x : s.receivers)
            if (x.name == name) rc = &x;
        ASSERT_NE(rc, nullptr);
        const double d1 = rc->x1 - s.source.center, d3 = rc->x3;
        const double psi = std::atan2(d3, std::abs(d1));
        const double expected = std::hypot(d1, d3) / s.material.ray_group_speed(psi, wave::Mode::qP);
        const double measured = onset(tr, onset_fraction);
        std::printf("cfrp qP at %s (x1 = %.0f mm): onset %.5g s, Christoffel %.5g s, relative %.3g\n", name,
                    rc->x1 * 1e3, measured, expected, measured / expected - 1.0);
        EXPECT_NEAR(measured / expected, 1.0, tiers::cross_method) << name;
    }
}

// 4-point Lagrange interpolation of a uniformly sampled trace (error O(dt^4), negligible here).
double interpolate(const std::vector<double>& t, const std::vector<double>& u, double x) {
    const double dt = t[1] - t[0];
    const double s = (x - t[0]) / dt;
    auto i = static_cast<std::ptrdiff_t>(std::floor(s)) - 1;
    i = std::clamp<std::ptrdiff_t>(i, 0, static_cast<std::ptrdiff_t>(t.size()) - 4);
    double v = 0.0;
    for (int a = 0; a < 4; ++a) {
        double w = 1.0;
        for (int b = 0; b < 4; ++b)
            if (b != a) w *= (s - static_cast<double>(i + b)) / static_cast<double>(a - b);
        v += w * u[static_cast<std::size_t>(i + a)];
    }
    return v;
}

// Relative L2 error of the trace a against the reference b on the vector (u1, u3), on a's times.
double rel_l2(const wave::ReceiverTrace& a, const wave::ReceiverTrace& b) {
    double num = 0.0, den = 0.0;
    for (std::size_t i = 0; i < a.t.size(); ++i) {
        const double r1 = interpolate(b.t, b.u1, a.t[i]), r3 = interpolate(b.t, b.u3, a.t[i]);
        num += (a.u1[i] - r1) * (a.u1[i] - r1) + (a.u3[i] - r3) * (a.u3[i] - r3);
        den += r1 * r1 + r3 * r3;
    }
    return std::sqrt(num / den);
}

// Tier: convergence order (order_min 1.8 to order_max 2.2 for a second-order scheme). A smooth variant (Ricker 1 MHz, Hann-tapered
// patch) on a small steel block at h = 0.2, 0.1, 0.05 and 0.025 mm. The observed order of each
// three consecutive grids is log2(|u_h - u_h/2| / |u_h/2 - u_h/4|) (rel L2 on (u1, u3) at A and C):
// it needs no reference. The errors against the finest run are printed too; their slope is biased
// high at the finest grid, whose error against a reference only twice finer is (1 - 1/4) of its
// true error for a second-order scheme. The assertion is at A (an interior point, where the
// scheme's formal second order holds); C, 3 mm below the free top face, sees the Rayleigh wave, and its order is reported only:
// the half-cell velocity nodes on a free face have a first-order local truncation error, which
// shows there as an order drifting below 2 (1.91, then 1.80 on the finest triple when measured).
TEST(EfitStudies, SecondOrderConvergenceOnSmoothSource) {
    const wave::Scene base = wave::parse_scene_file(scene_file("test/efit_convergence.toml"));
    const std::vector<double> hs{0.2e-3, 0.1e-3, 0.05e-3, 0.025e-3};
    std::vector<wave::Results> runs;
    for (double h : hs) {
        wave::Scene s = base;
        s.efit.spacing = h;
        runs.push_back(run_scene(s));
    }
    for (const char* name : {"A", "C"}) {
        std::vector<double> diff;  // |u_h - u_h/2|, relative to |u_h/2|
        for (std::size_t k = 0; k + 1 < hs.size(); ++k) {
            diff.push_back(rel_l2(trace(runs[k], name), trace(runs[k + 1], name)));
            std::printf("receiver %s: h = %.3g mm, rel L2 vs h/2 %.4g, vs finest (%.3g mm) %.4g\n", name,
                        hs[k] * 1e3, diff.back(), hs.back() * 1e3,
                        rel_l2(trace(runs[k], name), trace(runs.back(), name)));
        }
        for (std::size_t k = 0; k + 1 < diff.size(); ++k) {
            const double order = std::log2(diff[k] / diff[k + 1]);
            std::printf("receiver %s: observed order on h = %.3g, %.3g, %.3g mm: %.3f\n", name, hs[k] * 1e3,
                        hs[k + 1] * 1e3, hs[k + 2] * 1e3, order);
            if (std::string(name) == "A") {
                EXPECT_GE(order, order_min) << name;
                EXPECT_LE(order, order_max) << name;
            }
        }
    }
}

}  // namespace
