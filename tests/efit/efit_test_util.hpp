// Small helpers shared by the EFIT tests.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "efit/solver.hpp"
#include "wave/results.hpp"
#include "wave/scene.hpp"

namespace efit::testing {

inline std::string scene_file(const std::string& name) {
    return std::string(WAVE_SOURCE_DIR) + "/scenes/" + name;
}

inline wave::Results run_scene(const wave::Scene& s) {
    wave::RunContext ctx;
    ctx.quiet = true;
    return run_efit(s, ctx);
}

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

// First time at which |u| crosses `fraction` of its peak over the record.
inline double onset(const wave::ReceiverTrace& t, double fraction) {
    double peak = 0.0;
    for (std::size_t i = 0; i < t.t.size(); ++i) peak = std::max(peak, std::hypot(t.u1[i], t.u3[i]));
    for (std::size_t i = 0; i < t.t.size(); ++i)
        if (std::hypot(t.u1[i], t.u3[i]) > fraction * peak) return t.t[i];
    return NAN;
}

}  // namespace efit::testing
