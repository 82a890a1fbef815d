// Spatial convergence order of the FEM reference (slow: about a minute).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "../test_support.hpp"
#include "fem/fem_reference.hpp"
#include "mpi_environment.hpp"
#include "wave/results.hpp"
#include "wave/scene.hpp"

namespace {

using wave::testing_support::scene_path;

// The observed order between the two finest meshes lies within this of the formal p + 1 (the
// pre-asymptotic and reference errors that remain at these h).
constexpr double order_band = 0.3;

struct Trace {
    std::vector<double> u1, u3;
};

Trace run_at(const wave::Scene& base, int degree, double h, double dt) {
    wave::Scene s = base;
    s.fem.degree = degree;
    s.fem.cell_size = h;
    wave::RunContext ctx;
    ctx.threads = 1;
    ctx.quiet = true;
    wave::fem::RunOptions o;
    o.dt_override = dt;
    const wave::Results r = wave::fem::run(s, ctx, o);
    return {r.receivers.at(0).u1, r.receivers.at(0).u3};
}

double rel_l2(const Trace& a, const Trace& ref) {
    double num = 0.0, den = 0.0;
    for (std::size_t i = 0; i < ref.u1.size(); ++i) {
        num += std::pow(a.u1[i] - ref.u1[i], 2) + std::pow(a.u3[i] - ref.u3[i], 2);
        den += ref.u1[i] * ref.u1[i] + ref.u3[i] * ref.u3[i];
    }
    return std::sqrt(num / den);
}

// Tier: analytic order (observed within order_band = 0.3 of p + 1). The smooth variant (Ricker, Hann patch,
// as a normal traction: see the scene for why not the displacement patch)
// at A, a point off the nodes, against a p = 6 run on h = 0.4 mm (node spacing 0.067 mm, order 7).
// Every run takes the same time step (courant 0.25 of the reference's limit), so the central
// difference's O(dt^2) error is common to all and cancels in the differences: what remains is the
// spatial error, of order p + 1 in the displacement at a point.
TEST(FemStudies, SpatialConvergenceOrderIsPPlusOne) {
    const wave::Scene base = wave::parse_scene_file(scene_path("test/fem_convergence.toml").string());
    wave::Scene ref_scene = base;
    ref_scene.fem.degree = 6;
    ref_scene.fem.cell_size = 0.4e-3;
    const double dt = 0.25 * wave::fem::stable_dt(ref_scene).dt_max;
    const Trace ref = run_at(base, 6, 0.4e-3, dt);
    struct Case {
        int p;
        std::vector<double> h;
    };
    for (const Case& c : {Case{1, {0.2e-3, 0.1e-3, 0.05e-3}}, Case{2, {0.4e-3, 0.2e-3, 0.1e-3}}}) {
        std::vector<double> err;
        for (double h : c.h) err.push_back(rel_l2(run_at(base, c.p, h, dt), ref));
        for (std::size_t i = 0; i < err.size(); ++i)
            std::printf("p = %d  h = %.3g mm  rel_l2 = %.4e%s\n", c.p, c.h[i] * 1e3, err[i],
                        i ? "" : "");
        for (std::size_t i = 1; i < err.size(); ++i)
            std::printf("p = %d  observed order %.3f (h = %.3g -> %.3g mm)\n", c.p,
                        std::log(err[i - 1] / err[i]) / std::log(c.h[i - 1] / c.h[i]), c.h[i - 1] * 1e3,
                        c.h[i] * 1e3);
        const double order = std::log(err[1] / err[2]) / std::log(c.h[1] / c.h[2]);
        EXPECT_NEAR(order, c.p + 1.0, order_band) << "p = " << c.p;
    }
}

}  // namespace
