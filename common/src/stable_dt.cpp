#include "wave/stable_dt.hpp"

#include "wave/progress.hpp"

#include <cmath>
#include <numeric>
#include <random>
#include <stdexcept>

namespace wave {

StableDt estimate_stable_dt(std::size_t n, const ApplyOperator& apply,
                            const PowerIterationOptions& o) {
    if (n == 0) throw std::invalid_argument("estimate_stable_dt: empty operator");
    std::vector<double> x(n), y(n);
    const bool weighted = !o.weights.empty();
    if (weighted && o.weights.size() != n)
        throw std::invalid_argument("estimate_stable_dt: weights have the wrong size");
    auto dot = [&](const std::vector<double>& a, const std::vector<double>& b) {
        double s = 0.0;
        if (weighted) {
            for (std::size_t i = 0; i < n; ++i) s += o.weights[i] * a[i] * b[i];
        } else {
            for (std::size_t i = 0; i < n; ++i) s += a[i] * b[i];
        }
        return s;
    };
    if (!o.start.empty()) {
        if (o.start.size() != n) throw std::invalid_argument("estimate_stable_dt: start size");
        x = o.start;
    } else {
        std::mt19937_64 rng(o.seed);
        std::uniform_real_distribution<double> u(-1.0, 1.0);
        for (double& v : x) v = u(rng);
    }
    double norm = std::sqrt(dot(x, x));
    if (!(norm > 0.0)) throw std::invalid_argument("estimate_stable_dt: zero start vector");
    for (double& v : x) v /= norm;

    StableDt r;
    std::vector<double> history;
    history.reserve(static_cast<std::size_t>(o.max_iterations));
    double lambda = 0.0;
    int it = 0;
    for (; it < o.max_iterations; ++it) {
        check_interrupt();  // set-up of a large run must stop on SIGINT too
        apply(x, y);
        lambda = dot(x, y);  // Rayleigh quotient, x normalised in the (weighted) norm
        history.push_back(lambda);
        norm = std::sqrt(dot(y, y));
        if (!(norm > 0.0) || !std::isfinite(norm)) break;
        for (std::size_t i = 0; i < n; ++i) x[i] = y[i] / norm;
        if (it >= o.min_iterations && it >= 10) {
            const double before = history[history.size() - 11];
            r.rel_change = std::abs(lambda - before) / std::abs(lambda);
            if (r.rel_change < o.tolerance) {
                ++it;
                break;
            }
        }
    }
    StableDt out = stable_dt_from_lambda(lambda, o.safety, it);
    out.rel_change = r.rel_change;
    return out;
}

StableDt stable_dt_from_lambda(double lambda, double safety, int iterations) {
    if (!(lambda > 0.0) || !std::isfinite(lambda))
        throw std::runtime_error("stable dt: the operator has no positive spectrum");
    StableDt r;
    r.lambda_max = lambda;
    r.omega_max = std::sqrt(lambda);
    r.dt_limit = 2.0 / r.omega_max;
    r.safety = safety;
    r.dt_max = safety * r.dt_limit;
    r.iterations = iterations;
    return r;
}

TimePlan plan_time_steps(double dt_max, double courant, double end,
                         const std::vector<double>& snapshot_times) {
    if (!(dt_max > 0.0) || !(courant > 0.0) || !(end > 0.0))
        throw std::invalid_argument("plan_time_steps: non-positive input");
    const double dt0 = courant * dt_max;
    TimePlan p;
    // Try a common step: every time as a whole number of quanta (0.1 ps), their gcd G, and
    // dt = G / ceil(G / dt0). Accept it when G itself is not far below dt0.
    const double q = 1e-13;
    auto quanta = [&](double t, std::int64_t& out) {
        const double k = t / q;
        out = static_cast<std::int64_t>(std::llround(k));
        return std::abs(k - static_cast<double>(out)) < 1e-6 * std::max(1.0, k) && k < 9e15;
    };
    std::int64_t g = 0, e = 0;
    bool ok = quanta(end, e);
    g = e;
    std::vector<std::int64_t> ks;
    for (double t : snapshot_times) {
        std::int64_t k = 0;
        ok = ok && quanta(t, k);
        ks.push_back(k);
        if (k > 0) g = std::gcd(g, k);
    }
    if (ok && g > 0 && static_cast<double>(g) * q >= 0.5 * dt0) {
        const auto m = static_cast<std::int64_t>(std::ceil(static_cast<double>(g) * q / dt0 - 1e-9));
        p.dt = static_cast<double>(g) * q / static_cast<double>(m);
        p.n_steps = (e / g) * m;
        for (std::int64_t k : ks) p.snapshot_steps.push_back((k / g) * m);
    } else {
        p.n_steps = static_cast<std::int64_t>(std::ceil(end / dt0 - 1e-9));
        p.dt = end / static_cast<double>(p.n_steps);
        for (double t : snapshot_times)
            p.snapshot_steps.push_back(static_cast<std::int64_t>(std::llround(t / p.dt)));
    }
    return p;
}

}  // namespace wave
