// Small helpers shared by the MPS test suites.
#pragma once

#include <algorithm>
#include <cmath>
#include <random>
#include <span>
#include <vector>

#include <cstdio>
#include <string>

#include <gtest/gtest.h>
#include <omp.h>

#include "mps/model.hpp"
#include "mps/solver.hpp"

namespace wave::mps::testing {

// The stable-dt prediction must hold to 2 %: dt_max = 0.99 dt_limit then stays safe, and a
// prediction further below the observed blow-up would waste steps.
inline constexpr double limit_prediction = 0.02;

// The long in-process loops run on one thread: this machine's 2 cores are shared, and a
// descheduled OpenMP thread stalls every barrier. The threaded kernels are exercised by
// StencilAndListAgree and by the executable's tests.
inline void one_thread() { omp_set_num_threads(1); }

inline Material steel() { return Material{7850.0, 282.7e9, 121.1e9, 282.7e9, 80.8e9}; }
inline Material cfrp() { return Material{1600.0, 125.5e9, 8.0e9, 15.1e9, 6.5e9}; }  // cfrp_plate's
// Isotropic lambda = mu (the spec's Fourier analysis): c_P = sqrt(3) c_S.
inline Material lambda_equals_mu() { return Material{1000.0, 3e9, 1e9, 3e9, 1e9}; }

inline ModelSettings lattice(std::int64_t n1, std::int64_t n3, NeighbourPath path,
                             Rotation rot = Rotation::polar, Material m = steel()) {
    ModelSettings s;
    s.n1 = n1, s.n3 = n3, s.l0 = 1e-4, s.path = path, s.rotation = rot, s.material = m;
    return s;
}

// The volume fraction v_p of every particle (1 but on the face lattice's faces and corners).
inline std::vector<double> volume_fractions(const Operator& op) {
    std::vector<double> v(static_cast<std::size_t>(op.size()), 1.0);
    const FaceVolumes& fv = op.volumes();
    for (std::size_t e = 0; e < fv.index.size(); ++e) v[fv.index[e]] = 1.0 - fv.deficit[e];
    return v;
}

inline double max_abs(std::span<const double> a) {
    double m = 0.0;
    for (double v : a) m = std::max(m, std::abs(v));
    return m;
}

inline void random_field(std::vector<double>& f, double amp, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> d(-amp, amp);
    for (double& v : f) v = d(rng);
}

// The time step at which a small random state of `op`'s lattice grows by 1e6 within 400 steps of
// the symplectic Euler loop, bisected (12 halvings) in [0.9, 1.1] x `predicted`; `bracketed` says
// whether the bracket held (stable at its bottom, blown up at its top).
struct ObservedBlowUp {
    double dt = 0.0;
    bool bracketed = false;
};

inline ObservedBlowUp observed_blow_up(Operator& op, double predicted) {
    const auto n = static_cast<std::size_t>(op.size());
    std::vector<double> u1(n), u3(n), v1(n), v3(n), a1(n), a3(n);
    auto blows_up = [&](double dt) {
        random_field(u1, 1e-10, 11), random_field(u3, 1e-10, 12);
        std::fill(v1.begin(), v1.end(), 0.0), std::fill(v3.begin(), v3.end(), 0.0);
        const double u0 = std::max(max_abs(u1), max_abs(u3));
        for (int step = 0; step < 400; ++step) {
            op.acceleration(u1, u3, a1, a3);
            (void)symplectic_euler(dt, a1, a3, v1, v3, u1, u3);
            if (!(std::max(max_abs(u1), max_abs(u3)) < 1e6 * u0)) return true;
        }
        return false;
    };
    double lo = 0.9 * predicted, hi = 1.1 * predicted;
    ObservedBlowUp out;
    out.bracketed = !blows_up(lo) && blows_up(hi);
    for (int it = 0; out.bracketed && it < 12; ++it) {
        const double mid = 0.5 * (lo + hi);
        (blows_up(mid) ? hi : lo) = mid;
    }
    out.dt = 0.5 * (lo + hi);
    return out;
}

// The stable-dt power iteration against the observed blow-up on the lattice of `s`: the bracket
// holds and the observed limit is within limit_prediction (2 %) of the predicted one (the seed's and the variants'
// PowerIterationMatchesObservedBlowUp).
inline void expect_predicted_limit_observed(const ModelSettings& s, const std::string& label) {
    const StableDtResult pred = stable_dt(s, 0);
    Operator op(s);
    const ObservedBlowUp blow = observed_blow_up(op, pred.dt.dt_limit);
    ASSERT_TRUE(blow.bracketed) << "no blow-up between 0.9 and 1.1 x the predicted limit";
    const double observed = blow.dt;
    const double cP = std::sqrt(s.material.C11 / s.material.rho);
    std::printf("[ info ] %s, %lldx%lld steel lattice: predicted dt_limit %.5f l0/c_P (%d iterations), "
                "observed blow-up at %.5f l0/c_P: ratio %.4f\n",
                label.c_str(), static_cast<long long>(s.n1), static_cast<long long>(s.n3),
                pred.dt.dt_limit * cP / s.l0, pred.dt.iterations, observed * cP / s.l0,
                observed / pred.dt.dt_limit);
    EXPECT_NEAR(observed / pred.dt.dt_limit, 1.0, limit_prediction);
}

}  // namespace wave::mps::testing
