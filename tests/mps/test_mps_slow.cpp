// Longer MPS studies, labelled slow (tier: analytic, ~1e-2).
#include <gtest/gtest.h>

#include "mps_waves_util.hpp"

using namespace wave::mps;
using namespace wave::mps::testing;

// Without rotation removal the Laplacian term carries 2 C55 instead of C55: the S wave runs
// sqrt(2) fast; the P wave (no rotation in it) keeps its speed.
TEST(MpsSlow, NoRotationShearRunsSqrt2Fast) {
    one_thread();
    const wave::Material m = steel();
    const double cS = std::sqrt(m.C55 / m.rho);
    const double vs = measured_speed(Rotation::none, 0, std::sqrt(2.0) * cS, 100.0);
    std::printf("[ info ] rotation none: S arrival speed %.1f m/s = %.4f c_S (sqrt 2 = 1.4142)\n", vs, vs / cS);
    EXPECT_NEAR(vs / cS, std::sqrt(2.0), 0.01 * std::sqrt(2.0));
}
