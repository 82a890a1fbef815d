// The MPS kinematics (kernels.hpp Kinematics; issue "which problem each method solves"): which
// equations each variant solves. small_strain is linear elastodynamics, the equations every
// reference of the suite solves; green_lagrange is geometrically exact, for large deformation.
// Kernel tier (tiers::kernel) throughout, but for the hard case at the end (its own thresholds).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "mps/model.hpp"
#include "../tiers.hpp"
#include "mps_test_util.hpp"

using namespace wave::mps;
using namespace wave::mps::testing;

namespace {

namespace tiers = wave::tiers;

// A finite amplitude at which the geometric terms are far above round-off: a random field of
// 1e-2 l0 (strains ~1e-2). green_lagrange's departure from linearity there is ~1e-2 of a; the
// assertion that it departs at all (the test's own power to fail) uses a hundredth of that.
constexpr double finite_amplitude = 1e-2;
constexpr double green_lagrange_departs = 1e-4;
// The symmetric difference quotient (a(eps u) - a(-eps u)) / 2 eps removes the even-order terms of
// green_lagrange exactly; its cubic term is ~(eps / l0)^2 = 1e-14 of a at eps = 1e-7 l0.
constexpr double quotient_amplitude = 1e-7;

struct Case {
    Variant variant;
    Boundary boundary;
    Rotation rotation;
    // drp's axis moduli (model.hpp AxisModuli), on CFRP: its four moduli are then 1.331, 1.2, 1.2
    // and 2.79 C55, three of them unlike the isotropic kappa.
    Stabilisation stabilisation = Stabilisation::isotropic;
    std::string label() const {
        std::string s = to_string(variant);
        if (boundary == Boundary::face) s += "/face";
        if (stabilisation == Stabilisation::axis) s += "/axis (CFRP)";
        if (variant == Variant::seed) s += std::string(" ") + to_string(rotation);
        return s;
    }
};

const std::vector<Case>& cases() {
    static const std::vector<Case> c{
        {Variant::seed, Boundary::cell, Rotation::polar},        {Variant::seed, Boundary::cell, Rotation::bond},
        {Variant::corrected, Boundary::cell, Rotation::polar},   {Variant::drp, Boundary::cell, Rotation::polar},
        {Variant::lsmps, Boundary::cell, Rotation::polar},       {Variant::corrected, Boundary::face, Rotation::polar},
        {Variant::drp, Boundary::face, Rotation::polar},         {Variant::lsmps, Boundary::face, Rotation::polar},
        {Variant::drp, Boundary::cell, Rotation::polar, Stabilisation::axis},
        {Variant::drp, Boundary::face, Rotation::polar, Stabilisation::axis}};
    return c;
}

// The cases whose energy variational_energy codes (V1-V4: corrected and drp, both lattices).
std::vector<Case> energy_cases() {
    std::vector<Case> out;
    for (const Case& c : cases())
        if (c.variant == Variant::corrected || c.variant == Variant::drp) out.push_back(c);
    return out;
}

ModelSettings settings(const Case& c, Kinematics k, std::int64_t n1 = 23, std::int64_t n3 = 17) {
    ModelSettings s = lattice(n1, n3, NeighbourPath::stencil, c.rotation);
    s.variant = c.variant;
    s.boundary = c.boundary;
    s.kinematics = k;
    s.stabilisation = c.stabilisation;
    if (c.stabilisation == Stabilisation::axis) s.material = cfrp();
    return s;
}

double scale_of(const ModelSettings& s) { return s.material.C11 / (s.material.rho * s.l0); }

struct Field {
    std::vector<double> u1, u3;
    explicit Field(std::size_t n) : u1(n), u3(n) {}
};

Field accel(Operator& op, const Field& u) {
    Field a(u.u1.size());
    op.acceleration(u.u1, u.u3, a.u1, a.u3);
    return a;
}

double max_diff(const Field& a, const Field& b) {
    double m = 0.0;
    for (std::size_t p = 0; p < a.u1.size(); ++p)
        m = std::max({m, std::abs(a.u1[p] - b.u1[p]), std::abs(a.u3[p] - b.u3[p])});
    return m;
}

double field_max(const Field& a) { return std::max(max_abs(a.u1), max_abs(a.u3)); }

}  // namespace

// small_strain is linear: a(alpha u + beta w) = alpha a(u) + beta a(w) at a finite amplitude, to
// the kernel tier of max |a|, for every variant on both lattices; green_lagrange is not (which is
// what lets this test fail).
TEST(MpsKinematics, SmallStrainIsLinear) {
    one_thread();
    for (const Case& c : cases()) {
        for (Kinematics k : {Kinematics::small_strain, Kinematics::green_lagrange}) {
            Operator op(settings(c, k));
            const auto n = static_cast<std::size_t>(op.size());
            const double amp = finite_amplitude * op.settings().l0;
            Field u(n), w(n), mix(n);
            random_field(u.u1, amp, 1), random_field(u.u3, amp, 2);
            random_field(w.u1, amp, 3), random_field(w.u3, amp, 4);
            const double alpha = 0.37, beta = -1.9;
            for (std::size_t p = 0; p < n; ++p)
                mix.u1[p] = alpha * u.u1[p] + beta * w.u1[p], mix.u3[p] = alpha * u.u3[p] + beta * w.u3[p];
            const Field au = accel(op, u), aw = accel(op, w), am = accel(op, mix);
            Field sum(n);
            for (std::size_t p = 0; p < n; ++p)
                sum.u1[p] = alpha * au.u1[p] + beta * aw.u1[p], sum.u3[p] = alpha * au.u3[p] + beta * aw.u3[p];
            const double rel = max_diff(am, sum) / field_max(am);
            std::printf("[ info ] %s, %s: |a(au + bw) - a a(u) - b a(w)| / |a| = %.2e\n", c.label().c_str(),
                        to_string(k), rel);
            if (k == Kinematics::small_strain) EXPECT_LT(rel, tiers::kernel) << c.label();
            else EXPECT_GT(rel, green_lagrange_departs) << c.label();
        }
    }
}

// small_strain is the exact linearisation of green_lagrange at rest: a_small(u) equals the
// symmetric difference quotient of a_GL at eps = 1e-7 l0 (its even terms cancel exactly).
TEST(MpsKinematics, SmallStrainIsTheLinearisationOfGreenLagrange) {
    one_thread();
    for (const Case& c : cases()) {
        Operator small(settings(c, Kinematics::small_strain));
        Operator gl(settings(c, Kinematics::green_lagrange));
        const auto n = static_cast<std::size_t>(small.size());
        Field u(n), up(n), um(n);
        random_field(u.u1, 1.0, 5), random_field(u.u3, 1.0, 6);
        const double eps = quotient_amplitude * small.settings().l0;
        for (std::size_t p = 0; p < n; ++p)
            up.u1[p] = eps * u.u1[p], up.u3[p] = eps * u.u3[p], um.u1[p] = -up.u1[p], um.u3[p] = -up.u3[p];
        const Field as = accel(small, up), ap = accel(gl, up), am = accel(gl, um);
        Field q(n);
        for (std::size_t p = 0; p < n; ++p) q.u1[p] = 0.5 * (ap.u1[p] - am.u1[p]), q.u3[p] = 0.5 * (ap.u3[p] - am.u3[p]);
        const double rel = max_diff(as, q) / field_max(as);
        std::printf("[ info ] %s: small_strain against green_lagrange's symmetric quotient: %.2e\n", c.label().c_str(),
                    rel);
        EXPECT_LT(rel, tiers::kernel) << c.label();
    }
}

// Rigid motions in the form that applies. A translation gives exactly zero force in both
// kinematics. The linearised rotation u = W r (W antisymmetric: what small_strain calls a rotation)
// gives zero force in small_strain at any amplitude; a finite rotation of 0.3 rad gives zero force
// only in green_lagrange (small_strain sees its second-order stretch, ~th^2 / 2 = 4.5 % strain).
TEST(MpsKinematics, RigidMotionsInTheFormThatApplies) {
    one_thread();
    for (const Case& c : cases()) {
        for (Kinematics k : {Kinematics::small_strain, Kinematics::green_lagrange}) {
            Operator op(settings(c, k, 24, 14));
            const auto n = static_cast<std::size_t>(op.size());
            const double scale = scale_of(op.settings());
            const double th = 0.3, cs = std::cos(th), sn = std::sin(th), x0 = 7e-4, z0 = 3e-4;
            Field trans(n), lin(n), fin(n);
            for (std::size_t p = 0; p < n; ++p) {
                const double x = op.x1()[p] - x0, z = op.x3()[p] - z0;
                trans.u1[p] = 3e-6, trans.u3[p] = -2e-6;
                lin.u1[p] = -th * z, lin.u3[p] = th * x;
                fin.u1[p] = cs * x - sn * z - x, fin.u3[p] = sn * x + cs * z - z;
            }
            EXPECT_EQ(field_max(accel(op, trans)), 0.0) << c.label() << " " << to_string(k);
            const double a_fin = field_max(accel(op, fin)) / scale;
            if (k == Kinematics::small_strain) {
                const double a_lin = field_max(accel(op, lin)) / scale;
                std::printf("[ info ] %s small_strain: linearised rotation |a| = %.2e, finite 0.3 rad %.2e (x C11 / "
                            "rho l0)\n", c.label().c_str(), a_lin, a_fin);
                EXPECT_LT(a_lin, tiers::kernel) << c.label();
                EXPECT_GT(a_fin, 1e-3) << c.label();
            } else {
                std::printf("[ info ] %s green_lagrange: finite 0.3 rad |a| = %.2e\n", c.label().c_str(), a_fin);
                EXPECT_LT(a_fin, tiers::kernel) << c.label();
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The hard case of green_lagrange: a free block spinning through a finite rotation.
//
// The block (a 16 x 16 lattice, every face free) starts undeformed with the rigid rotation's
// velocity v = omega x (r - r_c) and turns through 1 rad in 2000 steps of dt = 0.4 l0 / c_P. In
// green_lagrange it must stay rigid (each particle's distance from the centre within 1e-3 of its
// own, the centrifugal stretch at a rim speed of ~50 m/s being ~1e-4) and keep its energy (the
// variational variants' force is the exact gradient of one energy; the leap-frog's energy error
// oscillates at O(dt^2) without drift). The energy is computed here from (V1-V4) independently of
// the kernels, and first checked to be the potential of their force (a central difference).
// small_strain, run the same way, is the contrast: a rotation is not a zero mode of it, the block
// stretches (at 1 rad each distance grows towards sqrt(2)), so the test can tell them apart.
namespace {

constexpr double rigid_distance_rel = 1e-3;
constexpr double energy_conservation_rel = 1e-4;
constexpr double gradient_check_rel = 1e-6;  // central difference at 1e-7 of the field

// (V1-V4) per unit volume and density: e(u) = sum_i v_i [Psi(E_i) + c sum_j W_ij |delta_ij|^2] / rho,
// so that v_k a_k = -de/du_k.
double variational_energy(const Operator& op, const Field& u) {
    const ModelSettings& s = op.settings();
    const VariationalParams& vp = op.variational();
    const VariationalGeometry& g = op.variational_geometry();
    const Stencil& st = op.stencil();
    const std::vector<double> vol = volume_fractions(op);
    const bool gl = vp.kinematics == Kinematics::green_lagrange;
    double e_tot = 0.0;
    for (std::int64_t k = 0; k < s.n3; ++k)
        for (std::int64_t i = 0; i < s.n1; ++i) {
            const std::int64_t p = k * s.n1 + i;
            auto each = [&](auto f) {
                for (const Offset& o : st.offsets) {
                    const std::int64_t ii = i + o.di, kk = k + o.dk;
                    if (ii < 0 || ii >= s.n1 || kk < 0 || kk >= s.n3) continue;
                    const std::int64_t j = kk * s.n1 + ii;
                    const double w = o.wl * (o.banded ? g.cls[p] : 1.0);
                    f(o, w, u.u1[j] - u.u1[p], u.u3[j] - u.u3[p]);
                }
            };
            double m11 = 0, m13 = 0, m31 = 0, m33 = 0;
            each([&](const Offset& o, double w, double d1, double d3) {
                m11 += w * d1 * o.dx, m13 += w * d1 * o.dz, m31 += w * d3 * o.dx, m33 += w * d3 * o.dz;
            });
            const double b11 = g.binv11[p], b13 = g.binv13[p], b33 = g.binv33[p];
            const double g11 = m11 * b11 + m13 * b13, g13 = m11 * b13 + m13 * b33;
            const double g31 = m31 * b11 + m33 * b13, g33 = m31 * b13 + m33 * b33;
            double e11 = g11, e33 = g33, e13 = 0.5 * (g13 + g31);
            if (gl) {
                e11 += 0.5 * (g11 * g11 + g31 * g31);
                e33 += 0.5 * (g13 * g13 + g33 * g33);
                e13 += 0.5 * (g11 * g13 + g31 * g33);
            }
            const double psi = 0.5 * (vp.C11 * e11 * e11 + 2.0 * vp.C13 * e11 * e33 + vp.C33 * e33 * e33 +
                                      4.0 * vp.C55 * e13 * e13);
            double stab = 0.0;  // sum_j W_ij 2c_CA delta_ij,C^2, A the pair's axis (a diagonal pair: all equal)
            each([&](const Offset& o, double w, double d1, double d3) {
                const double r1 = d1 - (g11 * o.dx + g13 * o.dz), r3 = d3 - (g31 * o.dx + g33 * o.dz);
                const bool along_x1 = o.dk == 0;
                stab += w * ((along_x1 ? vp.two_c11 : vp.two_c13) * r1 * r1 + (along_x1 ? vp.two_c31 : vp.two_c33) * r3 * r3);
            });
            e_tot += vol[static_cast<std::size_t>(p)] * (psi + 0.5 * stab) * vp.inv_rho;
        }
    return e_tot;
}

}  // namespace

// The oracle energy is the potential of the kernels' force, in both kinematics (a central
// difference at a finite, deformed state: 1e-2 l0 random plus a 0.3 rad rotation for green_lagrange).
TEST(MpsKinematics, ForceIsTheGradientOfTheEnergy) {
    one_thread();
    for (const Case& c : energy_cases()) {
        for (Kinematics k : {Kinematics::small_strain, Kinematics::green_lagrange}) {
            Operator op(settings(c, k, 12, 10));
            const auto n = static_cast<std::size_t>(op.size());
            const std::vector<double> vol = volume_fractions(op);
            Field u(n);
            random_field(u.u1, finite_amplitude * op.settings().l0, 7), random_field(u.u3, finite_amplitude * op.settings().l0, 8);
            if (k == Kinematics::green_lagrange)
                for (std::size_t p = 0; p < n; ++p) {
                    const double x = op.x1()[p], z = op.x3()[p], cs = std::cos(0.3), sn = std::sin(0.3);
                    u.u1[p] += cs * x - sn * z - x, u.u3[p] += sn * x + cs * z - z;
                }
            const Field a = accel(op, u);
            const double h = 1e-7 * op.settings().l0;
            double worst = 0.0;
            for (std::size_t p = 0; p < n; p += 7)
                for (int comp = 0; comp < 2; ++comp) {
                    Field up = u, um = u;
                    (comp == 0 ? up.u1 : up.u3)[p] += h;
                    (comp == 0 ? um.u1 : um.u3)[p] -= h;
                    const double de = (variational_energy(op, up) - variational_energy(op, um)) / (2 * h);
                    const double va = vol[p] * (comp == 0 ? a.u1 : a.u3)[p];
                    worst = std::max(worst, std::abs(va + de));
                }
            const double rel = worst / field_max(a);
            std::printf("[ info ] %s, %s: |v a + de/du| / |a| = %.2e\n", c.label().c_str(), to_string(k), rel);
            EXPECT_LT(rel, gradient_check_rel) << c.label() << " " << to_string(k);
        }
    }
}

TEST(MpsHardCases, FiniteRotationOfAFreeBlock) {
    one_thread();
    for (const Case& c : energy_cases()) {
        for (Kinematics k : {Kinematics::green_lagrange, Kinematics::small_strain}) {
            Operator op(settings(c, k, 16, 16));
            const ModelSettings& s = op.settings();
            const auto n = static_cast<std::size_t>(op.size());
            const std::vector<double> vol = volume_fractions(op);
            double xc = 0.0, zc = 0.0, mass = 0.0;
            for (std::size_t p = 0; p < n; ++p) xc += vol[p] * op.x1()[p], zc += vol[p] * op.x3()[p], mass += vol[p];
            xc /= mass, zc /= mass;
            const double cP = std::sqrt(s.material.C11 / s.material.rho);
            const double dt = 0.4 * s.l0 / cP;
            const int steps = 2000;
            const double omega = 1.0 / (steps * dt);  // 1 rad over the run
            Field u(n), v(n), a(n);
            for (std::size_t p = 0; p < n; ++p)
                v.u1[p] = -omega * (op.x3()[p] - zc), v.u3[p] = omega * (op.x1()[p] - xc);
            auto kinetic = [&](const Field& w) {
                double e = 0.0;
                for (std::size_t p = 0; p < n; ++p) e += 0.5 * vol[p] * (w.u1[p] * w.u1[p] + w.u3[p] * w.u3[p]);
                return e;
            };
            // Leap-frog energy at u^n: the strain energy there plus the kinetic energy of the mean
            // of the half-step velocities' product (v^{n-1/2} . v^{n+1/2}), as the solver's /energy.
            const double e0 = kinetic(v);
            double worst_energy = 0.0, worst_distance = 0.0;
            for (int step = 0; step < steps; ++step) {
                op.acceleration(u.u1, u.u3, a.u1, a.u3);
                for (std::size_t p = 0; p < n; ++p) {
                    v.u1[p] += dt * a.u1[p], v.u3[p] += dt * a.u3[p];
                    u.u1[p] += dt * v.u1[p], u.u3[p] += dt * v.u3[p];
                }
                if ((step + 1) % 100 == 0) {
                    // u^{n+1} now; its energy with the product of the velocities either side of it.
                    Field anew(n);
                    op.acceleration(u.u1, u.u3, anew.u1, anew.u3);
                    double kin = 0.0;
                    for (std::size_t p = 0; p < n; ++p) {
                        const double w1 = v.u1[p] + dt * anew.u1[p], w3 = v.u3[p] + dt * anew.u3[p];
                        kin += 0.5 * vol[p] * (v.u1[p] * w1 + v.u3[p] * w3);
                    }
                    worst_energy = std::max(worst_energy, std::abs(kin + variational_energy(op, u) - e0) / e0);
                }
            }
            for (std::size_t p = 0; p < n; ++p) {
                const double x = op.x1()[p] - xc, z = op.x3()[p] - zc;
                const double r0 = std::hypot(x, z), r = std::hypot(x + u.u1[p], z + u.u3[p]);
                if (r0 > 0.5 * s.l0) worst_distance = std::max(worst_distance, std::abs(r / r0 - 1.0));
            }
            std::printf("[ info ] %s, %s, 1 rad in %d steps: max |r/r0 - 1| = %.2e, max |E - E0| / E0 = %.2e\n",
                        c.label().c_str(), to_string(k), steps, worst_distance, worst_energy);
            if (k == Kinematics::green_lagrange) {
                EXPECT_LT(worst_distance, rigid_distance_rel) << c.label();
                EXPECT_LT(worst_energy, energy_conservation_rel) << c.label();
            } else {
                EXPECT_GT(worst_distance, 0.1) << c.label();  // sqrt(2) - 1 for a zero mode; stretched
            }
        }
    }
}
