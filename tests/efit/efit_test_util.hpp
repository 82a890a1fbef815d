// Small helpers shared by the EFIT tests.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "../results_support.hpp"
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

using wave::testing_support::attribute;
using wave::testing_support::trace;

// First time at which |u| crosses `fraction` of its peak over the record.
inline double onset(const wave::ReceiverTrace& t, double fraction) {
    double peak = 0.0;
    for (std::size_t i = 0; i < t.t.size(); ++i) peak = std::max(peak, std::hypot(t.u1[i], t.u3[i]));
    for (std::size_t i = 0; i < t.t.size(); ++i)
        if (std::hypot(t.u1[i], t.u3[i]) > fraction * peak) return t.t[i];
    return NAN;
}

}  // namespace efit::testing
