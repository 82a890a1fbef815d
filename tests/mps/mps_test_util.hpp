// Small helpers shared by the MPS test suites.
#pragma once

#include <algorithm>
#include <cmath>
#include <random>
#include <span>
#include <vector>

#include <omp.h>

#include "mps/model.hpp"

namespace wave::mps::testing {

// The long in-process loops run on one thread: this machine's 2 cores are shared, and a
// descheduled OpenMP thread stalls every barrier. The threaded kernels are exercised by
// StencilAndListAgree and by the executable's tests.
inline void one_thread() { omp_set_num_threads(1); }

inline Material steel() { return Material{7850.0, 282.7e9, 121.1e9, 282.7e9, 80.8e9}; }
// Isotropic lambda = mu (the spec's Fourier analysis): c_P = sqrt(3) c_S.
inline Material lambda_equals_mu() { return Material{1000.0, 3e9, 1e9, 3e9, 1e9}; }

inline ModelSettings lattice(std::int64_t n1, std::int64_t n3, NeighbourPath path,
                             Rotation rot = Rotation::polar, Material m = steel()) {
    ModelSettings s;
    s.n1 = n1, s.n3 = n3, s.l0 = 1e-4, s.path = path, s.rotation = rot, s.material = m;
    return s;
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

}  // namespace wave::mps::testing
