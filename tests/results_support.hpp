// Helpers for the GoogleTest suites that run a solver in process and compare wave::Results.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <variant>

#include <gtest/gtest.h>

#include "wave/results.hpp"

namespace wave::testing_support {

inline const wave::ReceiverTrace& trace(const wave::Results& r, const std::string& name) {
    for (const auto& t : r.receivers)
        if (t.name == name) return t;
    throw std::runtime_error("no receiver " + name);
}

inline double attribute(const wave::Results& r, const std::string& key) {
    for (const auto& [k, v] : r.attributes)
        if (k == key) {
            if (const double* d = std::get_if<double>(&v)) return *d;
            if (const auto* i = std::get_if<std::int64_t>(&v)) return static_cast<double>(*i);
        }
    throw std::runtime_error("no attribute " + key);
}

// The worst difference of b from a: over each receiver of a (b's of the same name) and each
// snapshot, max |a - b| of (u1, u3) relative to a's max |u| there; over the energy history,
// max |E_a - E_b| relative to max E_a. Throws std::runtime_error when the two do not have the same
// receivers, sample counts, snapshots or energy samples, or when a's values are all zero.
struct ResultsDifference {
    double receivers = 0.0;
    double snapshots = 0.0;
    double energy = 0.0;
};

inline ResultsDifference results_difference(const wave::Results& a, const wave::Results& b) {
    const auto worst = [](const std::vector<double>& a1, const std::vector<double>& a3, const std::vector<double>& b1,
                          const std::vector<double>& b3, const std::string& what) {
        if (a1.size() != b1.size() || a3.size() != b3.size()) throw std::runtime_error(what + ": sizes differ");
        double scale = 0.0, err = 0.0;
        for (std::size_t i = 0; i < a1.size(); ++i) {
            scale = std::max({scale, std::abs(a1[i]), std::abs(a3[i])});
            err = std::max({err, std::abs(a1[i] - b1[i]), std::abs(a3[i] - b3[i])});
        }
        if (!(scale > 0.0)) throw std::runtime_error(what + ": all zero");
        return err / scale;
    };
    ResultsDifference d;
    for (const auto& t : a.receivers) {
        const auto& u = trace(b, t.name);
        d.receivers = std::max(d.receivers, worst(t.u1, t.u3, u.u1, u.u3, "receiver " + t.name));
    }
    if (a.snapshots.size() != b.snapshots.size()) throw std::runtime_error("snapshot counts differ");
    for (std::size_t k = 0; k < a.snapshots.size(); ++k)
        d.snapshots = std::max(d.snapshots, worst(a.snapshots[k].u1, a.snapshots[k].u3, b.snapshots[k].u1,
                                                  b.snapshots[k].u3, "snapshot " + std::to_string(k)));
    if (a.energy.t.size() != b.energy.t.size()) throw std::runtime_error("energy sample counts differ");
    double emax = 0.0, eerr = 0.0;
    for (std::size_t i = 0; i < a.energy.t.size(); ++i) {
        const double ea = a.energy.kinetic[i] + a.energy.strain[i];
        emax = std::max(emax, ea);
        eerr = std::max(eerr, std::abs(ea - b.energy.kinetic[i] - b.energy.strain[i]));
    }
    if (!a.energy.t.empty()) {
        if (!(emax > 0.0)) throw std::runtime_error("energy: all zero");
        d.energy = eerr / emax;
    }
    return d;
}

// The gtest expectations of "b is a, to tol": the same receivers, snapshots and energy samples
// (all present in a), each within tol of a's (results_difference); returns the differences.
inline ResultsDifference expect_same_results(const wave::Results& a, const wave::Results& b, double tol,
                                             const std::string& label) {
    EXPECT_EQ(a.receivers.size(), b.receivers.size()) << label;
    EXPECT_FALSE(a.snapshots.empty()) << label;
    EXPECT_FALSE(a.energy.t.empty()) << label;
    const ResultsDifference d = results_difference(a, b);
    EXPECT_LT(d.receivers, tol) << label << ": receivers";
    EXPECT_LT(d.snapshots, tol) << label << ": snapshots";
    EXPECT_LT(d.energy, tol) << label << ": energy";
    return d;
}

}  // namespace wave::testing_support
