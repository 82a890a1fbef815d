// The patch-edge springs (mps/patch_edge.hpp): the role rule (kernel tier: exact arithmetic), the
// calibration's law and its independence of the model it was made on (cross-method tier: a
// measured property of the lattice, ~1e-2), and the solver's use of them.
#include <gtest/gtest.h>

#include <cmath>

#include "../tiers.hpp"
#include "mps/patch_edge.hpp"
#include "mps/solver.hpp"

namespace {

using namespace wave::mps;

// Thresholds of single tests, with their reasons:
// The edge fraction a calibrated spring gives on another model (patch 20 l0 instead of 12, a pulse
// 1.5x longer, a larger lattice) is 1/2 within this: the edge is an O(l0) inner problem, so its
// fraction does not depend on the outer problem beyond the model's own O(l0 / b) terms (measured:
// 0.5024 on the steel scene at 0.05 mm with k0 from the scene at 0.1 mm).
constexpr double other_model_fraction = 0.02;
// The series law e = k / (k + k0) (measured to 1 % in k0 over e = 0.29 ... 0.76 on steel): a spring
// of k0 / 3 (e = 1/4 by the law) within this of it.
constexpr double series_law_fraction = 0.03;

ModelSettings model(Boundary b, wave::Material m) {
    ModelSettings s;
    s.variant = Variant::drp;
    s.boundary = b;
    s.l0 = 1e-4;
    s.material = m;
    return s;
}
const wave::Material steel{7850.0, 282.7e9, 121.1e9, 282.7e9, 80.8e9};
const wave::Material cfrp{1600.0, 125.5e9, 8.0e9, 15.1e9, 6.5e9};

TEST(MpsPatchEdge, RoleRule) {  // kernel tier: the rule's arithmetic
    const double l0 = 1e-4, c = 0.05, b = 0.0025;
    EXPECT_EQ(patch_edge_role(c, c, b, l0).kind, PatchEdgeRole::prescribed);
    EXPECT_EQ(patch_edge_role(c + b - 0.5 * l0, c, b, l0).kind, PatchEdgeRole::prescribed);
    const PatchEdgeRole on = patch_edge_role(c + b, c, b, l0);
    EXPECT_EQ(on.kind, PatchEdgeRole::spring);
    EXPECT_NEAR(on.fraction, 0.5, wave::tiers::kernel);
    const PatchEdgeRole out = patch_edge_role(c - b - 0.25 * l0, c, b, l0);
    EXPECT_EQ(out.kind, PatchEdgeRole::spring);
    EXPECT_NEAR(out.fraction, 0.25, wave::tiers::kernel);
    // From kMaxSpringFraction on prescribed (the tie too); half-way between two particles: the free one.
    EXPECT_EQ(patch_edge_role(c + b - 0.4 * l0, c, b, l0).kind, PatchEdgeRole::prescribed);
    EXPECT_EQ(patch_edge_role(c + b - 0.25 * l0, c, b, l0).kind, PatchEdgeRole::prescribed);
    EXPECT_EQ(patch_edge_role(c + b - 0.24 * l0, c, b, l0).kind, PatchEdgeRole::spring);
    EXPECT_EQ(patch_edge_role(c + b + 0.5 * l0, c, b, l0).kind, PatchEdgeRole::free);
    EXPECT_NEAR(spring_over_c33(0.6, 0.5), 0.6, wave::tiers::kernel);
}

TEST(MpsPatchEdge, CalibratedSpringPutsTheEdgeOnTheParticleOfAnotherModel) {  // cross-method tier
    for (const auto& [b, m, name] : {std::tuple{Boundary::face, steel, "steel face"}, std::tuple{Boundary::cell, steel, "steel cell"},
                                     std::tuple{Boundary::face, cfrp, "cfrp face"}}) {
        SCOPED_TRACE(name);
        const ModelSettings s = model(b, m);
        const PatchEdgeCalibration cal = calibrate_patch_edge(s);
        EXPECT_GT(cal.k0_over_c33, 0.0);
        EdgeModel other;
        other.half_width = 128, other.patch_half_width = 20, other.period = 24.0, other.travel = 50.0;
        const EdgeFractions f = edge_fractions(s, other, cal.k0_over_c33, cal.k0_over_c33 / 3.0);
        EXPECT_NEAR(f.e[0], 0.5, other_model_fraction) << "k0 = " << cal.k0_over_c33 << " C33";
        EXPECT_NEAR(f.e[1], 0.25, series_law_fraction);
    }
}

TEST(MpsPatchEdge, StableStepSeesTheSpring) {  // a stiffer particle cannot raise the stable step
    const ModelSettings s = model(Boundary::face, steel);
    ModelSettings small = s;
    small.n1 = 64, small.n3 = 32;
    const double free_dt = stable_dt(small, 96).dt.dt_max, sprung_dt = stable_dt(small, 96, 3.0).dt.dt_max;
    EXPECT_LT(sprung_dt, free_dt);
}

}  // namespace
