// EFIT kernels on small grids: exact identities of the discrete operator, and the stability limit
// against the staggered grid's dispersion relation.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <span>
#include <string>
#include <vector>

#include <omp.h>

#include "efit/kernels.hpp"
#include "efit/solver.hpp"
#include "../tiers.hpp"
#include "wave/material.hpp"

namespace {

namespace tiers = wave::tiers;
using efit::Layout;
using efit::Stiffness;

// The power iteration's stopping test leaves its limit this close (relative) above the bound it
// approaches from below.
constexpr double power_iteration_convergence = 1e-3;
// symbol_dt_limit samples the dispersion relation on a 401 x 401 grid of [0, pi]^2: its maximum
// can fall short of the true one, and the bound exceed the true limit, by this fraction.
constexpr double symbol_sampling_slack = 1e-6;

struct Fields {
    explicit Fields(const Layout& g)
        : t11(static_cast<std::size_t>(g.normal_size())), t33(t11.size()),
          t13(static_cast<std::size_t>(g.shear_size())), v1(static_cast<std::size_t>(g.v1_size())),
          v3(static_cast<std::size_t>(g.v3_size())) {}
    std::vector<double> t11, t33, t13, v1, v3;
};

// Random stresses (~1e6 Pa) and velocities (~1e-3 m/s) on every node, zero T13 on the faces.
Fields random_fields(const Layout& g, unsigned seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    Fields f(g);
    for (auto* v : {&f.t11, &f.t33, &f.v1, &f.v3})
        for (double& x : *v) x = u(rng) * (v == &f.v1 || v == &f.v3 ? 1e-3 : 1e6);
    for (std::int64_t k = 1; k < g.n3; ++k)
        for (std::int64_t i = 1; i < g.n1; ++i) f.t13[static_cast<std::size_t>(k * (g.n1 + 1) + i)] = 1e6 * u(rng);
    return f;
}

const Stiffness cfrp{125.5e9, 8.0e9, 15.1e9, 6.5e9};
constexpr double rho_cfrp = 1600.0;

// Tier: kernel identity (tiers::kernel). A linear velocity field v1 = a x1 + b x3, v3 = c x1 + d x3 has
// exact centred differences, so one stress update gives T11 = dt (C11 a + C13 d),
// T33 = dt (C13 a + C33 d) in every cell and T13 = dt C55 (b + c) at every interior corner
// (zero on the faces: they are stress-free by construction).
TEST(EfitKernels, LinearVelocityGivesExactStrainRates) {
    const Layout g{7, 5};
    const double h = 0.3, dt = 0.01, a = 0.7, b = -0.4, c = 0.25, d = 1.3;
    Fields f(g);
    for (std::int64_t k = 0; k < g.n3; ++k)
        for (std::int64_t i = 0; i <= g.n1; ++i)
            f.v1[static_cast<std::size_t>(k * (g.n1 + 1) + i)] = a * i * h + b * (k + 0.5) * h;
    for (std::int64_t k = 0; k <= g.n3; ++k)
        for (std::int64_t i = 0; i < g.n1; ++i)
            f.v3[static_cast<std::size_t>(k * g.n1 + i)] = c * (i + 0.5) * h + d * k * h;
    const Stiffness s{3.0, 1.0, 2.0, 0.5};
    (void)efit::update_stress(g, s, dt / h, f.v1, f.v3, f.t11, f.t33, f.t13, false);
    for (std::size_t q = 0; q < f.t11.size(); ++q) {
        EXPECT_NEAR(f.t11[q], dt * (s.C11 * a + s.C13 * d), tiers::kernel);
        EXPECT_NEAR(f.t33[q], dt * (s.C13 * a + s.C33 * d), tiers::kernel);
    }
    for (std::int64_t k = 0; k <= g.n3; ++k)
        for (std::int64_t i = 0; i <= g.n1; ++i) {
            const bool face = i == 0 || i == g.n1 || k == 0 || k == g.n3;
            EXPECT_NEAR(f.t13[static_cast<std::size_t>(k * (g.n1 + 1) + i)],
                        face ? 0.0 : dt * s.C55 * (b + c), tiers::kernel);
        }
}

// Tier: kernel identity (tiers::kernel). With all faces free (zero stress outside, T13 = 0 on the
// faces) the nodal forces of any stress field telescope to zero: one velocity update from rest
// conserves total momentum sum(m v) = 0, with m = rho h^2 (half on the faces).
TEST(EfitKernels, FreeBodyConservesMomentum) {
    const Layout g{9, 6};
    const double h = 1e-3, rho = 7850.0, dt = 1e-7;
    Fields f(g);
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-1e6, 1e6);
    for (double& x : f.t11) x = u(rng);
    for (double& x : f.t33) x = u(rng);
    for (std::int64_t k = 1; k < g.n3; ++k)
        for (std::int64_t i = 1; i < g.n1; ++i) f.t13[static_cast<std::size_t>(k * (g.n1 + 1) + i)] = u(rng);
    (void)efit::update_velocity(g, dt / (rho * h), f.t11, f.t33, f.t13, efit::TopBoundary{}, f.v1,
                                f.v3, false);
    double p1 = 0.0, p3 = 0.0, scale = 0.0;
    for (std::int64_t k = 0; k < g.n3; ++k)
        for (std::int64_t i = 0; i <= g.n1; ++i) {
            const double w = (i == 0 || i == g.n1) ? 0.5 : 1.0;
            const double v = f.v1[static_cast<std::size_t>(k * (g.n1 + 1) + i)];
            p1 += w * v;
            scale += std::abs(w * v);
        }
    for (std::int64_t k = 0; k <= g.n3; ++k)
        for (std::int64_t i = 0; i < g.n1; ++i) {
            const double w = (k == 0 || k == g.n3) ? 0.5 : 1.0;
            const double v = f.v3[static_cast<std::size_t>(k * g.n1 + i)];
            p3 += w * v;
            scale += std::abs(w * v);
        }
    EXPECT_LT(std::abs(p1) / scale, tiers::kernel);
    EXPECT_LT(std::abs(p3) / scale, tiers::kernel);
}

// Tier: kernel identity (tiers::kernel). An applied normal stress sigma33 = -p on top-face nodes is a
// force p h per node (per unit thickness) pointing into the body (+x3): from rest and zero
// stress, one update gives sum(m v3) = dt h sum(p), and nothing else moves.
TEST(EfitKernels, TractionIsForceIntoTheBody) {
    const Layout g{8, 4};
    const double h = 1e-3, rho = 1600.0, dt = 1e-8;
    Fields f(g);
    const std::vector<double> sigma{-2e5, -3e5, -1e5};  // p = 2, 3, 1 x 1e5 Pa
    efit::TopBoundary top;
    top.begin = 3;
    top.sigma33 = sigma;
    (void)efit::update_velocity(g, dt / (rho * h), f.t11, f.t33, f.t13, top, f.v1, f.v3, false);
    double momentum = 0.0;
    for (std::int64_t i = 0; i < g.n1; ++i) {
        const double v = f.v3[static_cast<std::size_t>(i)];
        if (i >= 3 && i < 6) {
            EXPECT_GT(v, 0.0);
        } else {
            EXPECT_EQ(v, 0.0);
        }
        momentum += rho * h * h * 0.5 * v;
    }
    for (std::size_t q = static_cast<std::size_t>(g.n1); q < f.v3.size(); ++q) EXPECT_EQ(f.v3[q], 0.0);
    for (double v : f.v1) EXPECT_EQ(v, 0.0);
    EXPECT_NEAR(momentum / (dt * h * 6e5), 1.0, tiers::kernel);
}

// Tier: kernel identity. Hard-source nodes take the prescribed velocity whatever the stress.
TEST(EfitKernels, HardSourceOverwritesPatchNodes) {
    const Layout g{6, 3};
    Fields f(g);
    std::fill(f.t33.begin(), f.t33.end(), 1e6);
    const std::vector<double> hard{0.25, 0.5};
    efit::TopBoundary top;
    top.begin = 2;
    top.hard_v3 = hard;
    (void)efit::update_velocity(g, 1e-9, f.t11, f.t33, f.t13, top, f.v1, f.v3, false);
    EXPECT_EQ(f.v3[2], 0.25);
    EXPECT_EQ(f.v3[3], 0.5);
    EXPECT_NE(f.v3[1], 0.0);
}

// Tier: kernel identity (bitwise). The fused sweep gives exactly the fields of update_velocity
// followed by update_stress, for 1, 2 and 3 threads (blocks of one, two and many rows; the grids
// have >= 2^15 cells, the kernels' threshold for going parallel), with a hard source and with a
// traction on the top face.
TEST(EfitKernels, FusedStepEqualsTwoKernels) {
    const Stiffness s{125.5e9, 8.0e9, 15.1e9, 6.5e9};
    const double h = 1e-4, rho = 1600.0, dt = 5e-9;
    for (const Layout g : {Layout{16384, 2}, Layout{4096, 8}, Layout{300, 110}, Layout{13, 5}}) {
        const Fields start = random_fields(g, 3);
        const std::vector<double> values{0.3e-3, -0.2e-3, 0.1e-3};
        for (int kind = 0; kind < 2; ++kind) {
            efit::TopBoundary top;
            top.begin = 4;
            if (kind == 0) top.hard_v3 = values;
            else top.sigma33 = values;
            for (int threads : {1, 2, 3}) {
                omp_set_num_threads(threads);
                Fields a = start, b = start;
                const efit::VelocitySums va =
                    efit::update_velocity(g, dt / (rho * h), a.t11, a.t33, a.t13, top, a.v1, a.v3, true);
                const double ea = efit::update_stress(g, s, dt / h, a.v1, a.v3, a.t11, a.t33, a.t13, true);
                std::vector<double> row_sums(static_cast<std::size_t>(efit::row_sums_size(g)));
                const efit::StepSums sb = efit::leapfrog_step(g, s, dt / h, dt / (rho * h), top, b.t11, b.t33,
                                                              b.t13, b.v1, b.v3, true, true, row_sums);
                EXPECT_EQ(a.t11, b.t11);
                EXPECT_EQ(a.t33, b.t33);
                EXPECT_EQ(a.t13, b.t13);
                EXPECT_EQ(a.v1, b.v1);
                EXPECT_EQ(a.v3, b.v3);
                EXPECT_NEAR(sb.strain / ea, 1.0, tiers::kernel);
                EXPECT_NEAR(sb.velocity.old_dot_new / va.old_dot_new, 1.0, tiers::kernel);
                EXPECT_NEAR(sb.velocity.new_sq / va.new_sq, 1.0, tiers::kernel);
            }
        }
    }
    omp_set_num_threads(omp_get_num_procs());
}

// Tier: kernel identity (bitwise). leapfrog_block's steps are leapfrog_step's, bit for bit: the
// fields after the block and each step's sums, for blocks of 1, 2, 5 and 16 steps (each step with
// its own source values, the sums asked for on some), on 1, 2 and 3 threads, at the middle split,
// at a split next to each face and at an invalid one (one thread then sweeps everything), with a
// hard source and with a traction. The hook is called once per velocity row and step, for each
// row in step order.
TEST(EfitKernels, BlockEqualsSteps) {
    const Stiffness s{125.5e9, 8.0e9, 15.1e9, 6.5e9};
    const double h = 1e-4, rho = 1600.0, dt = 5e-9;
    struct HookLog {
        std::vector<std::int64_t> calls;  // [row]: calls so far
        std::vector<std::int64_t> last;   // [row]: last step seen
        std::vector<char> out_of_order;   // [row]
        static void record(void* self, std::int64_t step, std::int64_t k) {
            auto& me = *static_cast<HookLog*>(self);
            const auto r = static_cast<std::size_t>(k);
            if (step != me.last[r] + 1) me.out_of_order[r] = 1;  // each row: steps 0, 1, 2, ...
            me.last[r] = step;
            ++me.calls[r];
        }
    };
    for (const Layout g : {Layout{4096, 12}, Layout{300, 110}, Layout{13, 5}}) {
        const Fields start = random_fields(g, 5);
        for (int kind = 0; kind < 2; ++kind)
            for (std::int64_t m : {1, 2, 5, 16})
                for (std::int64_t split : {g.n3 / 2, std::int64_t{1}, g.n3 - 2, std::int64_t{0}})
                    for (int threads : {1, 2, 3}) {
                        omp_set_num_threads(threads);
                        std::vector<std::vector<double>> values;
                        std::vector<efit::BlockStep> steps(static_cast<std::size_t>(m));
                        for (std::int64_t i = 0; i < m; ++i) {
                            values.push_back({0.3e-3 * (1.0 + 0.1 * i), -0.2e-3, 0.1e-3 / (1.0 + i)});
                        }
                        for (std::int64_t i = 0; i < m; ++i) {
                            efit::BlockStep& st = steps[static_cast<std::size_t>(i)];
                            st.top.begin = 4;
                            if (kind == 0) st.top.hard_v3 = values[static_cast<std::size_t>(i)];
                            else st.top.sigma33 = values[static_cast<std::size_t>(i)];
                            st.want_sums = i % 3 == 0;
                            st.want_energy = i % 2 == 1;
                        }
                        Fields a = start, b = start;
                        const auto rs = static_cast<std::size_t>(efit::row_sums_size(g));
                        std::vector<double> row_sums(rs * static_cast<std::size_t>(m));
                        std::vector<efit::StepSums> expected, got(static_cast<std::size_t>(m));
                        for (const efit::BlockStep& st : steps)
                            expected.push_back(efit::leapfrog_step(g, s, dt / h, dt / (rho * h), st.top, a.t11, a.t33,
                                                                   a.t13, a.v1, a.v3, st.want_sums, st.want_energy,
                                                                   std::span(row_sums).first(rs)));
                        HookLog log{std::vector<std::int64_t>(static_cast<std::size_t>(g.n3 + 1), 0),
                                    std::vector<std::int64_t>(static_cast<std::size_t>(g.n3 + 1), -1),
                                    std::vector<char>(static_cast<std::size_t>(g.n3 + 1), 0)};
                        efit::leapfrog_block(g, s, dt / h, dt / (rho * h), steps, b.t11, b.t33, b.t13, b.v1, b.v3,
                                             efit::RowHook{&HookLog::record, &log}, row_sums, got, split);
                        const std::string what = std::to_string(g.n1) + " x " + std::to_string(g.n3) + ", m " +
                                                 std::to_string(m) + ", split " + std::to_string(split) + ", " +
                                                 std::to_string(threads) + " threads, kind " + std::to_string(kind);
                        EXPECT_EQ(a.t11, b.t11) << what;
                        EXPECT_EQ(a.t33, b.t33) << what;
                        EXPECT_EQ(a.t13, b.t13) << what;
                        EXPECT_EQ(a.v1, b.v1) << what;
                        EXPECT_EQ(a.v3, b.v3) << what;
                        for (std::size_t i = 0; i < steps.size(); ++i) {
                            EXPECT_EQ(expected[i].velocity.old_dot_new, got[i].velocity.old_dot_new) << what;
                            EXPECT_EQ(expected[i].velocity.new_sq, got[i].velocity.new_sq) << what;
                            EXPECT_EQ(expected[i].strain, got[i].strain) << what;
                            if (steps[i].want_energy) {
                                EXPECT_GT(got[i].strain, 0.0) << what;
                            }
                        }
                        EXPECT_EQ(std::count(log.out_of_order.begin(), log.out_of_order.end(), 1), 0) << what;
                        EXPECT_EQ(std::count(log.calls.begin(), log.calls.end(), m),
                                  static_cast<std::ptrdiff_t>(log.calls.size())) << what;
                    }
    }
    omp_set_num_threads(omp_get_num_procs());
}

// The staggered grid's dispersion relation: rho omega^2 = eig of the Christoffel matrix with
// n_j replaced by a_j = (2/h) sin(theta_j / 2); its maximum over theta bounds the spectrum of the
// bounded free-face grid (whose modes are mirror-symmetric modes of a larger periodic grid).
double symbol_dt_limit(const Stiffness& c, double rho, double h) {
    double w2 = 0.0;
    const int n = 400;
    for (int p = 0; p <= n; ++p)
        for (int q = 0; q <= n; ++q) {
            const double a1 = 2.0 / h * std::sin(0.5 * std::numbers::pi * p / n);
            const double a3 = 2.0 / h * std::sin(0.5 * std::numbers::pi * q / n);
            const double g11 = c.C11 * a1 * a1 + c.C55 * a3 * a3;
            const double g33 = c.C55 * a1 * a1 + c.C33 * a3 * a3;
            const double g13 = (c.C13 + c.C55) * a1 * a3;
            const double lmax = 0.5 * (g11 + g33) + std::sqrt(0.25 * (g11 - g33) * (g11 - g33) + g13 * g13);
            w2 = std::max(w2, lmax / rho);
        }
    return 2.0 / std::sqrt(w2);
}

// Tier: power_iteration_convergence (1e-3). Isotropic steel: the classical
// limit dt = h / (c_P sqrt 2); power iteration approaches lambda_max from below, so the estimate
// may only exceed the bound, never fall short of it.
TEST(EfitStableDt, SteelMatchesClassicalLimit) {
    const Stiffness steel{282.7e9, 121.1e9, 282.7e9, 80.8e9};
    const double rho = 7850.0, h = 0.25e-3;
    const wave::StableDt s = efit::estimate_efit_stable_dt(Layout{120, 60}, steel, rho, h);
    const double bound = h / (std::sqrt(steel.C11 / rho) * std::sqrt(2.0));
    std::printf("steel: dt_limit %.8g s, h/(c_P sqrt 2) %.8g s, ratio - 1 = %.3g, %d iterations\n",
                s.dt_limit, bound, s.dt_limit / bound - 1.0, s.iterations);
    EXPECT_GE(s.dt_limit / bound, 1.0 - tiers::kernel);
    EXPECT_LT(s.dt_limit / bound - 1.0, power_iteration_convergence);
    EXPECT_NEAR(s.dt_max, s.safety * s.dt_limit, tiers::kernel * s.dt_max);
}

// Tier: power_iteration_convergence (1e-3). Orthotropic CFRP: the limit from the dispersion relation's maximum.
TEST(EfitStableDt, CfrpMatchesDispersionRelation) {
    const double h = 0.25e-3;
    const wave::StableDt s = efit::estimate_efit_stable_dt(Layout{100, 70}, cfrp, rho_cfrp, h);
    const double bound = symbol_dt_limit(cfrp, rho_cfrp, h);
    std::printf("cfrp: dt_limit %.8g s, dispersion relation %.8g s, ratio - 1 = %.3g, %d iterations\n",
                s.dt_limit, bound, s.dt_limit / bound - 1.0, s.iterations);
    EXPECT_GE(s.dt_limit / bound, 1.0 - symbol_sampling_slack);
    EXPECT_LT(s.dt_limit / bound - 1.0, power_iteration_convergence);
}

// Materials whose Gamma13 = C13 + C55 is positive, zero and negative (all positive definite).
struct NamedStiffness {
    const char* name;
    Stiffness c;
    double rho;
};
const NamedStiffness stability_materials[] = {
    {"steel", {282.7e9, 121.1e9, 282.7e9, 80.8e9}, 7850.0},
    {"cfrp", cfrp, rho_cfrp},
    {"C13 = -C55", {20e9, -5e9, 30e9, 5e9}, 2000.0},
    {"C13 + C55 < 0", {40e9, -12e9, 25e9, 4e9}, 3000.0},
};

// Tier: kernel identity (1e-12). The closed form a run uses is the maximum of the sampled
// dispersion relation, which includes theta = (pi, pi) where the maximum lies for every sign of
// C13 + C55 (efit/solver.hpp).
TEST(EfitStableDt, ClosedFormIsTheDispersionRelationsMaximum) {
    const double h = 0.1e-3;
    for (const auto& m : stability_materials) {
        const wave::StableDt s = efit::homogeneous_grid_stable_dt(m.c, m.rho, h);
        EXPECT_NEAR(s.dt_limit / symbol_dt_limit(m.c, m.rho, h), 1.0, tiers::kernel) << m.name;
        EXPECT_NEAR(s.dt_max, 0.99 * s.dt_limit, tiers::kernel * s.dt_max) << m.name;
        EXPECT_EQ(s.method, "homogeneous_grid_exact");
    }
}

// Tier: power_iteration_convergence (1e-3). The closed form errs on the safe side of the bounded
// grid's own limit, the power iteration's (which approaches lambda_max from below, so its dt_limit
// lies at or above the grid's): on grids with free faces, and with the mirror plane of --mirror-x1,
// the closed form's dt_limit is never above the power iteration's and at most 1e-3 below it.
TEST(EfitStableDt, ClosedFormErrsOnTheSafeSideOfTheBoundedGrid) {
    const double h = 0.25e-3;
    for (const auto& m : stability_materials)
        for (bool mirror : {false, true}) {
            Layout g{90, 50};
            g.mirror_x0 = mirror;
            const wave::StableDt exact = efit::homogeneous_grid_stable_dt(m.c, m.rho, h);
            const wave::StableDt pi = efit::estimate_efit_stable_dt(g, m.c, m.rho, h);
            std::printf("%s%s: power iteration / closed form - 1 = %.3g (%d iterations)\n", m.name,
                        mirror ? ", mirror" : "", pi.dt_limit / exact.dt_limit - 1.0, pi.iterations);
            EXPECT_LE(exact.dt_limit, pi.dt_limit * (1.0 + tiers::kernel)) << m.name;
            EXPECT_LT(pi.dt_limit / exact.dt_limit - 1.0, power_iteration_convergence) << m.name;
        }
}

// Tier: kernel identity. The face stencil reproduces linear fields exactly, also in the half cell
// between the outermost nodes and a face (where RegularGrid::stencil would clamp).
TEST(EfitSampling, FaceStencilIsExactForLinearFields) {
    const wave::RegularGrid grid{0.0, 0.5, 1.0, 1.0, 6, 4};  // like the v1 grid of 5 x 4 cells
    std::vector<double> f(24);
    for (int k = 0; k < 4; ++k)
        for (int i = 0; i < 6; ++i) f[static_cast<std::size_t>(k * 6 + i)] = 2.0 + 0.3 * i - 0.7 * (0.5 + k);
    for (double x3 : {0.0, 0.2, 1.7, 3.9, 4.0})
        for (double x1 : {0.0, 2.4, 5.0}) {
            const wave::BilinearStencil s = efit::face_stencil(grid, x1, x3);
            EXPECT_NEAR(s.apply(f), 2.0 + 0.3 * x1 - 0.7 * x3, tiers::kernel) << x1 << " " << x3;
        }
}

}  // namespace
