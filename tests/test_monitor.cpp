// The shared blow-up monitor (kernel tier: exact decisions on given energy samples).
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "wave/monitor.hpp"

// Energy sampled often: the peak during the source is the reference.
TEST(BlowUpMonitor, DenseSamplesPeakDuringSource) {
    wave::BlowUpMonitor m(1.0);
    m.check(0, 0.0, 0.0);
    m.check(1, 0.5, 2.0);
    m.check(2, 1.0, 1.5);
    EXPECT_NO_THROW(m.check(3, 1.5, 1.0));  // the first sample after the source joins the reference
    EXPECT_NO_THROW(m.check(4, 2.0, 19.9));
    EXPECT_THROW(m.check(5, 2.5, 20.1), wave::BlowUp);
}

// A step long against the pulse (EFIT at courant 1 on a coarse grid, energy every 10 steps): the
// only sample inside the pulse is at t = 0, where the energy has not built up. The first sample
// after the source sets the reference; this is the case that used to stop a sound run.
TEST(BlowUpMonitor, SparseSamplesFirstAfterSourceSetsReference) {
    wave::BlowUpMonitor m(0.9);
    m.check(0, 0.0, 1e-20);
    EXPECT_NO_THROW(m.check(10, 1.0, 1.0));
    EXPECT_NO_THROW(m.check(20, 2.0, 9.9));
    EXPECT_THROW(m.check(30, 3.0, 10.1), wave::BlowUp);
}

// Zero energy after the source (nothing injected yet) does not complete the reference.
TEST(BlowUpMonitor, ZeroEnergyDoesNotSetReference) {
    wave::BlowUpMonitor m(0.5);
    m.check(0, 0.0, 0.0);
    m.check(10, 1.0, 0.0);
    EXPECT_NO_THROW(m.check(20, 2.0, 3.0));
    EXPECT_NO_THROW(m.check(30, 3.0, 29.0));
    EXPECT_THROW(m.check(40, 4.0, 31.0), wave::BlowUp);
}

TEST(BlowUpMonitor, NonFiniteAlwaysThrowsNamingStep) {
    wave::BlowUpMonitor m(1.0);
    try {
        m.check(7, 0.25, NAN);
        FAIL() << "no throw";
    } catch (const wave::BlowUp& e) {
        EXPECT_EQ(e.step, 7);
        EXPECT_DOUBLE_EQ(e.time, 0.25);
        EXPECT_NE(std::string(e.what()).find("step 7"), std::string::npos);
    }
}
