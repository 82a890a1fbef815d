#include "wave/time_function.hpp"

#include <cmath>
#include <numbers>

namespace wave {

double TimeFunction::value(double t) const {
    if (kind == TimeFunctionKind::raised_cosine) {
        if (t < 0.0 || t > period) return 0.0;
        return amplitude * (1.0 - std::cos(2.0 * std::numbers::pi * t / period));
    }
    const double a = std::numbers::pi * frequency * (t - delay);
    return amplitude * (1.0 - 2.0 * a * a) * std::exp(-a * a);
}

double TimeFunction::derivative(double t) const {
    if (kind == TimeFunctionKind::raised_cosine) {
        if (t < 0.0 || t > period) return 0.0;
        const double w = 2.0 * std::numbers::pi / period;
        return amplitude * w * std::sin(w * t);
    }
    // d/dt [(1 - 2a^2) e^{-a^2}] = (-4a - 2a (1 - 2a^2)) e^{-a^2} a' = 2a (2a^2 - 3) e^{-a^2} a'
    const double k = std::numbers::pi * frequency;
    const double a = k * (t - delay);
    return amplitude * 2.0 * a * (2.0 * a * a - 3.0) * std::exp(-a * a) * k;
}

double TimeFunction::support_end() const {
    if (kind == TimeFunctionKind::raised_cosine) return period;
    // exp(-35) * (1 + 2*35) < 1e-13: the wavelet is negligible past this.
    return delay + std::sqrt(35.0) / (std::numbers::pi * frequency);
}

}  // namespace wave
