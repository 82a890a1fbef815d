// Christoffel phase and group velocities (formulation.md §1). Tiers as named per test.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "wave/material.hpp"

namespace {
const wave::Material steel{7850.0, 282.7e9, 121.1e9, 282.7e9, 80.8e9};
const wave::Material cfrp{1600.0, 125.5e9, 8.0e9, 15.1e9, 6.5e9};
constexpr double pi = std::numbers::pi;
}  // namespace

// Analytic tier: the spec's rounded speeds; kernel tier: isotropy in every direction.
TEST(Material, SteelIsIsotropicWithTheSpecSpeeds) {
    EXPECT_NEAR(steel.phase_velocity(0.0, wave::Mode::qP), 6001.0, 0.5);
    EXPECT_NEAR(steel.phase_velocity(0.0, wave::Mode::qS), 3208.0, 0.5);
    const double cp = std::sqrt(steel.C11 / steel.rho), cs = std::sqrt(steel.C55 / steel.rho);
    for (int i = 0; i < 36; ++i) {
        const double phi = 2 * pi * i / 36;
        EXPECT_NEAR(steel.phase_velocity(phi, wave::Mode::qP), cp, 1e-12 * cp) << phi;
        EXPECT_NEAR(steel.phase_velocity(phi, wave::Mode::qS), cs, 1e-12 * cs) << phi;
        const wave::Velocity2 g = steel.group_velocity(phi, wave::Mode::qP);
        EXPECT_NEAR(std::hypot(g.v1, g.v3), cp, 1e-9 * cp);
    }
    EXPECT_NEAR(steel.c_max(), cp, 1e-12 * cp);
}

// Analytic tier: CFRP along the axes (spec: 8856 / 3072 / 2016 m/s).
TEST(Material, CfrpAlongTheAxes) {
    EXPECT_NEAR(cfrp.phase_velocity(0.0, wave::Mode::qP), 8856.0, 1.0);
    EXPECT_NEAR(cfrp.phase_velocity(pi / 2, wave::Mode::qP), 3072.0, 1.0);
    EXPECT_NEAR(cfrp.phase_velocity(0.0, wave::Mode::qS), 2016.0, 1.0);
    EXPECT_NEAR(cfrp.phase_velocity(pi / 2, wave::Mode::qS), 2016.0, 1.0);
    EXPECT_NEAR(cfrp.phase_velocity(0.0, wave::Mode::qP), std::sqrt(cfrp.C11 / cfrp.rho), 1e-9);
    EXPECT_NEAR(cfrp.phase_velocity(pi / 2, wave::Mode::qP), std::sqrt(cfrp.C33 / cfrp.rho), 1e-9);
    EXPECT_NEAR(cfrp.c_max(), std::sqrt(cfrp.C11 / cfrp.rho), 1e-9);
}

// Kernel tier: along the axes the group velocity is the phase velocity, along the axis.
TEST(Material, GroupEqualsPhaseAlongTheAxes) {
    for (const wave::Material* m : {&steel, &cfrp})
        for (wave::Mode mode : {wave::Mode::qP, wave::Mode::qS}) {
            const double v0 = m->phase_velocity(0.0, mode), v90 = m->phase_velocity(pi / 2, mode);
            const wave::Velocity2 g0 = m->group_velocity(0.0, mode);
            const wave::Velocity2 g90 = m->group_velocity(pi / 2, mode);
            EXPECT_NEAR(g0.v1, v0, 1e-12 * v0);
            EXPECT_NEAR(g0.v3, 0.0, 1e-9 * v0);
            EXPECT_NEAR(g90.v1, 0.0, 1e-9 * v90);
            EXPECT_NEAR(g90.v3, v90, 1e-12 * v90);
        }
}

// Kernel tier (finite-difference accuracy, ~1e-8): the analytic dv/dphi.
TEST(Material, PhaseVelocityDerivativeMatchesFiniteDifference) {
    const double h = 1e-6;
    for (int i = 1; i < 40; ++i) {
        const double phi = 0.5 * pi * i / 40;
        for (wave::Mode mode : {wave::Mode::qP, wave::Mode::qS}) {
            const double fd = (cfrp.phase_velocity(phi + h, mode) - cfrp.phase_velocity(phi - h, mode)) / (2 * h);
            EXPECT_NEAR(cfrp.phase_velocity_derivative(phi, mode), fd, 1e-6 * std::abs(fd) + 1e-6);
        }
    }
}

// Kernel tier: the group velocity satisfies V . n = v (the wave surface touches the slowness dual).
TEST(Material, GroupVelocityProjectsOnPhaseVelocity) {
    for (int i = 0; i < 90; ++i) {
        const double phi = 2 * pi * i / 90;
        for (wave::Mode mode : {wave::Mode::qP, wave::Mode::qS}) {
            const wave::Velocity2 g = cfrp.group_velocity(phi, mode);
            EXPECT_NEAR(g.v1 * std::cos(phi) + g.v3 * std::sin(phi), cfrp.phase_velocity(phi, mode), 1e-9);
        }
    }
}

TEST(Material, InvalidMaterialsAreNamed) {
    EXPECT_EQ(steel.invalid_reason(), "");
    wave::Material m = steel;
    m.rho = 0;
    EXPECT_EQ(m.invalid_reason().rfind("rho:", 0), 0u);
    m = steel;
    m.C55 = -1;
    EXPECT_EQ(m.invalid_reason().rfind("C55:", 0), 0u);
    m = steel;
    m.C13 = std::sqrt(m.C11 * m.C33);
    EXPECT_EQ(m.invalid_reason().rfind("C13:", 0), 0u);
}

// Analytic tier: along an axis the ray speed is the axis speed.
TEST(Material, RayGroupSpeedAlongAxes) {
    EXPECT_NEAR(cfrp.ray_group_speed(pi / 2, wave::Mode::qP), std::sqrt(cfrp.C33 / cfrp.rho), 1.0);
    EXPECT_NEAR(steel.ray_group_speed(1.0, wave::Mode::qS), std::sqrt(steel.C55 / steel.rho), 1e-6);
}
