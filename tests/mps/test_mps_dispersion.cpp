// Plane-wave (Fourier) analysis of the MPS operator itself (tier: analytic, ~1e-2) and the
// stable step from power iteration against the observed blow-up.
//
// The symbol is read off the real kernels: a plane wave u = eps cos(k.(x - x_c)) e_m (and sin)
// on a lattice whose centre particle is three stencil radii from every face (the step chains
// three neighbour passes), and a_c = -D(k) u_c there. D(k) is 2x2; its eigenvalues are omega^2.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <complex>
#include <numbers>

#include "../tiers.hpp"
#include "mps/fourier.hpp"
#include "mps/model.hpp"
#include "mps/solver.hpp"
#include "mps_test_util.hpp"

using namespace wave::mps;
using namespace wave::mps::testing;

namespace {

namespace tiers = wave::tiers;

// Thresholds of single tests, with their reasons:
// The probe's 1e-5 l0 amplitude leaves the rotation's non-linearity in the sin response: Im D stays
// below this fraction of Re D (a centrosymmetric stencil has a real symbol).
constexpr double imag_symbol_non_linearity = 1e-6;
// formulation.md quotes the phase-velocity errors to one digit in percent, and the interior limit
// "about 1.06": bands around the quoted values.
constexpr double quoted_phase_error_band = 0.005;
constexpr double quoted_limit_band = 0.02;
// The polar seed's linearised operator: mps/README.md measures |K - K^T| / |K| ~ 2 % on the
// 20 x 12 plate; the band is the quote's one digit.
constexpr double polar_asymmetry_quoted = 0.02;
constexpr double polar_asymmetry_band = 0.005;
// ... and its surface flutter mode's e-folding time "~7 us at l0 = 0.1 mm" (us), to that digit.
constexpr double polar_efolding_quoted_us = 7.0;
constexpr double polar_efolding_band_us = 0.5;
// A real spectrum: the zero modes (rigid motions) give the sqrt of round-off-sized negative
// eigenvalues, far below this fraction of omega_max.
constexpr double real_spectrum_round_off = 1e-6;

struct Symbol {
    explicit Symbol(Rotation rot, wave::Material m) {
        ModelSettings s = lattice(17, 17, NeighbourPath::stencil, rot, m);
        s.n0_interior = true;  // the interior operator
        op = std::make_unique<Operator>(s);
        const auto n = static_cast<std::size_t>(op->size());
        u1.resize(n), u3.resize(n), a1.resize(n), a3.resize(n);
        centre = 8 * 17 + 8;
    }
    // omega^2 (ascending) at wavevector (k1, k3).
    Eigen::Vector2d omega2(double k1, double k3) {
        const double eps = 1e-9;  // 1e-5 l0: the rotation's non-linearity is ~1e-5 relative
        const double xc = op->x1()[centre], zc = op->x3()[centre];
        Eigen::Matrix2d re, im;
        for (int m = 0; m < 2; ++m)
            for (int part = 0; part < 2; ++part) {
                for (std::size_t p = 0; p < u1.size(); ++p) {
                    const double ph = k1 * (op->x1()[p] - xc) + k3 * (op->x3()[p] - zc);
                    const double f = eps * (part == 0 ? std::cos(ph) : std::sin(ph));
                    u1[p] = m == 0 ? f : 0.0;
                    u3[p] = m == 1 ? f : 0.0;
                }
                op->acceleration(u1, u3, a1, a3);
                Eigen::Matrix2d& M = part == 0 ? re : im;
                M(0, m) = -a1[centre] / eps;
                M(1, m) = -a3[centre] / eps;
            }
        // sin input: a_c = -Im(D) eps; D of a centrosymmetric stencil is real, Im(D) ~ 0.
        EXPECT_LE(im.norm(), imag_symbol_non_linearity * re.norm());
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(0.5 * (re + re.transpose()));
        return es.eigenvalues();
    }
    std::unique_ptr<Operator> op;
    std::vector<double> u1, u3, a1, a3;
    std::size_t centre = 0;
};

// rho D(k) evaluated independently of PlaneWaveSymbol::symbol (which reads the response of one
// centre particle of a 17 x 17 lattice): the Rayleigh-Ritz projection of the real operator onto the
// discrete plane waves eps e_m cos(k.x) and eps e_m sin(k.x) over an interior patch of a larger
// lattice, every patch particle three stencil radii from the faces (the step chains three neighbour
// passes), where the operator is translation invariant. For such an operator, a = -D u, so
//   -sum_p [cos_p e_m'.a(cos e_m)_p + sin_p e_m'.a(sin e_m)_p] / (eps^2 N) = Re D_m'm
// on any patch (cos^2 + sin^2 = 1 at each particle). The response is the symmetric difference
// (a(u) - a(-u)) / 2 at eps = 1e-8 l0: it removes the rotation's even-order terms exactly and
// leaves its odd ones at ~(k eps)^2 ~ 1e-16. Symmetrised as the code's symbol is.
class PatchSymbol {
public:
    explicit PatchSymbol(ModelSettings s, std::int64_t n = 29) : s_(std::move(s)) {
        s_.n1 = s_.n3 = n;
        s_.path = NeighbourPath::stencil;
        s_.jitter = 0.0;
        s_.n0_interior = true;
        op_ = std::make_unique<Operator>(s_);
        const auto m = static_cast<std::size_t>(op_->size());
        u1_.resize(m), u3_.resize(m), a1_.resize(m), a3_.resize(m), b1_.resize(m), b3_.resize(m);
        const std::int64_t margin = 3 * static_cast<std::int64_t>(std::floor(s_.re_over_l0));
        for (std::int64_t k = margin; k < n - margin; ++k)
            for (std::int64_t i = margin; i < n - margin; ++i) patch_.push_back(static_cast<std::size_t>(k * n + i));
    }
    [[nodiscard]] std::size_t patch_size() const { return patch_.size(); }
    Eigen::Matrix2d operator()(double k1, double k3) {
        const double eps = 1e-8 * s_.l0;
        Eigen::Matrix2d d = Eigen::Matrix2d::Zero();
        for (int m = 0; m < 2; ++m)
            for (int part = 0; part < 2; ++part) {
                auto wave = [&](std::size_t p) {
                    const double ph = k1 * op_->x1()[p] + k3 * op_->x3()[p];
                    return part == 0 ? std::cos(ph) : std::sin(ph);
                };
                for (double sign : {1.0, -1.0}) {
                    for (std::size_t p = 0; p < u1_.size(); ++p) {
                        u1_[p] = m == 0 ? sign * eps * wave(p) : 0.0;
                        u3_[p] = m == 1 ? sign * eps * wave(p) : 0.0;
                    }
                    op_->acceleration(u1_, u3_, sign > 0 ? a1_ : b1_, sign > 0 ? a3_ : b3_);
                }
                for (std::size_t p : patch_) {
                    const double f = wave(p);
                    d(0, m) -= f * 0.5 * (a1_[p] - b1_[p]) / eps;
                    d(1, m) -= f * 0.5 * (a3_[p] - b3_[p]) / eps;
                }
            }
        d *= s_.material.rho / static_cast<double>(patch_.size());
        return 0.5 * (d + d.transpose());
    }

private:
    ModelSettings s_;
    std::unique_ptr<Operator> op_;
    std::vector<double> u1_, u3_, a1_, a3_, b1_, b3_;
    std::vector<std::size_t> patch_;
};

}  // namespace

// formulation.md §2: re = 2.1, lambda = mu, phase velocity error about +3 % (S) and -3.5 % (P)
// at 10 particles per wavelength, +0.9 % / -0.9 % at 20. The code's symbol (PlaneWaveSymbol, the
// Fourier table's source) is checked against the independent Rayleigh-Ritz evaluation on an
// interior patch (PatchSymbol): D(k) and the phase-velocity errors to the kernel tier, along the
// axis and the diagonal (measured: within 6.2e-13, what the code's one-sided 1e-5 l0 probe leaves
// of the rotation's cubic terms at 10 particles per wavelength). The errors are then asserted on the axis against the quoted values where
// they reproduce (quoted_phase_error_band). Finding: the S branch at 10 particles per wavelength
// gives +3.64 % along x1 (+3.69 % at 45 degrees), not the quoted +3 %: printed, and held by the
// independent evaluation rather than against the quote.
TEST(MpsDispersion, PhaseVelocityErrorsReproduceSpec) {
    const ModelSettings s = lattice(17, 17, NeighbourPath::stencil, Rotation::polar, lambda_equals_mu());
    PlaneWaveSymbol code(s);
    PatchSymbol patch(s);
    ASSERT_GE(patch.patch_size(), 100u);
    const double l0 = s.l0, rho = s.material.rho;
    const double c[2] = {std::sqrt(s.material.C55 / rho), std::sqrt(s.material.C11 / rho)};  // S, P
    double err[2][2][2];  // [ppw 10, 20][axis, diagonal][S, P], independent
    for (int a = 0; a < 2; ++a)
        for (int d = 0; d < 2; ++d) {
            const double ppw = a == 0 ? 10.0 : 20.0, k = 2 * std::numbers::pi / (ppw * l0);
            const double phi = d == 0 ? 0.0 : std::numbers::pi / 4;
            const double k1 = k * std::cos(phi), k3 = k * std::sin(phi);
            const Eigen::Matrix2d D = patch(k1, k3);
            const std::array<double, 4> dc = code.symbol(k1, k3);
            for (int e = 0; e < 4; ++e)
                EXPECT_NEAR(dc[static_cast<std::size_t>(e)], D(e / 2, e % 2), tiers::kernel * D.norm())
                    << "D(" << e / 2 << ", " << e % 2 << ") at " << ppw << " ppw, phi " << phi;
            const Eigen::Vector2d w2 = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(D / rho).eigenvalues();
            const std::array<double, 2> ec = code.phase_error(ppw, phi);
            for (int b = 0; b < 2; ++b) {
                err[a][d][b] = std::sqrt(w2(b)) / (c[b] * k) - 1.0;
                EXPECT_NEAR(ec[static_cast<std::size_t>(b)], err[a][d][b], tiers::kernel)
                    << (b == 0 ? "S" : "P") << " at " << ppw << " ppw, phi " << phi;
            }
            std::printf("[ info ] %2.0f particles/wavelength, %s: S %+.2f %%, P %+.2f %% (code - patch: %.1e, %.1e)\n",
                        ppw, d == 0 ? "along x1   " : "at 45 deg  ", 100 * err[a][d][0], 100 * err[a][d][1],
                        ec[0] - err[a][d][0], ec[1] - err[a][d][1]);
        }
    EXPECT_NEAR(err[0][0][1], -0.035, quoted_phase_error_band);
    EXPECT_NEAR(err[1][0][0], +0.009, quoted_phase_error_band);
    EXPECT_NEAR(err[1][0][1], -0.009, quoted_phase_error_band);
}

// The same analysis with rotation none: the S branch runs sqrt(2) fast at long wavelengths
// (tiers::cross_method: at 40 particles per wavelength the dispersion error is far below it).
TEST(MpsDispersion, NoRotationShearWaveRunsSqrt2Fast) {
    Symbol sym(Rotation::none, lambda_equals_mu());
    const double l0 = 1e-4, k = 2 * std::numbers::pi / (40.0 * l0);
    const Eigen::Vector2d w2 = sym.omega2(k, 0.0);
    const double ratio = std::sqrt(w2(0)) / k / 1000.0;
    std::printf("[ info ] rotation none, 40 particles/wavelength: c_S(MPS) / c_S = %.4f (sqrt 2 = 1.4142)\n", ratio);
    EXPECT_NEAR(ratio, std::sqrt(2.0), tiers::cross_method * std::sqrt(2.0));
}

// Stability of the interior operator: dt_max = 2 / max_k omega(k) over the Brillouin zone,
// about 1.06 l0 / c_P for re = 2.1, lambda = mu (formulation.md §2).
TEST(MpsDispersion, InteriorStabilityLimit) {
    one_thread();
    Symbol sym(Rotation::polar, lambda_equals_mu());
    const double l0 = 1e-4, cP = std::sqrt(3.0) * 1000.0;
    double wmax2 = 0.0, k1max = 0.0, k3max = 0.0;
    const int m = 48;
    for (int a = 0; a <= m; ++a)
        for (int b = 0; b <= a; ++b) {  // the symbol has the square's symmetry
            const double k1 = std::numbers::pi / l0 * a / m, k3 = std::numbers::pi / l0 * b / m;
            const double w2 = sym.omega2(k1, k3)(1);
            if (w2 > wmax2) wmax2 = w2, k1max = k1 * l0 / std::numbers::pi, k3max = k3 * l0 / std::numbers::pi;
        }
    const double limit = 2.0 / std::sqrt(wmax2) * cP / l0;
    std::printf("[ info ] interior limit dt_max = %.4f l0/c_P (max omega at k = (%.3f, %.3f) pi/l0)\n", limit,
                k1max, k3max);
    EXPECT_NEAR(limit, 1.06, quoted_limit_band);
}

// The linearised step's spectrum (dense, on a 20 x 12 lattice with all four faces), K built column
// by column from the symmetric difference (a(eps e) - a(-eps e)) / 2 eps at eps = 1e-8 l0 (it
// removes the rotation's even-order terms; the odd ones are ~(eps/l0)^2 of K). mps/README.md:
// "`bond` and `none` are symmetric"; with polar the operator is not symmetric (|K - K^T|/|K| ~ 2 %:
// the polar rotation of a surface particle uses its deficient A_i^-1) and has complex pairs, a
// semi-discrete flutter with growth rate Im(omega) > 0, e-folding ~7 us at l0 = 0.1 mm (it scales
// with l0 / c). Asserted for every rotation option: none and bond symmetric to the kernel tier with
// a real spectrum; polar at the README's asymmetry with a growing pair of its e-folding time.
TEST(MpsDispersion, LinearisedSpectrum) {
    one_thread();
    for (Rotation rot : {Rotation::none, Rotation::bond, Rotation::polar}) {
        ModelSettings s = lattice(20, 12, NeighbourPath::stencil, rot);
        Operator op(s);
        const auto n = static_cast<std::size_t>(op.size());
        Eigen::MatrixXd K(2 * n, 2 * n);
        std::vector<double> u1(n), u3(n), a1(n), a3(n), b1(n), b3(n);
        const double eps = 1e-8 * s.l0;
        for (std::size_t c = 0; c < 2 * n; ++c) {
            std::fill(u1.begin(), u1.end(), 0.0), std::fill(u3.begin(), u3.end(), 0.0);
            (c < n ? u1[c] : u3[c - n]) = eps;
            op.acceleration(u1, u3, a1, a3);
            (c < n ? u1[c] : u3[c - n]) = -eps;
            op.acceleration(u1, u3, b1, b3);
            for (std::size_t r = 0; r < n; ++r)
                K(r, c) = -(a1[r] - b1[r]) / (2 * eps), K(r + n, c) = -(a3[r] - b3[r]) / (2 * eps);
        }
        const double asym = (K - K.transpose()).norm() / K.norm();
        Eigen::EigenSolver<Eigen::MatrixXd> es(K, false);
        double wmax = 0.0, growth = 0.0;
        for (const auto& ev : es.eigenvalues()) {
            const std::complex<double> w = std::sqrt(ev);
            wmax = std::max(wmax, std::abs(w.real()));
            growth = std::max(growth, std::abs(w.imag()));
        }
        std::printf("[ info ] %s: |K - K^T| / |K| = %.2e, max Im(omega) = %.3e 1/s (e-folding %.3g us at "
                    "l0 = 0.1 mm; omega_max %.3e)\n",
                    to_string(rot), asym, growth, growth > 0 ? 1e6 / growth : INFINITY, wmax);
        ASSERT_GT(wmax, 0.0) << to_string(rot);
        if (rot == Rotation::polar) {
            EXPECT_NEAR(asym, polar_asymmetry_quoted, polar_asymmetry_band);
            EXPECT_GT(growth, real_spectrum_round_off * wmax) << "polar: no complex pair (flutter) found";
            EXPECT_NEAR(1e6 / growth, polar_efolding_quoted_us, polar_efolding_band_us);
        } else {
            EXPECT_LT(asym, tiers::kernel) << to_string(rot);
            EXPECT_LT(growth, real_spectrum_round_off * wmax) << to_string(rot);
        }
    }
}

// Power iteration on the whole (finite, free-faced) lattice against the observed blow-up of the
// time loop: the bisected dt at which a small random state grows by 1e6 within 400 steps (above
// the limit the amplification per step jumps to 1 + 2 sqrt(2 delta); the slow polar flutter of
// LinearisedSpectrum grows by less than e^1 in 400 steps) lies within 2 % of 2 / omega_max.
TEST(MpsDispersion, PowerIterationMatchesObservedBlowUp) {
    one_thread();
    for (Rotation rot : {Rotation::polar, Rotation::bond})
        expect_predicted_limit_observed(lattice(30, 18, NeighbourPath::stencil, rot), to_string(rot));
}
