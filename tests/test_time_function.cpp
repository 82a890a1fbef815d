// Source time functions against their closed forms (kernel tier).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "wave/time_function.hpp"

namespace {
constexpr double pi = std::numbers::pi;
}

TEST(TimeFunction, RaisedCosineClosedForm) {
    wave::TimeFunction f;
    f.kind = wave::TimeFunctionKind::raised_cosine;
    f.amplitude = 0.5e-6;
    f.period = 0.5e-6;
    EXPECT_EQ(f.value(-1e-9), 0.0);
    EXPECT_EQ(f.value(0.0), 0.0);
    EXPECT_NEAR(f.value(0.25e-6), 1.0e-6, 1e-18);  // peak 2 u0 at T/2
    EXPECT_NEAR(f.value(0.5e-6), 0.0, 1e-18);
    EXPECT_EQ(f.value(0.6e-6), 0.0);
    for (int i = 1; i < 50; ++i) {
        const double t = 0.5e-6 * i / 50;
        EXPECT_NEAR(f.value(t), 0.5e-6 * (1 - std::cos(2 * pi * t / 0.5e-6)), 1e-20);
        EXPECT_NEAR(f.derivative(t), 0.5e-6 * (2 * pi / 0.5e-6) * std::sin(2 * pi * t / 0.5e-6), 1e-12);
        const double h = 1e-12;
        EXPECT_NEAR(f.derivative(t), (f.value(t + h) - f.value(t - h)) / (2 * h), 1e-5 * 2 * pi);
    }
    EXPECT_EQ(f.support_end(), 0.5e-6);
}

TEST(TimeFunction, RickerClosedForm) {
    wave::TimeFunction f;
    f.kind = wave::TimeFunctionKind::ricker;
    f.amplitude = 2.0;
    f.frequency = 2e6;
    f.delay = 0.6e-6;
    EXPECT_NEAR(f.value(0.6e-6), 2.0, 1e-15);
    EXPECT_NEAR(f.derivative(0.6e-6), 0.0, 1e-9);
    for (int i = 0; i < 60; ++i) {
        const double t = 1.2e-6 * i / 60;
        const double a = pi * 2e6 * (t - 0.6e-6);
        EXPECT_NEAR(f.value(t), 2.0 * (1 - 2 * a * a) * std::exp(-a * a), 1e-14);
        const double h = 1e-13;
        const double fd = (f.value(t + h) - f.value(t - h)) / (2 * h);
        EXPECT_NEAR(f.derivative(t), fd, 1e-6 * 2.0 * 2 * pi * 2e6);
    }
    EXPECT_LT(std::abs(f.value(f.support_end())), 1e-12 * 2.0);
}
