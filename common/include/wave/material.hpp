// Orthotropic (2-D transversely isotropic) material: stiffness, Christoffel phase velocities and
// group velocities (../shared/spec/formulation.md §1, "Checks that need no solver").
#pragma once

#include <string>

namespace wave {

enum class Mode { qP, qS };

struct Velocity2 {
    double v1 = 0.0;
    double v3 = 0.0;
};

struct Material {
    double rho = 0.0;
    double C11 = 0.0;
    double C13 = 0.0;
    double C33 = 0.0;
    double C55 = 0.0;

    // Empty string when valid, else what is wrong (rho <= 0, C11/C33/C55 <= 0, C11*C33 <= C13^2).
    [[nodiscard]] std::string invalid_reason() const;

    // Phase velocity for propagation direction n = (cos phi, sin phi): eigenvalues of Gamma/rho.
    [[nodiscard]] double phase_velocity(double phi, Mode mode) const;
    // d(phase velocity)/d(phi), analytic.
    [[nodiscard]] double phase_velocity_derivative(double phi, Mode mode) const;
    // Group velocity V = v n + (dv/dphi) t, t = (-sin phi, cos phi).
    [[nodiscard]] Velocity2 group_velocity(double phi, Mode mode) const;
    // Largest qP phase velocity over all directions (sampled finely, then refined).
    [[nodiscard]] double c_max() const;
    // Smallest qS group speed along a straight ray in direction psi (angle of the ray, not of n).
    [[nodiscard]] double ray_group_speed(double psi, Mode mode) const;
};

}  // namespace wave
