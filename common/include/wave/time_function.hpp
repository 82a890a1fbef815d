// Source time functions: the seed's raised cosine (S15) and a Ricker wavelet.
#pragma once

namespace wave {

enum class TimeFunctionKind { raised_cosine, ricker };

struct TimeFunction {
    TimeFunctionKind kind = TimeFunctionKind::raised_cosine;
    double amplitude = 0.0;  // u0 (m) for a displacement source, p0 (Pa) for a traction source
    double period = 0.0;     // T of the raised cosine (s)
    double frequency = 0.0;  // f0 of the Ricker (Hz)
    double delay = 0.0;      // t0 of the Ricker (s)

    // (S15): s(t) = u0 (1 - cos(2 pi t / T)) on [0, T], 0 elsewhere.
    // Ricker: A (1 - 2 pi^2 f0^2 tau^2) exp(-pi^2 f0^2 tau^2), tau = t - t0.
    [[nodiscard]] double value(double t) const;
    [[nodiscard]] double derivative(double t) const;
    // Time after which the function is zero (raised cosine) or below 1e-12 of its peak (Ricker).
    [[nodiscard]] double support_end() const;
};

}  // namespace wave
