// Source time functions against their closed forms (kernel tier).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "tiers.hpp"
#include "wave/time_function.hpp"

namespace {
namespace tiers = wave::tiers;
constexpr double pi = std::numbers::pi;
// Central differences of the closed form: at h = 1e-12 s (raised cosine) and 1e-13 s (Ricker)
// their round-off, ~eps |f| / h, and truncation, ~h^2 |f'''|, stay below these fractions of |f'|.
constexpr double fd_derivative_accuracy_raised_cosine = 1e-5;
constexpr double fd_derivative_accuracy_ricker = 1e-6;
// support_end() cuts the Ricker where exp(-35) (1 + 2 35) < 1e-13 of its peak: past it the
// wavelet is negligible at this fraction of the amplitude.
constexpr double ricker_negligible_past_support = 1e-12;
// The closed forms evaluated two ways agree to round-off: these bounds are as tight as when the
// tests were written (absolute, in the units of each quantity; each far below tiers::kernel of its
// scale), kept so that no identity check is looser than it was.
constexpr double raised_cosine_value_round_off = 1e-20;       // m, of a 1e-6 m pulse
constexpr double raised_cosine_derivative_round_off = 1e-12;  // m/s, of a 2 pi m/s scale
constexpr double ricker_peak_round_off = 1e-15;               // of the amplitude 2
constexpr double ricker_peak_slope_round_off = 1e-9;          // 1/s, of a 2.5e7 1/s scale
constexpr double ricker_value_round_off = 1e-14;              // of the amplitude 2
}

TEST(TimeFunction, RaisedCosineClosedForm) {
    wave::TimeFunction f;
    f.kind = wave::TimeFunctionKind::raised_cosine;
    f.amplitude = 0.5e-6;
    f.period = 0.5e-6;
    EXPECT_EQ(f.value(-1e-9), 0.0);
    EXPECT_EQ(f.value(0.0), 0.0);
    EXPECT_NEAR(f.value(0.25e-6), 1.0e-6, tiers::kernel * 1.0e-6);  // peak 2 u0 at T/2
    EXPECT_NEAR(f.value(0.5e-6), 0.0, tiers::kernel * 1.0e-6);
    EXPECT_EQ(f.value(0.6e-6), 0.0);
    for (int i = 1; i < 50; ++i) {
        const double t = 0.5e-6 * i / 50;
        EXPECT_NEAR(f.value(t), 0.5e-6 * (1 - std::cos(2 * pi * t / 0.5e-6)), raised_cosine_value_round_off);
        EXPECT_NEAR(f.derivative(t), 0.5e-6 * (2 * pi / 0.5e-6) * std::sin(2 * pi * t / 0.5e-6),
                    raised_cosine_derivative_round_off);
        const double h = 1e-12;
        EXPECT_NEAR(f.derivative(t), (f.value(t + h) - f.value(t - h)) / (2 * h), fd_derivative_accuracy_raised_cosine * 2 * pi);
    }
    EXPECT_EQ(f.support_end(), 0.5e-6);
}

TEST(TimeFunction, RickerClosedForm) {
    wave::TimeFunction f;
    f.kind = wave::TimeFunctionKind::ricker;
    f.amplitude = 2.0;
    f.frequency = 2e6;
    f.delay = 0.6e-6;
    EXPECT_NEAR(f.value(0.6e-6), 2.0, ricker_peak_round_off);
    EXPECT_NEAR(f.derivative(0.6e-6), 0.0, ricker_peak_slope_round_off);
    for (int i = 0; i < 60; ++i) {
        const double t = 1.2e-6 * i / 60;
        const double a = pi * 2e6 * (t - 0.6e-6);
        EXPECT_NEAR(f.value(t), 2.0 * (1 - 2 * a * a) * std::exp(-a * a), ricker_value_round_off);
        const double h = 1e-13;
        const double fd = (f.value(t + h) - f.value(t - h)) / (2 * h);
        EXPECT_NEAR(f.derivative(t), fd, fd_derivative_accuracy_ricker * 2.0 * 2 * pi * 2e6);
    }
    EXPECT_LT(std::abs(f.value(f.support_end())), ricker_negligible_past_support * 2.0);
}
