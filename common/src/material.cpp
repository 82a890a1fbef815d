#include "wave/material.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

namespace wave {

namespace {

struct Christoffel {
    double a, b, g13;           // Gamma = [[a + b, g13], [g13, a - b]]
    double da, db, dg13;        // their derivatives with respect to phi
};

Christoffel christoffel(const Material& m, double phi) {
    const double n1 = std::cos(phi), n3 = std::sin(phi);
    const double g11 = m.C11 * n1 * n1 + m.C55 * n3 * n3;
    const double g33 = m.C55 * n1 * n1 + m.C33 * n3 * n3;
    const double dg11 = 2.0 * (m.C55 - m.C11) * n1 * n3;
    const double dg33 = 2.0 * (m.C33 - m.C55) * n1 * n3;
    return {0.5 * (g11 + g33), 0.5 * (g11 - g33), (m.C13 + m.C55) * n1 * n3,
            0.5 * (dg11 + dg33), 0.5 * (dg11 - dg33), (m.C13 + m.C55) * std::cos(2.0 * phi)};
}

std::string fmt(double x) {
    std::ostringstream s;
    s.precision(6);
    s << x;
    return s.str();
}

}  // namespace

std::string Material::invalid_reason() const {
    if (!(rho > 0.0)) return "rho: density must be > 0 (got " + fmt(rho) + ")";
    if (!(C11 > 0.0)) return "C11: must be > 0 (got " + fmt(C11) + ")";
    if (!(C33 > 0.0)) return "C33: must be > 0 (got " + fmt(C33) + ")";
    if (!(C55 > 0.0)) return "C55: must be > 0 (got " + fmt(C55) + ")";
    if (!(C11 * C33 - C13 * C13 > 0.0))
        return "C13: strain energy not positive definite: C11*C33 = " + fmt(C11 * C33) +
               " <= C13^2 = " + fmt(C13 * C13);
    return {};
}

double Material::phase_velocity(double phi, Mode mode) const {
    const Christoffel c = christoffel(*this, phi);
    const double d = std::sqrt(c.b * c.b + c.g13 * c.g13);
    const double lambda = mode == Mode::qP ? c.a + d : c.a - d;
    return std::sqrt(std::max(lambda, 0.0) / rho);
}

double Material::phase_velocity_derivative(double phi, Mode mode) const {
    const Christoffel c = christoffel(*this, phi);
    const double d = std::sqrt(c.b * c.b + c.g13 * c.g13);
    // dD/dphi = (b b' + g13 g13') / D; at a degenerate point (D = 0) the branches touch and the
    // one-sided derivative is 0 by symmetry of this 2x2 problem.
    const double dd = d > 1e-300 ? (c.b * c.db + c.g13 * c.dg13) / d : 0.0;
    const double lambda = mode == Mode::qP ? c.a + d : c.a - d;
    const double dlambda = mode == Mode::qP ? c.da + dd : c.da - dd;
    const double v = std::sqrt(std::max(lambda, 0.0) / rho);
    return v > 0.0 ? dlambda / (2.0 * rho * v) : 0.0;
}

Velocity2 Material::group_velocity(double phi, Mode mode) const {
    const double v = phase_velocity(phi, mode);
    const double dv = phase_velocity_derivative(phi, mode);
    const double c = std::cos(phi), s = std::sin(phi);
    return {v * c - dv * s, v * s + dv * c};
}

double Material::c_max() const {
    // The material is symmetric about both axes: [0, pi/2] covers every direction.
    const int n = 4096;
    double best = 0.0, best_phi = 0.0;
    for (int i = 0; i <= n; ++i) {
        const double phi = 0.5 * std::numbers::pi * i / n;
        const double v = phase_velocity(phi, Mode::qP);
        if (v > best) best = v, best_phi = phi;
    }
    // Golden-section refinement around the sampled maximum.
    double lo = best_phi - 0.5 * std::numbers::pi / n, hi = best_phi + 0.5 * std::numbers::pi / n;
    const double g = 0.5 * (std::sqrt(5.0) - 1.0);
    for (int it = 0; it < 60; ++it) {
        const double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
        if (phase_velocity(x1, Mode::qP) > phase_velocity(x2, Mode::qP)) hi = x2; else lo = x1;
    }
    return std::max(best, phase_velocity(0.5 * (lo + hi), Mode::qP));
}

double Material::ray_group_speed(double psi, Mode mode) const {
    // Walk the wave surface V(phi) and take the slowest branch crossing the ray direction psi
    // (with cusps, qS has up to three).
    const int n = 8192;
    double best = std::numeric_limits<double>::infinity();
    auto angle_diff = [](double a, double b) {
        double d = std::fmod(a - b, 2.0 * std::numbers::pi);
        if (d > std::numbers::pi) d -= 2.0 * std::numbers::pi;
        if (d < -std::numbers::pi) d += 2.0 * std::numbers::pi;
        return d;
    };
    Velocity2 prev = group_velocity(0.0, mode);
    double prev_d = angle_diff(std::atan2(prev.v3, prev.v1), psi);
    for (int i = 1; i <= n; ++i) {
        const double phi = 2.0 * std::numbers::pi * i / n;
        const Velocity2 v = group_velocity(phi, mode);
        const double d = angle_diff(std::atan2(v.v3, v.v1), psi);
        if ((prev_d <= 0.0 && d >= 0.0) || (prev_d >= 0.0 && d <= 0.0)) {
            if (std::abs(prev_d - d) < 1.0) {  // not the wrap-around at +-pi
                const double w = prev_d == d ? 0.5 : prev_d / (prev_d - d);
                const double s0 = std::hypot(prev.v1, prev.v3), s1 = std::hypot(v.v1, v.v3);
                best = std::min(best, s0 + w * (s1 - s0));
            }
        }
        prev = v;
        prev_d = d;
    }
    return std::isfinite(best) ? best : phase_velocity(psi, mode);
}

}  // namespace wave
