// The pair terms of every MPS operator family, each written once: the stencil passes' full-stencil
// rows, their edge columns and rows, and the neighbour-list passes all call these. A pair term adds
// the contribution of one neighbour j to particle i's sums (held in registers by the caller).
//
// The axis pairs of a lattice stencil have one zero component of r0 (and of every constant made
// from it); the stencil rows pass it as `Zero`, a compile-time zero whose products vanish and whose
// sums are the other operand, so the terms it would multiply are never computed (they would add
// +-0). The edge and list paths pass doubles. `One` likewise is the class factor of an ordinary
// (not banded) pair of a variational variant.
#pragma once

#include <type_traits>

#include "mps/kernels.hpp"

namespace wave::mps::detail {

struct Zero {};
[[gnu::always_inline]] constexpr Zero operator*(Zero, double) { return {}; }
[[gnu::always_inline]] constexpr Zero operator*(double, Zero) { return {}; }
[[gnu::always_inline]] constexpr double operator+(double a, Zero) { return a; }
[[gnu::always_inline]] constexpr double operator+(Zero, double b) { return b; }
[[gnu::always_inline]] constexpr Zero operator+(Zero, Zero) { return {}; }
[[gnu::always_inline]] constexpr double operator-(double a, Zero) { return a; }
[[gnu::always_inline]] constexpr double operator-(Zero, double b) { return -b; }
[[gnu::always_inline]] constexpr double& operator+=(double& a, Zero) { return a; }

struct One {};
[[gnu::always_inline]] constexpr double operator*(One, double a) { return a; }

// ---------------------------------------------------------------------------------------------
// The seed (formulation.md §2).

// (S6, with the sign misprint corrected) the rotation-removed relative displacement
// u_ij = r_ij - 1/2 (R_i + R_j) r0_ij, written with du = u_j - u_i, cs = (cos_i - 1) + (cos_j - 1),
// ss = sin_i + sin_j, so that no large position enters the difference:
//   q1 = du1 - 1/2 (cs dx - ss dz),  q3 = du3 - 1/2 (cs dz + ss dx).
// A diagonal pair (both components doubles) halves the bracket as written; an axis pair (one
// component the compile-time Zero) halves cs and ss first, so that its zero term drops out. The two
// forms are equal (halving is exact), and each leaves the compiler its fused multiply-adds
// (measured: with the halves of cs and ss taken on a diagonal pair too, the seed's stress row
// ran 191 instructions a vector iteration, against 177).
template <class DX, class DZ>
[[gnu::always_inline]] inline void relative_displacement(double du1, double du3, DX dx, DZ dz, double cs, double ss,
                                                         double& q1, double& q3) {
    if constexpr (std::is_same_v<DX, double> && std::is_same_v<DZ, double>) {
        q1 = du1 - 0.5 * (cs * dx - ss * dz);
        q3 = du3 - 0.5 * (cs * dz + ss * dx);
    } else {
        const double hc = 0.5 * cs, hs = 0.5 * ss;
        q1 = du1 - (hc * dx - hs * dz);
        q3 = du3 - (hc * dz + hs * dx);
    }
}

// (S6-S7) polar: the sums b = sum_j w du (x) r0 of F_i = I + b A_i^-1, with wx = w dx, wz = w dz.
template <class WX, class WZ>
[[gnu::always_inline]] inline void polar_pair(double du1, double du3, WX wx, WZ wz, double& b11, double& b13,
                                              double& b31, double& b33) {
    b11 += du1 * wx, b13 += du1 * wz, b31 += du3 * wx, b33 += du3 * wz;
}

// (S6-S7) bond: the sums sum_j wl (r0 x du, r0 . du) of theta = atan2(r0 x r, r0 . r), with
// wx = wl dx, wz = wl dz (r0 . r0 = |r0|^2 enters through n_i).
[[gnu::always_inline]] inline void bond_pair(double du1, double du3, double wx, double wz, double& cross,
                                             double& dot) {
    cross += wx * du3 - wz * du1, dot += wx * du1 + wz * du3;
}

// (S3) the strain sums e11 = sum wl u_ij,1 dx, e33 = sum wl u_ij,3 dz, with wx = wl dx, wz = wl dz.
template <class DX, class DZ, class WX, class WZ>
[[gnu::always_inline]] inline void strain_pair(double du1, double du3, DX dx, DZ dz, WX wx, WZ wz, double cs,
                                               double ss, double& e11, double& e33) {
    double q1, q3;
    relative_displacement(du1, du3, dx, dz, cs, ss, q1, q3);
    e11 += wx * q1;
    e33 += wz * q3;
}

// (S12) with (S5) and (S4): the force sums f = sum wl [1/2 (S_i + S_j) r0_ij] + 2 C55 sum wl u_ij,
// with hx = wl dx / 2, hz = wl dz / 2, wg = 2 C55 wl; P the particle "stress" of the stress pass.
// Both terms are antisymmetric in (i, j).
template <class DX, class DZ, class HX, class HZ>
[[gnu::always_inline]] inline void force_pair(double du1, double du3, DX dx, DZ dz, HX hx, HZ hz, double wg,
                                              double cs, double ss, double p1i, double p1j, double p3i,
                                              double p3j, double& f1, double& f3) {
    double q1, q3;
    relative_displacement(du1, du3, dx, dz, cs, ss, q1, q3);
    f1 += hx * (p1i + p1j) + wg * q1;
    f3 += hz * (p3i + p3j) + wg * q3;
}

// The particle "stress" of (S12) from the strain sums: e = (d/n0) sum, P1 = q11 e11 + q13 e33,
// P3 = q13 e11 + q33 e33.
[[gnu::always_inline]] inline void particle_stress(double ds, double q11, double q13, double q33, double e11,
                                                   double e33, double& p1, double& p3) {
    const double a = ds * e11, b = ds * e33;
    p1 = q11 * a + q13 * b;
    p3 = q13 * a + q33 * b;
}

// ---------------------------------------------------------------------------------------------
// The variational variants, corrected and drp (V1-V5, kernels.hpp). si, sk, sl: the class factor
// of a banded pair (cls of the particle, its neighbour), One for an ordinary pair.

// (V1) the sums M = sum_j W_ij du (x) r0 of G_i = M B_i, W_ij = W_o si; wx = W_o dx, wz = W_o dz.
template <class S, class WX, class WZ>
[[gnu::always_inline]] inline void gradient_pair(S si, double du1, double du3, WX wx, WZ wz, double& m11,
                                                 double& m13, double& m31, double& m33) {
    du1 = si * du1, du3 = si * du3;
    m11 += du1 * wx, m13 += du1 * wz, m31 += du3 * wx, m33 += du3 * wz;
}

// (V5) 2c (W_kj + W_jk) / rho per unit du, with wc = W_o 2c / rho.
[[gnu::always_inline]] inline double stabilisation_weight(double wc, One, One) { return 2.0 * wc; }
[[gnu::always_inline]] inline double stabilisation_weight(double wc, double sk, double sl) { return wc * (sk + sl); }

// (V5) rho a_k = sum_j [ (W_kj Y_k + W_jk Y_j) r0_kj + 2c (W_kj + W_jk)(u_j - u_k) ] with
// W_kj = W_o sk, W_jk = W_o sl; Y already divided by rho; wx = W_o dx, wz = W_o dz; wc1, wc3 =
// W_o 2c_CA / rho for the components C = 1, 3 along the pair's axis A (equal: one kappa).
template <class S, class WX, class WZ>
[[gnu::always_inline]] inline void variational_force_pair(S sk, S sl, double du1, double du3, WX wx, WZ wz,
                                                          double wc1, double wc3, double y11k, double y13k,
                                                          double y31k, double y33k, double y11j, double y13j,
                                                          double y31j, double y33j, double& f1, double& f3) {
    const double ws1 = stabilisation_weight(wc1, sk, sl), ws3 = stabilisation_weight(wc3, sk, sl);
    f1 += wx * (sk * y11k + sl * y11j) + wz * (sk * y13k + sl * y13j) + ws1 * du1;
    f3 += wx * (sk * y31k + sl * y31j) + wz * (sk * y33k + sl * y33j) + ws3 * du3;
}

// 2c_CA / rho, made once per pass: of a pair (dx, dz), for component 1 and 3, along x1 (dz = 0)
// 2c_11, 2c_31, along x3 2c_13, 2c_33; a diagonal pair has them all equal (kernels.hpp
// VariationalParams).
struct StabilisationRates {
    double x1_c1, x1_c3, x3_c1, x3_c3;
    explicit StabilisationRates(const VariationalParams& vp)
        : x1_c1(vp.two_c11 * vp.inv_rho), x1_c3(vp.two_c31 * vp.inv_rho), x3_c1(vp.two_c13 * vp.inv_rho),
          x3_c3(vp.two_c33 * vp.inv_rho) {}
    [[gnu::always_inline]] double c1(double dz) const { return dz == 0.0 ? x1_c1 : x3_c1; }
    [[gnu::always_inline]] double c3(double dz) const { return dz == 0.0 ? x1_c3 : x3_c3; }
};

// (V2) Green-Lagrange strain E = 1/2 (G + G^T + G^T G), S = C : E and the first Piola-Kirchhoff
// stress P = F S, F = I + G; shared by the variational variants and lsmps. With small_strain the
// geometric factors F - I are geo G with geo = 0: E = sym G, P = S. With green_lagrange geo = 1,
// geo G = G exactly and every expression has the shape it had before the choice existed, so the
// arithmetic (fused multiply-adds included) is that of (V2) as written then, bit for bit.
[[gnu::always_inline]] inline void piola_stress(const VariationalParams& vp, double g11, double g13, double g31,
                                                double g33, double& p11, double& p13, double& p31, double& p33) {
    const double geo = vp.kinematics == Kinematics::green_lagrange ? 1.0 : 0.0;
    const double f11 = geo * g11, f13 = geo * g13, f31 = geo * g31, f33 = geo * g33;  // F - I, or 0
    const double e11 = g11 + 0.5 * (f11 * g11 + f31 * g31);
    const double e33 = g33 + 0.5 * (f13 * g13 + f33 * g33);
    const double e13 = 0.5 * (g13 + g31 + f11 * g13 + f31 * g33);
    const double s11 = vp.C11 * e11 + vp.C13 * e33, s33 = vp.C13 * e11 + vp.C33 * e33;
    const double s13 = 2.0 * vp.C55 * e13;
    p11 = (1.0 + f11) * s11 + f13 * s13, p13 = (1.0 + f11) * s13 + f13 * s33;
    p31 = f31 * s11 + (1.0 + f33) * s13, p33 = f31 * s13 + (1.0 + f33) * s33;
}

// (V1, V2, V5): G = M B, P (V2), Y = (P B - 2c G) / rho.
[[gnu::always_inline]] inline void variational_y(const VariationalParams& vp, double m11, double m13, double m31,
                                                 double m33, double b11, double b13, double b33, double& y11,
                                                 double& y13, double& y31, double& y33) {
    const double g11 = m11 * b11 + m13 * b13, g13 = m11 * b13 + m13 * b33;  // G = M B (V1)
    const double g31 = m31 * b11 + m33 * b13, g33 = m31 * b13 + m33 * b33;
    double p11, p13, p31, p33;
    piola_stress(vp, g11, g13, g31, g33, p11, p13, p31, p33);
    y11 = vp.inv_rho * (p11 * b11 + p13 * b13 - vp.two_c11 * g11);  // Y = (P B - 2c G) / rho (V5)
    y13 = vp.inv_rho * (p11 * b13 + p13 * b33 - vp.two_c13 * g13);
    y31 = vp.inv_rho * (p31 * b11 + p33 * b13 - vp.two_c31 * g31);
    y33 = vp.inv_rho * (p31 * b13 + p33 * b33 - vp.two_c33 * g33);
}

// ---------------------------------------------------------------------------------------------
// lsmps (L1, L2, kernels.hpp).

// The fit's sums rhs = sum_j W (u_j - u_i) (x) phi_ij (r1m, r3m: component 1, 3; basis m).
struct FitSums {
    double r10 = 0.0, r11 = 0.0, r12 = 0.0, r13 = 0.0, r14 = 0.0;
    double r30 = 0.0, r31 = 0.0, r32 = 0.0, r33 = 0.0, r34 = 0.0;
};

// (L1) one pair's terms of rhs, with h = W phi(r0) (an axis pair's zero basis functions as Zero:
// along x1 phi = (dx, 0, dx^2 / 2 l0, 0, 0), along x3 (0, dz, 0, 0, dz^2 / 2 l0)).
template <class H0, class H1, class H2, class H3, class H4>
[[gnu::always_inline]] inline void fit_pair(double du1, double du3, H0 h0, H1 h1, H2 h2, H3 h3, H4 h4, FitSums& r) {
    r.r10 += h0 * du1, r.r30 += h0 * du3;
    r.r11 += h1 * du1, r.r31 += h1 * du3;
    r.r12 += h2 * du1, r.r32 += h2 * du3;
    r.r13 += h3 * du1, r.r33 += h3 * du3;
    r.r14 += h4 * du1, r.r34 += h4 * du3;
}

// (L1, L2): C = rhs M^-1 (M symmetric), G = C's first two columns, P (V2),
// Y = (P [M^-1]_{rows 1,2} - 2c C) / rho into y[b n + p] (a = 1: b = 0..4, a = 3: b = 5..9).
[[gnu::always_inline]] inline void lsmps_y(const VariationalParams& vp, const double* mi, const FitSums& r,
                                           double* __restrict y, std::int64_t n, std::int64_t p) {
    const double r1[5] = {r.r10, r.r11, r.r12, r.r13, r.r14}, r3[5] = {r.r30, r.r31, r.r32, r.r33, r.r34};
    double c1[5], c3[5];
#pragma GCC unroll 5
    for (int b = 0; b < 5; ++b) {
        double s1 = 0.0, s3 = 0.0;
#pragma GCC unroll 5
        for (int m = 0; m < 5; ++m) s1 += r1[m] * mi[m * 5 + b], s3 += r3[m] * mi[m * 5 + b];
        c1[b] = s1, c3[b] = s3;
    }
    double p11, p13, p31, p33;
    piola_stress(vp, c1[0], c1[1], c3[0], c3[1], p11, p13, p31, p33);
#pragma GCC unroll 5
    for (int b = 0; b < 5; ++b) {
        y[b * n + p] = vp.inv_rho * (p11 * mi[0 * 5 + b] + p13 * mi[1 * 5 + b] - vp.two_c * c1[b]);
        y[(5 + b) * n + p] = vp.inv_rho * (p31 * mi[0 * 5 + b] + p33 * mi[1 * 5 + b] - vp.two_c * c3[b]);
    }
}

// (L2) rho a_k = sum_j W_kj [ (Y_k^l + Y_j^l) l_kj + (Y_k^q - Y_j^q) q_kj + 4c (u_j - u_k) ] with
// phi(r0) = (l, q) = (dx, dz, dx^2 / 2 l0, dx dz / l0, dz^2 / 2 l0); yk, yj the ten Y of k and j
// (already divided by rho), c4 = 4c / rho. An axis pair's zero l and q components as Zero.
template <class LX, class LZ, class Q0, class Q1, class Q2>
[[gnu::always_inline]] inline void lsmps_force_pair(double w, LX lx, LZ lz, Q0 q0, Q1 q1, Q2 q2, double c4, double du1,
                                                    double du3, const double (&yk)[10], const double (&yj)[10],
                                                    double& f1, double& f3) {
    f1 += w * ((yk[0] + yj[0]) * lx + (yk[1] + yj[1]) * lz + (yk[2] - yj[2]) * q0 + (yk[3] - yj[3]) * q1 +
               (yk[4] - yj[4]) * q2 + c4 * du1);
    f3 += w * ((yk[5] + yj[5]) * lx + (yk[6] + yj[6]) * lz + (yk[7] - yj[7]) * q0 + (yk[8] - yj[8]) * q1 +
               (yk[9] - yj[9]) * q2 + c4 * du3);
}

}  // namespace wave::mps::detail
