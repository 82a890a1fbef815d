#include "wave/stable_dt.hpp"

#include "wave/progress.hpp"

#include <algorithm>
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

double largest_tridiagonal_eigenvalue(const std::vector<double>& alpha, const std::vector<double>& beta) {
    const std::size_t m = alpha.size();
    double lo = alpha[0], hi = alpha[0];
    for (std::size_t i = 0; i < m; ++i) {
        const double r = (i > 0 ? std::abs(beta[i - 1]) : 0.0) + (i + 1 < m ? std::abs(beta[i]) : 0.0);
        lo = std::min(lo, alpha[i] - r);
        hi = std::max(hi, alpha[i] + r);  // Gershgorin
    }
    // The count of eigenvalues below x is the number of negative pivots of T - x I.
    const auto below = [&](double x) {
        std::size_t count = 0;
        double d = 1.0;
        for (std::size_t i = 0; i < m; ++i) {
            const double b2 = i > 0 ? beta[i - 1] * beta[i - 1] : 0.0;
            d = alpha[i] - x - (i > 0 ? b2 / d : 0.0);
            if (d == 0.0) d = -1e-300 * (1.0 + std::abs(x));
            if (d < 0.0) ++count;
        }
        return count;
    };
    for (int it = 0; it < 200 && hi - lo > 1e-15 * std::abs(hi); ++it) {
        const double mid = 0.5 * (lo + hi);
        if (below(mid) == m) hi = mid; else lo = mid;
    }
    return hi;
}

StableDt estimate_stable_dt_lanczos(std::vector<double> start, const ApplyOperator& apply,
                                    const DotProduct& dot, const LanczosOptions& o) {
    const std::size_t n = start.size();
    std::vector<double> q = std::move(start), q_prev(n, 0.0), w(n, 0.0);
    const double norm = 1.0 / std::sqrt(dot(q, q));
    if (!std::isfinite(norm)) throw std::invalid_argument("estimate_stable_dt_lanczos: zero start vector");
    for (double& v : q) v *= norm;
    std::vector<double> alpha, beta, history;
    double lambda = 0.0, b = 0.0, rel_change = 0.0;
    int it = 0;
    for (; it < o.max_iterations; ++it) {
        check_interrupt();  // set-up of a large run must stop on SIGINT too
        apply(q, w);
        const double a = dot(q, w);
        // w - a q - b q_prev, evaluated left to right (as deal.II's Vector::add(a, V, b, W)).
        for (std::size_t i = 0; i < n; ++i) w[i] = w[i] + (-a) * q[i] + (-b) * q_prev[i];
        b = std::sqrt(dot(w, w));
        alpha.push_back(a);
        beta.push_back(b);
        lambda = largest_tridiagonal_eigenvalue(alpha, beta);
        history.push_back(lambda);
        if (history.size() > 10) {
            rel_change = std::abs(lambda - history[history.size() - 11]) / std::abs(lambda);
            if (rel_change < o.tolerance) {
                ++it;
                break;
            }
        }
        if (!(b > 1e-14 * std::abs(lambda))) {  // invariant subspace: T is exact
            ++it;
            break;
        }
        q_prev.swap(q);
        const double inv_b = 1.0 / b;
        for (std::size_t i = 0; i < n; ++i) q[i] = inv_b * w[i];
    }
    StableDt out = stable_dt_from_lambda(lambda, o.safety, it);
    out.rel_change = rel_change;
    out.method = "lanczos";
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
