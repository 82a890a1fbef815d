// Power-iteration stability limit and time-step planning (kernel tier unless named).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "tiers.hpp"
#include "wave/stable_dt.hpp"

namespace {
namespace tiers = wave::tiers;
// The spring chain's top eigenvalues lie close together (spacing ~ 1/n^2 relative), so the
// power iteration stopped at its 1e-9 tolerance is near omega_max, not at round-off of it.
constexpr double chain_power_iteration_accuracy = 1e-4;
// Two power iterations in different inner products (tolerance 1e-12 each) converge to the same
// lambda_max only to what their stopping tests leave.
constexpr double weighted_and_plain_agreement = 1e-6;
}  // namespace

// A chain of n masses m joined by springs k, both ends fixed: lambda_j = (4k/m) sin^2(j pi / (2(n+1))).
TEST(StableDt, SpringChainKnownOmegaMax) {
    const std::size_t n = 200;
    const double k = 3.0e5, m = 2.0;
    auto apply = [&](std::span<const double> x, std::span<double> y) {
        for (std::size_t i = 0; i < n; ++i) {
            const double left = i > 0 ? x[i - 1] : 0.0, right = i + 1 < n ? x[i + 1] : 0.0;
            y[i] = (k / m) * (2 * x[i] - left - right);
        }
    };
    const double omega = 2 * std::sqrt(k / m) * std::sin(n * std::numbers::pi / (2.0 * (n + 1)));
    wave::PowerIterationOptions o;
    o.tolerance = 1e-9;
    o.max_iterations = 20000;
    const wave::StableDt r = wave::estimate_stable_dt(n, apply, o);
    EXPECT_NEAR(r.omega_max, omega, chain_power_iteration_accuracy * omega);
    EXPECT_LE(r.omega_max, omega * (1 + tiers::kernel));  // the Rayleigh quotient never overshoots
    EXPECT_NEAR(r.dt_limit, 2.0 / r.omega_max, tiers::kernel * r.dt_limit);
    EXPECT_DOUBLE_EQ(r.dt_max, 0.99 * r.dt_limit);
}

// A weighted (mass) inner product: M^-1 K with unequal masses is not symmetric in the plain
// product; in the M product it is, and the Rayleigh quotient still converges.
TEST(StableDt, WeightedInnerProduct) {
    const std::size_t n = 64;
    std::vector<double> mass(n);
    for (std::size_t i = 0; i < n; ++i) mass[i] = 1.0 + 0.5 * static_cast<double>(i % 3);
    auto apply = [&](std::span<const double> x, std::span<double> y) {
        for (std::size_t i = 0; i < n; ++i) {
            const double left = i > 0 ? x[i - 1] : 0.0, right = i + 1 < n ? x[i + 1] : 0.0;
            y[i] = (2 * x[i] - left - right) / mass[i];
        }
    };
    // Reference: the plain power iteration with many more steps.
    wave::PowerIterationOptions o;
    o.weights = mass;
    o.tolerance = 1e-12;
    o.max_iterations = 50000;
    const double a = wave::estimate_stable_dt(n, apply, o).lambda_max;
    // Gershgorin bound: lambda <= max 4 / m_i = 4.
    EXPECT_LE(a, 4.0);
    EXPECT_GT(a, 2.5);
    o.weights.clear();
    const double b = wave::estimate_stable_dt(n, apply, o).lambda_max;
    EXPECT_NEAR(a, b, weighted_and_plain_agreement * a);
}

TEST(TimePlan, SnapshotsAndEndFallOnSteps) {
    const wave::TimePlan p = wave::plan_time_steps(9.1e-9, 0.5, 20e-6, {2e-6, 4e-6, 6e-6, 8e-6});
    EXPECT_LE(p.dt, 0.5 * 9.1e-9);
    EXPECT_GT(p.dt, 0.45 * 9.1e-9);
    EXPECT_NEAR(p.n_steps * p.dt, 20e-6, tiers::kernel * 20e-6);
    ASSERT_EQ(p.snapshot_steps.size(), 4u);
    for (int k = 0; k < 4; ++k) EXPECT_NEAR(p.snapshot_steps[k] * p.dt, 2e-6 * (k + 1), tiers::kernel * 2e-6 * (k + 1));
}

TEST(TimePlan, IncommensurateSnapshotTimesTakeTheNearestStep) {
    const wave::TimePlan p = wave::plan_time_steps(1e-8, 1.0, 1e-5, {3.33333333e-6});
    EXPECT_LE(p.dt, 1e-8);
    EXPECT_NEAR(p.n_steps * p.dt, 1e-5, tiers::kernel * 1e-5);
    EXPECT_NEAR(p.snapshot_steps[0] * p.dt, 3.33333333e-6, p.dt);
}
