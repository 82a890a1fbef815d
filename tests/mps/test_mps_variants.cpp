// The variational variants (corrected, drp, lsmps: the force is the gradient of one energy;
// mps/README.md "Variants"): kernel identities (tiers::kernel), the Fourier table read off the real kernels against the closed-form
// symbol derived independently (closed_form_table_rel: the probe's 1e-5 l0 amplitude and the
// table's four digits), the linearised spectrum, and the predicted stability limit against the
// observed blow-up (limit_prediction, 2 %).
//
// Closed form of the interior symbol (mps/README.md "Variants"): with the pair weights W_o,
// m2 = sum_o W_o dx_o^2, the gradient symbol g(k) = (1/m2) sum_o W_o sin(k.r_o) r_o and the
// stencil Laplacian L(k) = (2/m2) sum_o W_o (1 - cos k.r_o),
//     rho omega^2 = eig[ Gamma(g(k)) ] + kappa (L(k) - |g(k)|^2),
// Gamma the Christoffel matrix. mps/tools/drp_design.py evaluates it; the numbers asserted below
// come from there.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <complex>
#include <numbers>

#include "mps/fourier.hpp"
#include "mps/model.hpp"
#include "mps/solver.hpp"
#include "../tiers.hpp"
#include "mps_test_util.hpp"

using namespace wave::mps;
using namespace wave::mps::testing;

namespace {

namespace tiers = wave::tiers;

// Thresholds of single tests, with their reasons:
// The pair terms cancel in sum_p a_p to a few ulp of sum |a|, tighter than the kernel tier.
constexpr double pair_terms_cancel = 1e-13;
// The exact divergence is taken by central-difference quotients of the polynomials at h = 1e-5 m,
// whose own round-off is ~1e-7 of the value.
constexpr double d2_quotient_round_off = 1e-6;
// The Fourier table against the closed form: relative to the value (the probe's 1e-5 l0 amplitude
// leaves its geometric non-linearity), plus an absolute floor in percent for values near zero (the
// table's four digits).
constexpr double closed_form_table_rel = 2e-3;
constexpr double closed_form_table_abs_percent = 1e-4;
// The interior limit sampled on 24 x 24 wavevectors against the closed form's four digits.
constexpr double interior_limit_closed_form = 2e-3;
// Eigenvalues of the dense linearised operator below this fraction of the top one are zero to the
// difference quotient's round-off (the rigid motions).
constexpr double zero_eigenvalue = 1e-9;

ModelSettings variant_lattice(Variant v, std::int64_t n1, std::int64_t n3, wave::Material m = steel(),
                              Boundary b = Boundary::cell) {
    ModelSettings s = lattice(n1, n3, NeighbourPath::stencil, Rotation::polar, m);
    s.variant = v;
    s.boundary = b;
    return s;
}

constexpr Variant kVariants[] = {Variant::corrected, Variant::drp, Variant::lsmps};

// The dense linearised operator K (a = -K u) by columns, from the symmetric difference
// (a(eps e) - a(-eps e)) / 2 eps, which removes the Green-Lagrange quadratic term exactly.
Eigen::MatrixXd dense_operator(Operator& op) {
    const auto n = static_cast<std::size_t>(op.size());
    Eigen::MatrixXd K(2 * n, 2 * n);
    std::vector<double> u1(n), u3(n), a1(n), a3(n), b1(n), b3(n);
    const double eps = 1e-10;
    for (std::size_t c = 0; c < 2 * n; ++c) {
        std::fill(u1.begin(), u1.end(), 0.0), std::fill(u3.begin(), u3.end(), 0.0);
        (c < n ? u1[c] : u3[c - n]) = eps;
        op.acceleration(u1, u3, a1, a3);
        (c < n ? u1[c] : u3[c - n]) = -eps;
        op.acceleration(u1, u3, b1, b3);
        for (std::size_t r = 0; r < n; ++r)
            K(r, c) = -(a1[r] - b1[r]) / (2 * eps), K(r + n, c) = -(a3[r] - b3[r]) / (2 * eps);
    }
    return K;
}

}  // namespace

// Rigid motions give zero force at every particle, surface and corners included: a translation,
// and a finite rotation of 0.3 rad about an arbitrary point (G = R - I exactly, Green-Lagrange
// E = 0, P = 0, Y = -2c (R - I): every pair term cancels). Tier tiers::kernel of C11 / (rho l0), the
// acceleration of a unit strain change over one spacing (as the seed's MpsKernels test). The finite
// rotation is a rigid motion of green_lagrange only (test_mps_kinematics, RigidMotionsInTheFormThatApplies:
// small_strain's are the translations and the linearised rotations).
TEST(MpsVariants, RigidMotionGivesZeroForce) {
    for (Variant v : kVariants) {
        for (Boundary lattice : {Boundary::cell, Boundary::face}) {
            // On the face lattice each particle's energy is zero for them, so every share the
            // volume correction moves is zero too.
            ModelSettings ms = variant_lattice(v, 24, 14, steel(), lattice);
            ms.kinematics = Kinematics::green_lagrange;
            Operator op(ms);
            const auto n = static_cast<std::size_t>(op.size());
            std::vector<double> u1(n), u3(n), a1(n), a3(n);
            const double scale = op.settings().material.C11 / op.settings().material.rho / op.settings().l0;
            const double th = 0.3, c = std::cos(th), s = std::sin(th), x0 = 7e-4, z0 = 3e-4;
            for (int motion = 0; motion < 2; ++motion) {
                for (std::size_t p = 0; p < n; ++p) {
                    const double x = op.x1()[p] - x0, z = op.x3()[p] - z0;
                    u1[p] = motion == 0 ? 3e-6 : c * x - s * z - x;
                    u3[p] = motion == 0 ? -2e-6 : s * x + c * z - z;
                }
                op.acceleration(u1, u3, a1, a3);
                const double worst = std::max(max_abs(a1), max_abs(a3));
                std::printf("[ info ] %s, %s lattice, %s: max |a| = %.2e (scale %.2e)\n", to_string(v),
                            to_string(lattice), motion == 0 ? "translation" : "rotation 0.3 rad", worst, scale);
                if (motion == 0) {
                    EXPECT_EQ(worst, 0.0);
                } else {
                    EXPECT_LT(worst, tiers::kernel * scale);
                }
            }
        }
    }
}

// Exact linear momentum: the pair terms are antisymmetric, so sum_p m_p a_p = 0 for any field (here
// random, finite amplitude so the Green-Lagrange terms count), to round-off of sum m |a|; on the
// face lattice m_p = rho v_p l0^2 (the volume correction's shares are antisymmetric too).
TEST(MpsVariants, ForcesSumToZero) {
    for (Variant v : kVariants) {
        for (Boundary lattice : {Boundary::cell, Boundary::face}) {
            Operator op(variant_lattice(v, 23, 17, steel(), lattice));
            const auto n = static_cast<std::size_t>(op.size());
            const std::vector<double> m = volume_fractions(op);
            std::vector<double> u1(n), u3(n), a1(n), a3(n);
            random_field(u1, 1e-6, 3), random_field(u3, 1e-6, 4);
            op.acceleration(u1, u3, a1, a3);
            double s1 = 0, s3 = 0, sa = 0;
            for (std::size_t p = 0; p < n; ++p)
                s1 += m[p] * a1[p], s3 += m[p] * a3[p], sa += m[p] * (std::abs(a1[p]) + std::abs(a3[p]));
            std::printf("[ info ] %s, %s lattice: |sum m a| / sum m |a| = %.2e, %.2e\n", to_string(v),
                        to_string(lattice), std::abs(s1) / sa, std::abs(s3) / sa);
            EXPECT_LT(std::abs(s1), pair_terms_cancel * sa);
            EXPECT_LT(std::abs(s3), pair_terms_cancel * sa);
        }
    }
}

// (V1): the least-squares gradient is exact for every linear field at every particle, the faces
// and corners included (read through the kernel with C = 0, 2c = -rho: then Y = G). The variants
// whose operator holds B (lsmps's fit, of order 2, is LsmpsFitExactForQuadraticsEverywhere).
TEST(MpsVariants, GradientExactForLinearFieldsEverywhere) {
    for (Variant v : {Variant::corrected, Variant::drp}) {
        Operator op(variant_lattice(v, 20, 13));
        const auto n = static_cast<std::size_t>(op.size());
        const double g11 = 3e-4, g13 = -2e-4, g31 = 1.5e-4, g33 = -5e-4;
        std::vector<double> u1(n), u3(n), y11(n), y13(n), y31(n), y33(n);
        for (std::size_t p = 0; p < n; ++p) {
            u1[p] = 1e-6 + g11 * op.x1()[p] + g13 * op.x3()[p];
            u3[p] = -2e-6 + g31 * op.x1()[p] + g33 * op.x3()[p];
        }
        VariationalParams vp;
        vp.inv_rho = 1.0, vp.two_c11 = vp.two_c13 = vp.two_c31 = vp.two_c33 = -1.0;  // C = 0: Y = G
        variational_gradient_stencil(op.stencil(), vp, op.variational_geometry(), u1, u3, y11, y13, y31, y33);
        double worst = 0.0;
        for (std::size_t p = 0; p < n; ++p)
            worst = std::max({worst, std::abs(y11[p] - g11), std::abs(y13[p] - g13), std::abs(y31[p] - g31),
                              std::abs(y33[p] - g33)});
        std::printf("[ info ] %s: max gradient error of a linear field over all %zu particles %.2e\n", to_string(v), n,
                    worst);
        EXPECT_LT(worst, tiers::kernel * 5e-4);  // relative to the largest gradient
    }
}

// Interior exactness of the linearised force: for a quadratic field (corrected, drp) and a cubic
// one (drp: its axis stencil's gradient is the fourth-order central difference) rho a equals the
// exact divergence of C : grad u at every particle with full support through both passes.
// The symmetric difference removes the Green-Lagrange term; d2_quotient_round_off relative
// (round-off of the difference quotients).
TEST(MpsVariants, InteriorForceExactForPolynomials) {
    for (Variant v : kVariants) {
        for (int degree : {2, 3}) {
            if (degree == 3 && v != Variant::drp) continue;
            Operator op(variant_lattice(v, 21, 19));
            const wave::Material& m = op.settings().material;
            const auto n = static_cast<std::size_t>(op.size());
            std::vector<double> u1(n), u3(n), a1(n), a3(n), b1(n), b3(n);
            // u1 = c1 x^2 + c2 x z + c3 z^2 (+ d x^3 + e x z^2 ...), u3 likewise; scaled to strain 1e-6.
            const double L = 1e-3, e = 1e-7;
            auto f1 = [&](double x, double z) {
                x /= L, z /= L;
                double r = 0.7 * x * x - 0.4 * x * z + 0.9 * z * z;
                if (degree == 3) r += 0.5 * x * x * x - 0.3 * x * z * z + 0.2 * z * z * z;
                return e * L * r;
            };
            auto f3 = [&](double x, double z) {
                x /= L, z /= L;
                double r = -0.3 * x * x + 0.8 * x * z + 0.5 * z * z;
                if (degree == 3) r += -0.4 * x * x * z + 0.6 * x * z * z + 0.1 * x * x * x;
                return e * L * r;
            };
            for (std::size_t p = 0; p < n; ++p) u1[p] = f1(op.x1()[p], op.x3()[p]), u3[p] = f3(op.x1()[p], op.x3()[p]);
            op.acceleration(u1, u3, a1, a3);
            for (std::size_t p = 0; p < n; ++p) u1[p] = -u1[p], u3[p] = -u3[p];
            op.acceleration(u1, u3, b1, b3);
            // Exact: rho a1 = C11 u1,11 + C55 u1,33 + (C13 + C55) u3,13, rho a3 = C55 u3,11 + C33 u3,33 + (C13 + C55) u1,13
            // (second derivatives by central differences of the polynomials: exact to round-off for cubics).
            const double h = 1e-5;
            auto d2 = [&](auto&& f, double x, double z, int a, int b) {
                const double ex = (a == 0 ? h : 0), ez = (a == 1 ? h : 0), fx = (b == 0 ? h : 0), fz = (b == 1 ? h : 0);
                return (f(x + ex + fx, z + ez + fz) - f(x + ex - fx, z + ez - fz) - f(x - ex + fx, z - ez + fz) +
                        f(x - ex - fx, z - ez - fz)) / (4 * h * h);
            };
            double worst = 0.0, scale = 0.0;
            int checked = 0;
            const std::int64_t margin = 2 * 2;  // two chained passes of radius 2
            for (std::size_t p = 0; p < n; ++p) {
                const std::int64_t i = static_cast<std::int64_t>(p) % 21, k = static_cast<std::int64_t>(p) / 21;
                if (i < margin || i >= 21 - margin || k < margin || k >= 19 - margin) continue;
                const double x = op.x1()[p], z = op.x3()[p];
                const double ex1 = (m.C11 * d2(f1, x, z, 0, 0) + m.C55 * d2(f1, x, z, 1, 1) + (m.C13 + m.C55) * d2(f3, x, z, 0, 1)) / m.rho;
                const double ex3 = (m.C55 * d2(f3, x, z, 0, 0) + m.C33 * d2(f3, x, z, 1, 1) + (m.C13 + m.C55) * d2(f1, x, z, 0, 1)) / m.rho;
                const double h1 = 0.5 * (a1[p] - b1[p]), h3 = 0.5 * (a3[p] - b3[p]);
                worst = std::max({worst, std::abs(h1 - ex1), std::abs(h3 - ex3)});
                scale = std::max({scale, std::abs(ex1), std::abs(ex3)});
                ++checked;
            }
            std::printf("[ info ] %s, degree %d: max |rho a - div(C:grad u)| / max = %.2e over %d interior particles\n",
                        to_string(v), degree, worst / scale, checked);
            EXPECT_GT(checked, 50);
            EXPECT_LT(worst, d2_quotient_round_off * scale);
        }
    }
}

// Fourier table of the interior operator (isotropic lambda = mu, the spec's case) read off the
// kernels, against the closed-form symbol (mps/tools/drp_design.py; numbers in %, along x1 and
// at 45 degrees, S then P). closed_form_table_rel of the value.
TEST(MpsVariants, FourierTableMatchesClosedForm) {
    struct Row {
        Variant v;
        double ppw;
        double s0, p0, s45, p45;
    };
    // Closed form (drp_design.py --check): corrected kappa = 2 C55 has the seed's P branch exactly.
    const Row rows[] = {
        {Variant::corrected, 10, 3.1729, -3.4882, 2.8919, -3.1587},
        {Variant::corrected, 20, 0.8704, -0.8914, 0.7907, -0.8085},
        {Variant::drp, 10, 0.0522, -0.3212, 0.0136, -0.0845},
        {Variant::drp, 20, 0.0035, -0.0225, 0.0009, -0.0062},
        // lsmps: no closed form here (its residual removes the quadratic part, so kappa enters only
        // at O(k^6) and the wide gradient stencil's error shows): regression of this operator.
        {Variant::lsmps, 10, -6.8860, -6.9603, -6.1193, -6.2600},
        {Variant::lsmps, 20, -1.7769, -1.7817, -1.6045, -1.6134},
    };
    for (const Row& r : rows) {
        ModelSettings s = variant_lattice(r.v, 17, 17, lambda_equals_mu());
        PlaneWaveSymbol sym(s);
        const auto a = sym.phase_error(r.ppw, 0.0), d = sym.phase_error(r.ppw, std::numbers::pi / 4);
        std::printf("[ info ] %-9s %2.0f ppw: S %+.4f %% / %+.4f %% (x1 / 45 deg), P %+.4f %% / %+.4f %%\n",
                    to_string(r.v), r.ppw, 100 * a[0], 100 * d[0], 100 * a[1], 100 * d[1]);
        const double tol = closed_form_table_rel, floor = closed_form_table_abs_percent;
        EXPECT_NEAR(100 * a[0], r.s0, tol * std::abs(r.s0) + floor);
        EXPECT_NEAR(100 * a[1], r.p0, tol * std::abs(r.p0) + floor);
        EXPECT_NEAR(100 * d[0], r.s45, tol * std::abs(r.s45) + floor);
        EXPECT_NEAR(100 * d[1], r.p45, tol * std::abs(r.p45) + floor);
    }
}

// The interior stability limit max_k omega over the Brillouin zone against the closed form.
TEST(MpsVariants, InteriorStabilityLimit) {
    one_thread();
    for (auto [v, expect] : {std::pair{Variant::corrected, 1.0558}, std::pair{Variant::drp, 0.8713}}) {
        PlaneWaveSymbol sym(variant_lattice(v, 17, 17, lambda_equals_mu()));
        const double lim = sym.interior_limit(24);
        std::printf("[ info ] %s: interior dt_max = %.4f l0 / c_P (lambda = mu)\n", to_string(v), lim);
        EXPECT_NEAR(lim, expect, interior_limit_closed_form * expect);
    }
}

// drp's axis moduli (model.hpp AxisModuli) on CFRP (cfrp_plate's constants), tier: kernel symbol
// against the closed form (closed_form_table_rel). The rule gives k11 = kappa (1.2 C11 would stiffen
// the checkerboard mode beyond the isotropic operator's stiffest), k13 = k31 = 1.2 C55, k33 = 1.2 C33
// (exact products of the constants); the symbol read off the kernels matches drp_design.py
// --check-axis along x1, at 45 degrees and along x3 (along x3 at 10 ppw -0.003 % for both branches,
// sixth order; the isotropic kappa's P there is -0.27 %, drp_design.py phase_errors); the interior limit
// stays the isotropic operator's to 1 %; the dense operator of a free-faced plate, on both lattices,
// stays symmetric (times the volume fractions) and positive with its three rigid modes.
TEST(MpsVariants, AxisModuliOnCfrp) {
    one_thread();
    const wave::Material m = cfrp();
    ModelSettings s = variant_lattice(Variant::drp, 17, 17, m);
    const double kappa = variant_kappa(s);
    s.stabilisation = Stabilisation::axis;
    const AxisModuli am = axis_moduli(s);
    EXPECT_EQ(am.k11, kappa);
    EXPECT_EQ(am.k13, 1.2 * m.C55);
    EXPECT_EQ(am.k31, 1.2 * m.C55);
    EXPECT_EQ(am.k33, 1.2 * m.C33);
    struct Row {
        double ppw;
        double s[3], p[3];  // x1, 45 degrees, x3 (%)
    };
    const Row rows[] = {
        {10, {-0.0028, 0.0108, -0.0028}, {-0.4792, -0.1198, -0.0028}},
        {20, {-0.0004, 0.0007, -0.0004}, {-0.0335, -0.0088, -0.0004}},
    };
    PlaneWaveSymbol sym(s);
    for (const Row& r : rows)
        for (int d = 0; d < 3; ++d) {
            const auto e = sym.phase_error(r.ppw, std::numbers::pi / 4 * d);
            std::printf("[ info ] drp/axis CFRP %2.0f ppw, %2d deg: S %+.4f %%, P %+.4f %%\n", r.ppw, 45 * d, 100 * e[0],
                        100 * e[1]);
            const double tol = closed_form_table_rel, floor = closed_form_table_abs_percent;
            EXPECT_NEAR(100 * e[0], r.s[d], tol * std::abs(r.s[d]) + floor);
            EXPECT_NEAR(100 * e[1], r.p[d], tol * std::abs(r.p[d]) + floor);
        }
    ModelSettings iso = s;
    iso.stabilisation = Stabilisation::isotropic;
    const double lim_axis = sym.interior_limit(24), lim_iso = PlaneWaveSymbol(iso).interior_limit(24);
    std::printf("[ info ] drp CFRP interior limit: axis %.4f, isotropic %.4f l0 / c_P\n", lim_axis, lim_iso);
    EXPECT_GT(lim_axis, 0.99 * lim_iso);
    for (Boundary b : {Boundary::cell, Boundary::face}) {
        ModelSettings ms = variant_lattice(Variant::drp, 20, 12, m, b);
        ms.stabilisation = Stabilisation::axis;
        Operator op(ms);
        // v K (v the volume fractions: 1/2 on a face, 1/4 at a corner) is the energy's Hessian
        Eigen::MatrixXd K = dense_operator(op);
        const auto n = static_cast<Eigen::Index>(op.size());
        for (Eigen::Index r = 0; r < 2 * n; ++r) K.row(r) *= op.volumes().volume(r % n);
        Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (K + K.transpose()));
        const Eigen::VectorXd ev = es.eigenvalues();
        int zero = 0;
        for (int i = 0; i < ev.size(); ++i) zero += std::abs(ev(i)) < zero_eigenvalue * ev(ev.size() - 1);
        EXPECT_LT((K - K.transpose()).norm() / K.norm(), tiers::kernel) << to_string(b);
        EXPECT_GT(ev(0), -zero_eigenvalue * ev(ev.size() - 1)) << to_string(b);
        EXPECT_EQ(zero, 3) << to_string(b);
    }
}

// The linearised operator on a 20 x 12 plate with all four faces (dense): symmetric (the force is
// the gradient of an energy) and positive semi-definite, so its spectrum is real: no growth, unlike
// the seed's polar rotation (test_mps_dispersion, LinearisedSpectrum). Three zero modes (rigid
// motions). Printed: the top frequency against the interior limit (surface modes are stiffer).
// In both kinematics (small_strain's operator is green_lagrange's linearisation at rest).
TEST(MpsVariants, LinearisedOperatorSymmetricPositive) {
    one_thread();
    for (Kinematics kin : {Kinematics::small_strain, Kinematics::green_lagrange})
    for (Variant v : kVariants) {
        for (const wave::Material& m : {steel(), cfrp()}) {
            ModelSettings ms = variant_lattice(v, 20, 12, m);
            ms.kinematics = kin;
            Operator op(ms);
            Eigen::MatrixXd K = dense_operator(op);
            const double asym = (K - K.transpose()).norm() / K.norm();
            Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (K + K.transpose()));
            const Eigen::VectorXd ev = es.eigenvalues();
            const double wmax = std::sqrt(ev(ev.size() - 1));
            int zero = 0;
            for (int i = 0; i < ev.size(); ++i) zero += std::abs(ev(i)) < zero_eigenvalue * ev(ev.size() - 1);
            const double cP = std::sqrt(m.C11 / m.rho);
            // Where the top mode lives: its largest component's particle.
            Eigen::Index arg = 0;
            es.eigenvectors().col(ev.size() - 1).cwiseAbs().maxCoeff(&arg);
            const auto pidx = arg % op.size();
            std::printf("[ info ] %s %s, C11/C55 = %.1f: |K - K^T| / |K| = %.1e, min eig %.2e (x omega_max^2), %d zero "
                        "modes, dt_limit = %.4f l0/c_P, top mode at particle (%lld, %lld)\n",
                        to_string(v), to_string(kin), m.C11 / m.C55, asym, ev(0) / ev(ev.size() - 1), zero, 2.0 / wmax * cP / op.settings().l0,
                        static_cast<long long>(pidx % 20), static_cast<long long>(pidx / 20));
            EXPECT_LT(asym, tiers::kernel);
            EXPECT_GT(ev(0), -zero_eigenvalue * ev(ev.size() - 1));
            EXPECT_EQ(zero, 3);
        }
    }
}

// Power iteration on the whole free-faced lattice against the observed blow-up of the time loop
// (as test_mps_dispersion's PowerIterationMatchesObservedBlowUp for the seed).
TEST(MpsVariants, PowerIterationMatchesObservedBlowUp) {
    one_thread();
    for (Variant v : kVariants) expect_predicted_limit_observed(variant_lattice(v, 30, 18), to_string(v));
}

// The seed stays the default and its kernels untouched: a variant-free settings object is the
// seed, and refusing combinations is done by the operator (the list path).
TEST(MpsVariants, SeedDefaultAndListPathRefused) {
    EXPECT_EQ(ModelSettings{}.variant, Variant::seed);
    ModelSettings s = variant_lattice(Variant::corrected, 10, 10);
    s.path = NeighbourPath::list;
    EXPECT_THROW(Operator{s}, wave::BadInput);
    s.variant = Variant::lsmps;
    EXPECT_THROW(Operator{s}, wave::BadInput);
    s.variant = Variant::drp;
    EXPECT_THROW(Operator{s}, wave::BadInput);
}

// (L1): lsmps's second-order fit is exact for every quadratic field at every particle, faces and
// corners included: gradient and second derivatives (read through the kernel with C = 0,
// 2c = -rho: then Y = C, the fit's coefficients).
TEST(MpsVariants, LsmpsFitExactForQuadraticsEverywhere) {
    Operator op(variant_lattice(Variant::lsmps, 19, 13));
    const auto n = static_cast<std::size_t>(op.size());
    const double l0 = op.settings().l0, e = 1e-4, L = 1e-3;
    // u1 = e L (a1 X + b1 Z + c1 X^2 + d1 X Z + f1 Z^2), X = x / L, likewise u3.
    const double A[2][5] = {{0.3, -0.2, 0.7, -0.4, 0.9}, {0.15, -0.5, -0.3, 0.8, 0.5}};
    std::vector<double> u1(n), u3(n), y(10 * n);
    for (std::size_t p = 0; p < n; ++p) {
        const double X = op.x1()[p] / L, Z = op.x3()[p] / L;
        u1[p] = e * L * (A[0][0] * X + A[0][1] * Z + A[0][2] * X * X + A[0][3] * X * Z + A[0][4] * Z * Z);
        u3[p] = e * L * (A[1][0] * X + A[1][1] * Z + A[1][2] * X * X + A[1][3] * X * Z + A[1][4] * Z * Z);
    }
    VariationalParams vp;
    vp.inv_rho = 1.0, vp.two_c = -1.0;
    lsmps_fit_stencil(op.stencil(), vp, op.lsmps_geometry(), u1, u3, y);
    double worst = 0.0;
    for (std::size_t p = 0; p < n; ++p) {
        const double X = op.x1()[p] / L, Z = op.x3()[p] / L;
        for (int a = 0; a < 2; ++a) {
            // C's columns: du/dx, du/dz, l0 d2u/dx2, l0 d2u/dxdz, l0 d2u/dz2 (phi scaled by 1/l0)
            const double ex[5] = {e * (A[a][0] + 2 * A[a][2] * X + A[a][3] * Z), e * (A[a][1] + A[a][3] * X + 2 * A[a][4] * Z),
                                  e / L * 2 * A[a][2] * l0, e / L * A[a][3] * l0, e / L * 2 * A[a][4] * l0};
            for (int b = 0; b < 5; ++b) worst = std::max(worst, std::abs(y[(5 * a + b) * n + p] - ex[b]));
        }
    }
    std::printf("[ info ] lsmps: max error of the second-order fit of a quadratic field over all %zu particles %.2e "
                "(field gradients ~%.0e)\n", n, worst, e);
    EXPECT_LT(worst, tiers::kernel * e);
}

// ---------------------------------------------------------------------------------------------
// The face-aligned lattice (mps.boundary = face; kernels.hpp FaceVolumes): particles on the faces
// with volume fractions 1/2 (faces) and 1/4 (corners). The same identities as the cell lattice's,
// with the masses rho v_p l0^2 where they enter.

// The lattice: n + 1 particles per side with positions i l0, the faces and corners included;
// fractions 1/2 on the faces, 1/4 at the corners, summing to the plate's area. Exact (kernel tier
// is not needed: these are products of halves).
TEST(MpsFaceLattice, PositionsAndVolumes) {
    Operator op(variant_lattice(Variant::drp, 11, 7, steel(), Boundary::face));
    const double l0 = op.settings().l0;
    EXPECT_EQ(op.x1()[0], 0.0);
    EXPECT_EQ(op.x3()[0], 0.0);
    EXPECT_DOUBLE_EQ(op.x1()[10], 10 * l0);
    EXPECT_DOUBLE_EQ(op.x3()[6 * 11], 6 * l0);
    const std::vector<double> v = volume_fractions(op);
    double area = 0.0;
    for (double x : v) area += x;
    EXPECT_EQ(area, 10.0 * 6.0);  // (n1 - 1)(n3 - 1) cells
    EXPECT_EQ(v[0], 0.25);
    EXPECT_EQ(v[5], 0.5);
    EXPECT_EQ(v[3 * 11 + 5], 1.0);
    EXPECT_EQ(op.volumes().index.size(), std::size_t{2 * 11 + 2 * 7 - 4});
    // The cell lattice has no partial volumes, and the seed refuses the face lattice.
    EXPECT_TRUE(Operator(variant_lattice(Variant::drp, 11, 7)).volumes().index.empty());
    ModelSettings seed = variant_lattice(Variant::seed, 11, 7, steel(), Boundary::face);
    EXPECT_THROW(Operator{seed}, wave::BadInput);
}

// One energy under the mass matrix M = diag(v): the stiffness M K (a = -K u) is symmetric and
// positive semi-definite with exactly the three rigid zero modes, so the generalised spectrum is
// real (the leap-frog conserves energy). Without the correction (every v = 1 on the face lattice's
// positions) M K would be symmetric too, so the test also checks that the correction is the
// gradient of the weighted energy: K must not be symmetric by itself (the masses differ).
TEST(MpsFaceLattice, LinearisedOperatorSymmetricUnderTheMasses) {
    one_thread();
    for (Kinematics kin : {Kinematics::small_strain, Kinematics::green_lagrange})
    for (Variant v : kVariants) {
        for (const wave::Material& m : {steel(), cfrp()}) {
            ModelSettings ms = variant_lattice(v, 20, 12, m, Boundary::face);
            ms.kinematics = kin;
            Operator op(ms);
            const Eigen::MatrixXd K = dense_operator(op);
            const std::vector<double> vol = volume_fractions(op);
            Eigen::VectorXd mv(K.rows());
            for (std::size_t p = 0; p < vol.size(); ++p) mv(p) = vol[p], mv(p + vol.size()) = vol[p];
            const Eigen::MatrixXd MK = mv.asDiagonal() * K;
            const double asym = (MK - MK.transpose()).norm() / MK.norm();
            const double asym_k = (K - K.transpose()).norm() / K.norm();
            // M^-1/2 (M K) M^-1/2: symmetric, the same spectrum as K.
            const Eigen::VectorXd is = mv.cwiseSqrt().cwiseInverse();
            Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(is.asDiagonal() * (0.5 * (MK + MK.transpose())) *
                                                              is.asDiagonal());
            const Eigen::VectorXd ev = es.eigenvalues();
            int zero = 0;
            for (int i = 0; i < ev.size(); ++i) zero += std::abs(ev(i)) < zero_eigenvalue * ev(ev.size() - 1);
            const double cP = std::sqrt(m.C11 / m.rho);
            std::printf("[ info ] %s %s face lattice, C11/C55 = %.1f: |MK - (MK)^T| / |MK| = %.1e (|K - K^T| / |K| = "
                        "%.1e), min eig %.2e (x omega_max^2), %d zero modes, dt_limit = %.4f l0/c_P\n",
                        to_string(v), to_string(kin), m.C11 / m.C55, asym, asym_k, ev(0) / ev(ev.size() - 1), zero,
                        2.0 / std::sqrt(ev(ev.size() - 1)) * cP / op.settings().l0);
            EXPECT_LT(asym, tiers::kernel);
            EXPECT_GT(asym_k, 1e-3);
            EXPECT_GT(ev(0), -zero_eigenvalue * ev(ev.size() - 1));
            EXPECT_EQ(zero, 3);
        }
    }
}

// The power iteration's limit against the observed blow-up on the face lattice (limit_prediction).
TEST(MpsFaceLattice, PowerIterationMatchesObservedBlowUp) {
    one_thread();
    for (Variant v : kVariants)
        expect_predicted_limit_observed(variant_lattice(v, 30, 18, steel(), Boundary::face),
                                        std::string(to_string(v)) + " face lattice");
}
