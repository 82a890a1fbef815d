// Christoffel phase and group velocities (formulation.md §1). Tiers as named per test.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "tiers.hpp"
#include "wave/material.hpp"

namespace {
namespace tiers = wave::tiers;
// The spec quotes the speeds rounded: steel's to 1 m/s, CFRP's within 1 m/s (m/s).
constexpr double steel_spec_speed_rounding = 0.5;
constexpr double cfrp_spec_speed_rounding = 1.0;
// dv/dphi against a central difference at h = 1e-6 rad: truncation ~h^2 |v'''| / 6 and
// round-off ~eps |v| / h, relative to |dv/dphi| plus an absolute floor in m/s/rad where it is ~0.
constexpr double fd_derivative_accuracy = 1e-6;
// ray_group_speed interpolates linearly between 8192 samples of the wave surface: on CFRP's
// curved qP surface that is this close (m/s) to the axis speed.
constexpr double ray_speed_sampling_accuracy = 1.0;
const wave::Material steel{7850.0, 282.7e9, 121.1e9, 282.7e9, 80.8e9};
const wave::Material cfrp{1600.0, 125.5e9, 8.0e9, 15.1e9, 6.5e9};
constexpr double pi = std::numbers::pi;
// Wave speeds computed two ways (closed form against the eigen-solution): round-off only, in m/s
// of speeds of ~2000-9000 m/s; as tight as when the test was written.
constexpr double speed_round_off = 1e-9;
}  // namespace

// Analytic tier: the spec's rounded speeds; kernel tier: isotropy in every direction.
TEST(Material, SteelIsIsotropicWithTheSpecSpeeds) {
    EXPECT_NEAR(steel.phase_velocity(0.0, wave::Mode::qP), 6001.0, steel_spec_speed_rounding);
    EXPECT_NEAR(steel.phase_velocity(0.0, wave::Mode::qS), 3208.0, steel_spec_speed_rounding);
    const double cp = std::sqrt(steel.C11 / steel.rho), cs = std::sqrt(steel.C55 / steel.rho);
    for (int i = 0; i < 36; ++i) {
        const double phi = 2 * pi * i / 36;
        EXPECT_NEAR(steel.phase_velocity(phi, wave::Mode::qP), cp, tiers::kernel * cp) << phi;
        EXPECT_NEAR(steel.phase_velocity(phi, wave::Mode::qS), cs, tiers::kernel * cs) << phi;
        const wave::Velocity2 g = steel.group_velocity(phi, wave::Mode::qP);
        EXPECT_NEAR(std::hypot(g.v1, g.v3), cp, tiers::kernel * cp);
    }
    EXPECT_NEAR(steel.c_max(), cp, tiers::kernel * cp);
}

// Analytic tier: CFRP along the axes (spec: 8856 / 3072 / 2016 m/s).
TEST(Material, CfrpAlongTheAxes) {
    EXPECT_NEAR(cfrp.phase_velocity(0.0, wave::Mode::qP), 8856.0, cfrp_spec_speed_rounding);
    EXPECT_NEAR(cfrp.phase_velocity(pi / 2, wave::Mode::qP), 3072.0, cfrp_spec_speed_rounding);
    EXPECT_NEAR(cfrp.phase_velocity(0.0, wave::Mode::qS), 2016.0, cfrp_spec_speed_rounding);
    EXPECT_NEAR(cfrp.phase_velocity(pi / 2, wave::Mode::qS), 2016.0, cfrp_spec_speed_rounding);
    EXPECT_NEAR(cfrp.phase_velocity(0.0, wave::Mode::qP), std::sqrt(cfrp.C11 / cfrp.rho), speed_round_off);
    EXPECT_NEAR(cfrp.phase_velocity(pi / 2, wave::Mode::qP), std::sqrt(cfrp.C33 / cfrp.rho), speed_round_off);
    EXPECT_NEAR(cfrp.c_max(), std::sqrt(cfrp.C11 / cfrp.rho), speed_round_off);
}

// Kernel tier: along the axes the group velocity is the phase velocity, along the axis.
TEST(Material, GroupEqualsPhaseAlongTheAxes) {
    for (const wave::Material* m : {&steel, &cfrp})
        for (wave::Mode mode : {wave::Mode::qP, wave::Mode::qS}) {
            const double v0 = m->phase_velocity(0.0, mode), v90 = m->phase_velocity(pi / 2, mode);
            const wave::Velocity2 g0 = m->group_velocity(0.0, mode);
            const wave::Velocity2 g90 = m->group_velocity(pi / 2, mode);
            EXPECT_NEAR(g0.v1, v0, tiers::kernel * v0);
            EXPECT_NEAR(g0.v3, 0.0, tiers::kernel * v0);
            EXPECT_NEAR(g90.v1, 0.0, tiers::kernel * v90);
            EXPECT_NEAR(g90.v3, v90, tiers::kernel * v90);
        }
}

// Finite-difference accuracy (fd_derivative_accuracy): the analytic dv/dphi.
TEST(Material, PhaseVelocityDerivativeMatchesFiniteDifference) {
    const double h = 1e-6;
    for (int i = 1; i < 40; ++i) {
        const double phi = 0.5 * pi * i / 40;
        for (wave::Mode mode : {wave::Mode::qP, wave::Mode::qS}) {
            const double fd = (cfrp.phase_velocity(phi + h, mode) - cfrp.phase_velocity(phi - h, mode)) / (2 * h);
            EXPECT_NEAR(cfrp.phase_velocity_derivative(phi, mode), fd, fd_derivative_accuracy * std::abs(fd) + fd_derivative_accuracy);
        }
    }
}

// Kernel tier: the group velocity satisfies V . n = v (the wave surface touches the slowness dual).
TEST(Material, GroupVelocityProjectsOnPhaseVelocity) {
    for (int i = 0; i < 90; ++i) {
        const double phi = 2 * pi * i / 90;
        for (wave::Mode mode : {wave::Mode::qP, wave::Mode::qS}) {
            const wave::Velocity2 g = cfrp.group_velocity(phi, mode);
            EXPECT_NEAR(g.v1 * std::cos(phi) + g.v3 * std::sin(phi), cfrp.phase_velocity(phi, mode),
                        speed_round_off);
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
    EXPECT_NEAR(cfrp.ray_group_speed(pi / 2, wave::Mode::qP), std::sqrt(cfrp.C33 / cfrp.rho), ray_speed_sampling_accuracy);
    EXPECT_NEAR(steel.ray_group_speed(1.0, wave::Mode::qS), std::sqrt(steel.C55 / steel.rho),
                tiers::kernel * std::sqrt(steel.C55 / steel.rho));
}
