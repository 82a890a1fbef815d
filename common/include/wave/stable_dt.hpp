// Stability limit of an explicit scheme from its discrete operator (formulation.md §5):
// power iteration on the linearised operator A = M^-1 K gives omega_max^2 = lambda_max(A), and
// the central difference / leap-frog / symplectic Euler step is stable while dt omega_max < 2.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <span>
#include <vector>

namespace wave {

// y = A x. Must not keep references to x or y.
using ApplyOperator = std::function<void(std::span<const double> x, std::span<double> y)>;

struct PowerIterationOptions {
    int max_iterations = 3000;
    int min_iterations = 50;
    double tolerance = 1e-6;  // relative change of the Rayleigh quotient over 10 iterations
    // The predicted limit is 2/omega_max; power iteration approaches lambda_max from below, so the
    // limit it returns is multiplied by this safety factor (reported in every results file).
    double safety = 0.99;
    std::uint64_t seed = 12345;
    std::vector<double> start;   // optional start vector (e.g. a grid-scale mode)
    std::vector<double> weights; // optional inner-product weights (the diagonal mass M)
};

struct StableDt {
    double lambda_max = 0.0;  // estimated largest eigenvalue of M^-1 K (1/s^2)
    double omega_max = 0.0;   // sqrt(lambda_max)
    double dt_limit = 0.0;    // 2 / omega_max: the predicted blow-up threshold
    double safety = 1.0;
    double dt_max = 0.0;      // safety * dt_limit: what courant multiplies
    int iterations = 0;
    double rel_change = 0.0;  // last relative change of the estimate
    std::string method = "power_iteration";  // or "lanczos" (the FEM's distributed estimate)
};

[[nodiscard]] StableDt estimate_stable_dt(std::size_t n, const ApplyOperator& apply,
                                          const PowerIterationOptions& options = {});

// The inner product in which the operator is self-adjoint (e.g. the mass-weighted one), over
// this process's part of a distributed vector: the hook sums over the processes itself.
using DotProduct = std::function<double(std::span<const double> a, std::span<const double> b)>;

struct LanczosOptions {
    int max_iterations = 1000;
    // Relative growth of the top Ritz value over 10 iterations (it only grows, towards
    // lambda_max): 1e-8 leaves the estimate far inside the 1 % safety margin.
    double tolerance = 1e-8;
    double safety = 0.99;
};

// lambda_max of A (self-adjoint in `dot`) by the Lanczos recurrence from `start` (this process's
// part): its largest Ritz value (Sturm bisection on the tridiagonal matrix) approaches lambda_max
// from below like the power iteration's Rayleigh quotient, but far faster where the top of the
// spectrum is dense (the FEM's: the power iteration needed more than 3000 iterations for p = 1).
// Collective in a distributed run (every process calls it; `apply` and `dot` communicate).
[[nodiscard]] StableDt estimate_stable_dt_lanczos(std::vector<double> start, const ApplyOperator& apply,
                                                  const DotProduct& dot, const LanczosOptions& options = {});

// Largest eigenvalue of the symmetric tridiagonal matrix with alpha on the diagonal and beta
// beside it (beta[i] couples i and i + 1; a last extra entry is ignored), by Sturm-sequence
// bisection to 1e-15 relative.
[[nodiscard]] double largest_tridiagonal_eigenvalue(const std::vector<double>& alpha,
                                                    const std::vector<double>& beta);

// The limits that follow from an eigenvalue estimate lambda_max of M^-1 K. Throws
// std::runtime_error if lambda is not positive and finite; rel_change is left to the caller.
[[nodiscard]] StableDt stable_dt_from_lambda(double lambda, double safety, int iterations);

// dt = courant * dt_max, rounded down so that the end time and every snapshot time fall on a
// step (when the times share a common step not much below dt; otherwise snapshots take the
// nearest step).
struct TimePlan {
    double dt = 0.0;
    std::int64_t n_steps = 0;
    std::vector<std::int64_t> snapshot_steps;
};

[[nodiscard]] TimePlan plan_time_steps(double dt_max, double courant, double end,
                                       const std::vector<double>& snapshot_times);

}  // namespace wave
