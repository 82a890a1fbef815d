// Longer MPS studies, labelled slow (tier: cross-method, analytic, tiers::cross_method).
#include <gtest/gtest.h>

#include "../tiers.hpp"
#include "mps_waves_util.hpp"

using namespace wave::mps;
using namespace wave::mps::testing;
namespace tiers = wave::tiers;

// Without rotation removal the Laplacian term carries 2 C55 instead of C55: the S wave runs
// sqrt(2) fast; the P wave (no rotation in it) keeps its speed.
TEST(MpsSlow, NoRotationShearRunsSqrt2Fast) {
    one_thread();
    const wave::Material m = steel();
    const double cS = std::sqrt(m.C55 / m.rho);
    const double vs = measured_speed(Rotation::none, 0, std::sqrt(2.0) * cS, 100.0);
    std::printf("[ info ] rotation none: S arrival speed %.1f m/s = %.4f c_S (sqrt 2 = 1.4142)\n", vs, vs / cS);
    EXPECT_NEAR(vs / cS, std::sqrt(2.0), tiers::cross_method * std::sqrt(2.0));
}

// The arrival test over the headline distance, 25 mm (250 l0 at l0 = 0.1 mm): plane P and S
// pulses with polar rotation, each within 1 % of 25 mm / c.
TEST(MpsSlow, PolarPlaneArrivalsOver25mm) {
    one_thread();
    const wave::Material m = steel();
    const double cP = std::sqrt(m.C11 / m.rho), cS = std::sqrt(m.C55 / m.rho);
    const double vp = measured_speed(Rotation::polar, 1, cP, 250.0);
    const double vs = measured_speed(Rotation::polar, 0, cS, 250.0);
    std::printf("[ info ] polar over 25 mm: P arrival %.4f us (25 mm / c_P = %.4f us, %+.2f %%), S %.4f us "
                "(25 mm / c_S = %.4f us, %+.2f %%)\n", 0.025 / vp * 1e6, 0.025 / cP * 1e6, 100 * (cP / vp - 1),
                0.025 / vs * 1e6, 0.025 / cS * 1e6, 100 * (cS / vs - 1));
    EXPECT_NEAR(vp / cP, 1.0, tiers::cross_method);
    EXPECT_NEAR(vs / cS, 1.0, tiers::cross_method);
}
