// Wave speeds of the time-stepped MPS (tier: cross-method, analytic, tiers::cross_method): plane P and S pulses through the
// real kernels and symplectic Euler (see mps_waves_util.hpp).
#include <gtest/gtest.h>

#include "../tiers.hpp"
#include "mps_waves_util.hpp"

using namespace wave::mps;
using namespace wave::mps::testing;
namespace tiers = wave::tiers;

TEST(MpsWaves, PolarPAndSArrivalsWithinOnePercent) {
    one_thread();
    const wave::Material m = steel();
    const double cP = std::sqrt(m.C11 / m.rho), cS = std::sqrt(m.C55 / m.rho);
    const double vp = measured_speed(Rotation::polar, 1, cP, 80.0);
    const double vs = measured_speed(Rotation::polar, 0, cS, 80.0);
    std::printf("[ info ] polar: P arrival speed %.1f m/s (%+.2f %% of c_P), S %.1f m/s (%+.2f %% of c_S); "
                "pulse sigma 8 l0, path 80 l0\n", vp, 100 * (vp / cP - 1), vs, 100 * (vs / cS - 1));
    EXPECT_NEAR(vp / cP, 1.0, tiers::cross_method);
    EXPECT_NEAR(vs / cS, 1.0, tiers::cross_method);
}

