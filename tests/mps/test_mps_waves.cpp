// Wave speeds of the time-stepped MPS (tier: cross-method, analytic, tiers::cross_method): plane P and S pulses through the
// real kernels and symplectic Euler (see mps_waves_util.hpp).
#include <gtest/gtest.h>

#include "../tiers.hpp"
#include "mps_waves_util.hpp"
#include "mps/plane_wave.hpp"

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


// The origin of a plane P wave from a full-width displacement source (mps/include/mps/plane_wave.hpp;
// tier: analytic, against the exact delayed pulse). On the cell lattice drp's wave is early by
// +0.86 l0/c_P (0.5 from the source row at x3 = l0/2, ~0.36 from the first layer's one-sided
// gradient); on the face-aligned lattice (mps.boundary = face) the source row is the face and the
// half volumes of the face particles make the energy the trapezoidal rule, and the offset goes
// within the goal of 0.05 l0/c_P (measured at depths 5, 10 and 20 mm: -0.024, -0.012,
// +0.018). Two depths: an origin offset does not change with depth. The cell lattice's offset is
// asserted as well, so that the measure is seen to detect one.
TEST(MpsWaves, FaceLatticePutsThePlaneWaveOriginOnTheFace) {
    one_thread();
    constexpr double goal = 0.05;  // l0 / c_P (issue "MPS face treatment")
    for (double depth : {0.005, 0.01}) {
        const PlaneWaveOffset face = plane_wave_offset(Variant::drp, PlaneWaveSource::lattice, 1e-4, 0.5, depth);
        const PlaneWaveOffset cell = plane_wave_offset(Variant::drp, PlaneWaveSource::row, 1e-4, 0.5, depth);
        std::printf("[ info ] drp, depth %g m: offset face lattice %+.3f l0/c_P (rel-L2 %.4f), cell lattice %+.3f "
                    "(rel-L2 %.4f)\n", depth, face.shift_l0_cp, face.rel_l2, cell.shift_l0_cp, cell.rel_l2);
        EXPECT_LT(std::abs(face.shift_l0_cp), goal);
        EXPECT_GT(cell.shift_l0_cp, 0.8);
        EXPECT_LT(face.rel_l2, tiers::cross_method);
    }
}
