// The linear interior as one stencil (kernels.hpp "CompositeStencil"): its measurement from the
// variant's own passes, and the row sweep the fused pass runs on the particles at least 2R from
// every face.
#include <algorithm>
#include <cmath>
#include <vector>

#include "euler_step.hpp"
#include "mps/kernels.hpp"

namespace wave::mps {

CompositeMeasure composite_measure(int R, const CompositeApply& apply) {
    const int reach = 2 * R;
    const std::int64_t m = 8 * R + 3, c = (m / 2) * m + m / 2, n = m * m;
    // K[comp][d]: comp 0 = K11, 1 = K13, 2 = K31, 3 = K33 at d = (di, dk), |di|, |dk| <= reach.
    const int w = 2 * reach + 1;
    std::vector<double> K[4];
    for (auto& k : K) k.assign(static_cast<std::size_t>(w * w), 0.0);
    auto at = [&](int comp, int di, int dk) -> double& {
        return K[comp][static_cast<std::size_t>((dk + reach) * w + (di + reach))];
    };
    double outside = 0.0, scale = 0.0;
    for (int src = 0; src < 2; ++src) {  // a unit u1, then a unit u3, at the centre
        std::vector<double> u1(n, 0.0), u3(n, 0.0), a1(n, 0.0), a3(n, 0.0);
        (src == 0 ? u1 : u3)[static_cast<std::size_t>(c)] = 1.0;
        apply(u1, u3, a1, a3);
        // a(c - d) = K(d): a_1(p) = sum_d K1x(d) ux(p + d).
        for (std::int64_t p = 0; p < n; ++p) {
            const int di = static_cast<int>(c % m - p % m), dk = static_cast<int>(c / m - p / m);
            const double v1 = a1[static_cast<std::size_t>(p)], v3 = a3[static_cast<std::size_t>(p)];
            if (std::abs(di) > reach || std::abs(dk) > reach) {
                outside = std::max({outside, std::abs(v1), std::abs(v3)});
                continue;
            }
            at(src == 0 ? 0 : 1, di, dk) = v1;  // K11 (from u1) or K13 (from u3)
            at(src == 0 ? 2 : 3, di, dk) = v3;  // K31 or K33
            scale = std::max({scale, std::abs(v1), std::abs(v3)});
        }
    }
    CompositeMeasure out;
    out.cs.reach = reach;
    if (!(scale > 0.0)) return out;
    const double zero = 1e-12 * scale;
    auto is_zero = [&](double v) { return std::abs(v) <= zero; };
    double asym = outside;
    // The four mirror images of (a, b), a, b >= 0, and each component's parity: even (K11, K33)
    // or odd in each axis (K13, K31). The orbit's coefficient is the mean of its signed entries.
    auto orbit = [&](int comp, int a, int b) {
        const bool odd = comp == 1 || comp == 2;
        const int sa[4] = {1, -1, 1, -1}, sb[4] = {1, 1, -1, -1};
        double sum = 0.0, vals[4];
        for (int q = 0; q < 4; ++q) {
            const double sign = odd ? sa[q] * sb[q] : 1.0;
            vals[q] = sign * at(comp, sa[q] * a, sb[q] * b);
            sum += vals[q];
        }
        const double mean = 0.25 * sum;
        for (double v : vals) asym = std::max(asym, std::abs(v - mean));
        return is_zero(mean) ? 0.0 : mean;
    };
    CompositeStencil& cs = out.cs;
    cs.k11c = orbit(0, 0, 0), cs.k33c = orbit(3, 0, 0);
    (void)orbit(1, 0, 0), (void)orbit(2, 0, 0);  // zero by parity: counted in asym
    for (int a = 0; a <= reach; ++a) {
        for (int b = 0; b <= reach; ++b) {
            if (a == 0 && b == 0) continue;
            const double k11 = orbit(0, a, b), k33 = orbit(3, a, b), k13 = orbit(1, a, b), k31 = orbit(2, a, b);
            if (a == 0 || b == 0) {  // on an axis the odd part vanishes (counted in asym)
                if (k11 == 0.0 && k33 == 0.0) continue;
                if (cs.na == CompositeStencil::kMax) return out;
                cs.adi[cs.na] = a, cs.adk[cs.na] = b, cs.ak11[cs.na] = k11, cs.ak33[cs.na] = k33, ++cs.na;
            } else {
                if (k11 == 0.0 && k33 == 0.0 && k13 == 0.0 && k31 == 0.0) continue;
                if (cs.nq == CompositeStencil::kMax) return out;
                cs.qdi[cs.nq] = a, cs.qdk[cs.nq] = b, cs.qk11[cs.nq] = k11, cs.qk33[cs.nq] = k33;
                cs.qk13[cs.nq] = k13, cs.qk31[cs.nq] = k31, ++cs.nq;
            }
        }
    }
    // The sweeps use the even part in differences from u(p), i.e. K(0) = -sum of the others (a uniform
    // translation gives no force): the measured K(0) must be that, to round-off.
    for (int comp : {0, 3}) {
        double sum = comp == 0 ? cs.k11c : cs.k33c;
        for (int o = 0; o < cs.na; ++o) sum += 2.0 * (comp == 0 ? cs.ak11[o] : cs.ak33[o]);
        for (int o = 0; o < cs.nq; ++o) sum += 4.0 * (comp == 0 ? cs.qk11[o] : cs.qk33[o]);
        asym = std::max(asym, std::abs(sum));
    }
    out.asymmetry = asym / scale;
    out.ok = out.asymmetry <= 1e-12;
    // The separable odd part: four orbits (1|2, 1|2), none with an even part, K13 and K31 each of
    // rank 1 with the same factors.
    auto find = [&](int a, int b) {
        for (int o = 0; o < cs.nq; ++o)
            if (cs.qdi[o] == a && cs.qdk[o] == b) return o;
        return -1;
    };
    const int o11 = find(1, 1), o12 = find(1, 2), o21 = find(2, 1), o22 = find(2, 2);
    for (int o = 0; o < cs.nq; ++o) cs.even_off_axis = cs.even_off_axis || cs.qk11[o] != 0.0 || cs.qk33[o] != 0.0;
    if (cs.nq == 4 && o11 >= 0 && o12 >= 0 && o21 >= 0 && o22 >= 0 && !cs.even_off_axis && cs.qk13[o11] != 0.0 &&
        cs.qk31[o11] != 0.0) {
        const double f2 = cs.qk13[o21] / cs.qk13[o11], g2 = cs.qk13[o12] / cs.qk13[o11];
        const double s13 = cs.qk13[o11], s31 = cs.qk31[o11];
        double dev = 0.0;
        for (int o : {o11, o12, o21, o22}) {
            const double fa = cs.qdi[o] == 1 ? 1.0 : f2, gb = cs.qdk[o] == 1 ? 1.0 : g2;
            dev = std::max({dev, std::abs(cs.qk13[o] - s13 * fa * gb), std::abs(cs.qk31[o] - s31 * fa * gb)});
        }
        if (dev <= 1e-12 * scale) {
            cs.separable = true;
            cs.sf[2] = f2, cs.sg[2] = g2, cs.s13 = s13, cs.s31 = s31;
        }
    }
    return out;
}

namespace {

// The sweep of any composite stencil (its axis pairs and off-axis orbits from cs): the stencils the
// patterns below do not know.
[[gnu::always_inline]] inline void composite_row_any(const CompositeStencil& cs, std::int64_t n1, std::int64_t pb,
                                                   std::int64_t pe, const double* __restrict U1,
                                                   const double* __restrict U3, double* __restrict A1,
                                                   double* __restrict A3) {
    const int na = cs.na, nq = cs.nq;
    std::int64_t ao[CompositeStencil::kMax], qo[CompositeStencil::kMax][4];
    double ak11[CompositeStencil::kMax], ak33[CompositeStencil::kMax];
    double qk11[CompositeStencil::kMax], qk33[CompositeStencil::kMax], qk13[CompositeStencil::kMax],
        qk31[CompositeStencil::kMax];
    for (int o = 0; o < na; ++o) {
        ao[o] = cs.adk[o] * n1 + cs.adi[o];  // the pair: p + ao, p - ao
        ak11[o] = cs.ak11[o], ak33[o] = cs.ak33[o];
    }
    for (int o = 0; o < nq; ++o) {
        const std::int64_t a = cs.qdi[o], b = cs.qdk[o] * n1;
        qo[o][0] = b + a, qo[o][1] = -b - a, qo[o][2] = b - a, qo[o][3] = a - b;  // ++, --, -+, +-
        qk11[o] = cs.qk11[o], qk33[o] = cs.qk33[o], qk13[o] = cs.qk13[o], qk31[o] = cs.qk31[o];
    }
#pragma omp simd
    for (std::int64_t p = pb; p < pe; ++p) {
        // The even part in differences from u(p), as composite_group's.
        const double w1 = 2.0 * U1[p], w3 = 2.0 * U3[p];
        double s1 = 0.0, s3 = 0.0;
#pragma GCC unroll 16
        for (int o = 0; o < na; ++o) {
            s1 += ak11[o] * ((U1[p + ao[o]] + U1[p - ao[o]]) - w1);
            s3 += ak33[o] * ((U3[p + ao[o]] + U3[p - ao[o]]) - w3);
        }
#pragma GCC unroll 16
        for (int o = 0; o < nq; ++o) {
            const std::int64_t* q = qo[o];
            const double e1 = U1[p + q[0]] + U1[p + q[1]], f1 = U1[p + q[2]] + U1[p + q[3]];
            const double e3 = U3[p + q[0]] + U3[p + q[1]], f3 = U3[p + q[2]] + U3[p + q[3]];
            s1 += qk11[o] * ((e1 - w1) + (f1 - w1));
            s3 += qk33[o] * ((e3 - w3) + (f3 - w3));
            s1 += qk13[o] * (e3 - f3);  // odd: + at (a, b), (-a, -b); - at (-a, b), (a, -b)
            s3 += qk31[o] * (e1 - f1);
        }
        A1[p] = s1;
        A3[p] = s3;
    }
}

}  // namespace

// The composite stencils of the two variants' own stencils, fixed at compile time: the lists of
// axis pairs and off-axis orbits in the order composite_measure writes them (drp: 8 axis pairs,
// 4 odd orbits; corrected: 8 axis pairs, 6 orbits with both parts). A sweep over a row in one go
// would address ~33 neighbours per component, each by its own base pointer: more than the 16
// registers, and the spilled pointers double the loads. So each component is swept in groups of
// rows (`groups`: masks of |dk|, the row pairs k +- dk), each with no more than ~13 neighbours,
// the partial sums added to A1, A3 in between (in L1).
struct Pattern {
    int na;
    int adi[8], adk[8];
    int nq;
    int qdi[8], qdk[8];
    bool qe;
    int ng;
    unsigned groups[5];
    [[nodiscard]] constexpr bool matches(const CompositeStencil& cs, bool even) const {
        if (cs.reach != 4 || cs.na != na || cs.nq != nq || even != qe) return false;
        for (int o = 0; o < na; ++o)
            if (cs.adi[o] != adi[o] || cs.adk[o] != adk[o]) return false;
        for (int o = 0; o < nq; ++o)
            if (cs.qdi[o] != qdi[o] || cs.qdk[o] != qdk[o]) return false;
        return true;
    }
    [[nodiscard]] constexpr bool has_orbit(unsigned mask) const {
        for (int o = 0; o < nq; ++o)
            if ((mask >> qdk[o]) & 1u) return true;
        return false;
    }
};
inline constexpr Pattern kDrpPattern{8, {0, 0, 0, 0, 1, 2, 3, 4}, {1, 2, 3, 4, 0, 0, 0, 0},
                                     4, {1, 1, 2, 2}, {1, 2, 1, 2}, false,
                                     3, {0b11001u, 0b00010u, 0b00100u}};
inline constexpr Pattern kCorrectedPattern{8, {0, 0, 0, 0, 1, 2, 3, 4}, {1, 2, 3, 4, 0, 0, 0, 0},
                                           6, {1, 1, 1, 2, 2, 3}, {1, 2, 3, 1, 2, 1}, true,
                                           4, {0b10001u, 0b00010u, 0b00100u, 0b01000u}};

// The rows |dk| in Mask of one component's terms over the row [pb, pe): U = u1 (First: its even
// coefficients are K11, into A1, its odd K31, into A3) or u3 (K33 into A3, K13 into A1). Init: the
// first group of the first component, which writes A1 and (InitOdd) A3 instead of adding; without
// InitOdd a later pass writes A3 first (the separable sweep's).
template <const Pattern& P, unsigned Mask, bool First, bool Init, bool InitOdd = Init>
[[gnu::always_inline]] inline void composite_group(const CompositeStencil& cs, std::int64_t n1, std::int64_t pb,
                                                   std::int64_t pe, const double* __restrict U,
                                                   double* __restrict A1, double* __restrict A3) {
    constexpr int h = 4;
    constexpr bool odd = P.has_orbit(Mask);
    const double* r[2 * h + 1];
    for (int d = -h; d <= h; ++d) r[d + h] = U + d * n1;
    double ke[8], qe[8], qo[8];
    for (int o = 0; o < P.na; ++o) ke[o] = First ? cs.ak11[o] : cs.ak33[o];
    for (int o = 0; o < P.nq; ++o)
        qe[o] = First ? cs.qk11[o] : cs.qk33[o], qo[o] = First ? cs.qk31[o] : cs.qk13[o];
    // Even terms go to a_1 from u1 and to a_3 from u3; odd ones the other way.
    double* __restrict Ae = First ? A1 : A3;
    double* __restrict Ao = First ? A3 : A1;
#pragma omp simd
    for (std::int64_t p = pb; p < pe; ++p) {
        // The even part in differences from u(p) (the centre's coefficient is minus the sum of the
        // others: a uniform translation gives exactly zero, as in the passes); the odd part is a
        // difference already.
        const double u2 = 2.0 * r[h][p];
        double se = 0.0, so = 0.0;
#pragma GCC unroll 8
        for (int o = 0; o < P.na; ++o) {
            const int a = P.adi[o], b = P.adk[o];
            if ((Mask >> b) & 1u) se += ke[o] * ((r[h + b][p + a] + r[h - b][p - a]) - u2);
        }
#pragma GCC unroll 8
        for (int o = 0; o < P.nq; ++o) {
            const int a = P.qdi[o], b = P.qdk[o];
            if (!((Mask >> b) & 1u)) continue;
            const double e = r[h + b][p + a] + r[h - b][p - a], f = r[h + b][p - a] + r[h - b][p + a];
            if constexpr (P.qe) se += qe[o] * ((e - u2) + (f - u2));
            so += qo[o] * (e - f);  // odd: + at (a, b), (-a, -b); - at (-a, b), (a, -b)
        }
        if constexpr (Init) {
            Ae[p] = se;
            if constexpr (InitOdd) Ao[p] = so;
        } else {
            Ae[p] += se;
            if constexpr (odd) Ao[p] += so;
        }
    }
}

template <const Pattern& P, bool First, int G = 0>
[[gnu::always_inline]] inline void composite_groups(const CompositeStencil& cs, std::int64_t n1, std::int64_t pb,
                                                    std::int64_t pe, const double* U, double* A1, double* A3) {
    if constexpr (G < P.ng) {
        composite_group<P, P.groups[G], First, First && G == 0>(cs, n1, pb, pe, U, A1, A3);
        composite_groups<P, First, G + 1>(cs, n1, pb, pe, U, A1, A3);
    }
}

// Rows k +- 1, k +- 2 of one component and the row differences D of rows k - 2, k - 1, k + 1,
// k + 2 (CompositeRows' order), at the particles of row k: the separable sweep's last terms.
struct SepRows {
    const double *zp1, *zm1, *zp2, *zm2, *dm2, *dm1, *dp1, *dp2;
    SepRows(const double* U, std::int64_t n1, const double* const* D)
        : zp1(U + n1), zm1(U - n1), zp2(U + 2 * n1), zm2(U - 2 * n1), dm2(D[0]), dm1(D[1]), dp1(D[2]), dp2(D[3]) {}
    // The even part of rows 1, 2 (axis pairs (0, 1), (0, 2): kDrpPattern's first two, in
    // composite_measure's order) in differences from u(p), u2 = 2 u(p); the odd part s x (D's
    // differences across rows, g2 the second row's factor).
    [[gnu::always_inline]] double even(std::int64_t p, double u2, double k1, double k2) const {
        return k1 * ((zp1[p] + zm1[p]) - u2) + k2 * ((zp2[p] + zm2[p]) - u2);
    }
    [[gnu::always_inline]] double odd(std::int64_t p, double s, double g2) const {
        return s * ((dp1[p] - dm1[p]) + g2 * (dp2[p] - dm2[p]));
    }
};

// The separable sweep of one component (drp's pattern, kernels.hpp CompositeStencil::separable)
// after composite_group's rows 0, 3, 4 (Mask 0b11001): rows 1, 2 with the odd part from this
// component's row differences (u1's D gives a_3's odd part with s31, u3's a_1's with s13). First:
// u1, whose pass writes A3 (odd) instead of adding.
template <bool First>
[[gnu::always_inline]] inline void composite_sep_rows12(const CompositeStencil& cs, std::int64_t n1, std::int64_t pb,
                                                        std::int64_t pe, const double* __restrict U,
                                                        const double* const* D, double* __restrict A1,
                                                        double* __restrict A3) {
    const SepRows r(U, n1, D);
    const double k1 = First ? cs.ak11[0] : cs.ak33[0], k2 = First ? cs.ak11[1] : cs.ak33[1];
    const double s = First ? cs.s31 : cs.s13, g2 = cs.sg[2];
    double* __restrict Ae = First ? A1 : A3;
    double* __restrict Ao = First ? A3 : A1;
#pragma omp simd
    for (std::int64_t p = pb; p < pe; ++p) {
        Ae[p] += r.even(p, 2.0 * U[p], k1, k2);
        if constexpr (First) Ao[p] = r.odd(p, s, g2);
        else Ao[p] += r.odd(p, s, g2);
    }
}

// The last sweep of a separable stencil (u3's rows 1, 2 and odd part) with the update fused: a is
// complete here, so it is not stored; v in place and u^{n+1} by euler_particle (here with the FMA
// contraction the clone allows: the last bits of u^{n+1} may differ from symplectic_euler_range's,
// as the composite's a already does from the passes'), its sums into `sums`.
[[gnu::always_inline]] inline void composite_sep_last_update(const CompositeStencil& cs, std::int64_t n1,
                                                             std::int64_t pb, std::int64_t pe,
                                                             const double* __restrict U1,
                                                             const double* __restrict U3, const double* const* D,
                                                             const double* __restrict A1,
                                                             const double* __restrict A3, const FusedUpdate& up,
                                                             UpdateSums& sums) {
    const SepRows r(U3, n1, D);
    double* __restrict v1 = up.v1.data();
    double* __restrict v3 = up.v3.data();
    double* __restrict un1 = up.un1.data();
    double* __restrict un3 = up.un3.data();
    const double k1 = cs.ak33[0], k2 = cs.ak33[1], s = cs.s13, g2 = cs.sg[2], dt = up.dt;
    double v2 = 0.0, ua = 0.0;
#pragma omp simd reduction(+ : v2, ua)
    for (std::int64_t p = pb; p < pe; ++p) {
        const double a3 = A3[p] + r.even(p, 2.0 * U3[p], k1, k2);
        const double a1 = A1[p] + r.odd(p, s, g2);
        detail::euler_particle(dt, a1, a3, v1[p], v3[p], U1[p], U3[p], un1[p], un3[p], v2, ua);
    }
    sums.v2 += v2, sums.ua += ua;
}

// The row in chunks of kChunk particles, every group of both components on one chunk before the
// next: the chunk's 2 x 9 rows of u (18 KB) and its a stay in L1 between the groups.
inline constexpr std::int64_t kChunk = 128;

template <const Pattern& P>
[[gnu::always_inline]] inline UpdateSums composite_separable(const CompositeStencil& cs, std::int64_t n1,
                                                             std::int64_t pb, std::int64_t pe, const double* U1,
                                                             const double* U3, double* A1, double* A3,
                                                             const FusedUpdate* up, const CompositeRows& d) {
    UpdateSums sums;
    for (std::int64_t cb = pb; cb < pe; cb += kChunk) {
        const std::int64_t ce = std::min(pe, cb + kChunk);
        // u1's rows 0, 3, 4 write A1, its rows 1, 2 and odd part then A3; u3's add to both.
        composite_group<P, 0b11001u, true, true, false>(cs, n1, cb, ce, U1, A1, A3);
        composite_sep_rows12<true>(cs, n1, cb, ce, U1, d.d1, A1, A3);
        composite_group<P, 0b11001u, false, false>(cs, n1, cb, ce, U3, A1, A3);
        if (up) composite_sep_last_update(cs, n1, cb, ce, U1, U3, d.d3, A1, A3, *up, sums);
        else composite_sep_rows12<false>(cs, n1, cb, ce, U3, d.d3, A1, A3);
    }
    return sums;
}

// With an update, each chunk's update follows while its a, u and v are in L1 (symplectic_euler_range:
// the same arithmetic per particle as every other update).
template <const Pattern& P>
[[gnu::always_inline]] inline UpdateSums composite_pattern(const CompositeStencil& cs, std::int64_t n1,
                                                           std::int64_t pb, std::int64_t pe, const double* U1,
                                                           const double* U3, double* A1, double* A3,
                                                           const FusedUpdate* up) {
    UpdateSums sums;
    for (std::int64_t cb = pb; cb < pe; cb += kChunk) {
        const std::int64_t ce = std::min(pe, cb + kChunk);
        composite_groups<P, true>(cs, n1, cb, ce, U1, A1, A3);
        composite_groups<P, false>(cs, n1, cb, ce, U3, A1, A3);
        if (up) {
            const UpdateSums s = symplectic_euler_range(up->dt, A1 + cb, A3 + cb, up->v1.data() + cb, up->v3.data() + cb,
                                                        U1 + cb, U3 + cb, up->un1.data() + cb, up->un3.data() + cb,
                                                        ce - cb);
            sums.v2 += s.v2, sums.ua += s.ua;
        }
    }
    return sums;
}

// The sweeps are compiled for the baseline and AVX2 + FMA only, not AVX-512 (unlike the passes):
// their loads are unaligned by +-1..4 particles, and on this suite's machines (AMD EPYC, CPU family
// 26) a 512-bit load that crosses a cache line costs about two (measured: 3.3 against 7.0 such loads
// per ns from L1), so the 256-bit clone ran the sweep 1.28x faster (3.68 against 4.71 ns a particle,
// both components, one thread, 1000 x 500, 2026-12-25).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define WAVE_COMPOSITE_CLONES __attribute__((target_clones("default", "arch=x86-64-v3")))
#else
#define WAVE_COMPOSITE_CLONES
#endif

// drp's and corrected's composite stencils by their patterns; any other by the general loops.
WAVE_COMPOSITE_CLONES UpdateSums composite_row(const CompositeStencil& cs, std::int64_t n1, std::int64_t pb,
                                         std::int64_t pe, const double* U1, const double* U3, double* A1, double* A3,
                                         const FusedUpdate* up, const CompositeRows* d) {
    const bool qe = cs.even_off_axis;
    if (kDrpPattern.matches(cs, qe)) {
        if (cs.separable && d) return composite_separable<kDrpPattern>(cs, n1, pb, pe, U1, U3, A1, A3, up, *d);
        return composite_pattern<kDrpPattern>(cs, n1, pb, pe, U1, U3, A1, A3, up);
    }
    if (kCorrectedPattern.matches(cs, qe))
        return composite_pattern<kCorrectedPattern>(cs, n1, pb, pe, U1, U3, A1, A3, up);
    composite_row_any(cs, n1, pb, pe, U1, U3, A1, A3);
    if (!up) return {};
    return symplectic_euler_range(up->dt, A1 + pb, A3 + pb, up->v1.data() + pb, up->v3.data() + pb, U1 + pb, U3 + pb,
                                  up->un1.data() + pb, up->un3.data() + pb, pe - pb);
}

WAVE_COMPOSITE_CLONES void composite_drow(const CompositeStencil& cs, std::int64_t pb, std::int64_t pe, const double* __restrict U1,
                    const double* __restrict U3, double* __restrict D1, double* __restrict D3) {
    const double f2 = cs.sf[2];
#pragma omp simd
    for (std::int64_t p = pb; p < pe; ++p) {
        D1[p] = (U1[p + 1] - U1[p - 1]) + f2 * (U1[p + 2] - U1[p - 2]);
        D3[p] = (U3[p + 1] - U3[p - 1]) + f2 * (U3[p + 2] - U3[p - 2]);
    }
}

}  // namespace wave::mps
