#include "mps/kernels.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace wave::mps {

namespace {

// cos and sin from the (unnormalised) atan2 arguments, without trigonometry; see RotationView.
inline void store_rotation(double carg, double sarg, double& cm1, double& sn) {
    const double h = std::sqrt(carg * carg + sarg * sarg);
    const double c = carg / h;
    const double s = sarg / h;
    sn = s;
    cm1 = -s * s / (1.0 + c);
}

// polar: the atan2 arguments of F = I + M, M = G A^-1, G = sum_j w du (x) r0.
inline void polar_arguments(double g11, double g13, double g31, double g33, double a11, double a13,
                            double a33, double& carg, double& sarg) {
    const double m11 = g11 * a11 + g13 * a13;
    const double m13 = g11 * a13 + g13 * a33;
    const double m31 = g31 * a11 + g33 * a13;
    const double m33 = g31 * a13 + g33 * a33;
    carg = 2.0 + m11 + m33;  // F11 + F33
    sarg = m31 - m13;        // F31 - F13
}

// The stencil offset o exists for columns [lo, hi) of a row whose neighbour row is inside.
inline void column_range(std::int64_t n1, int di, std::int64_t& lo, std::int64_t& hi) {
    lo = std::max<std::int64_t>(0, -di);
    hi = std::min<std::int64_t>(n1, n1 - di);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// The seed's stencil passes. Each pass visits a particle once and sums its pairs in registers:
// on the rows and columns where every offset of the stencil exists (all but R rows and columns at
// each face) a vectorised loop over the row with the offsets as an inner loop; elsewhere the same
// sums with each offset checked for existence. The offsets are grouped by kind (Plan): the axis
// pairs have a zero component whose terms are skipped (the same arithmetic: they would add +-0).
namespace {

struct Plan {
    static constexpr int kMax = 64;
    int nx = 0, nz = 0, nd = 0;  // offsets along x1 (dk = 0), along x3 (di = 0), diagonal
    int R = 0;                   // max |di|, |dk|
    std::int64_t off[kMax];      // (dk n1 + di), grouped x | z | diagonal
    int di[kMax], dk[kMax];
    double dx[kMax], dz[kMax], w[kMax], wl[kMax];
    [[nodiscard]] int size() const { return nx + nz + nd; }
};

Plan make_plan(const Stencil& st) {
    Plan pl;
    if (static_cast<int>(st.offsets.size()) > Plan::kMax) throw std::length_error("mps: stencil too large");
    int m = 0;
    auto add = [&](const Offset& o) {
        pl.off[m] = o.dk * st.n1 + o.di, pl.di[m] = o.di, pl.dk[m] = o.dk;
        pl.dx[m] = o.dx, pl.dz[m] = o.dz, pl.w[m] = o.w, pl.wl[m] = o.wl;
        pl.R = std::max({pl.R, std::abs(o.di), std::abs(o.dk)});
        ++m;
    };
    for (const Offset& o : st.offsets) if (o.dk == 0) add(o), ++pl.nx;
    for (const Offset& o : st.offsets) if (o.di == 0 && o.dk != 0) add(o), ++pl.nz;
    for (const Offset& o : st.offsets) if (o.di != 0 && o.dk != 0) add(o), ++pl.nd;
    return pl;
}

// The offsets of `pl` whose neighbour row k + dk exists, in the same order: the stencil of row k's
// particles away from the side faces (all of `pl` on the rows R <= k < n3 - R).
Plan row_plan(const Plan& pl, std::int64_t k, std::int64_t n3) {
    Plan rp;
    rp.R = pl.R;
    int m = 0;
    for (int o = 0; o < pl.size(); ++o) {
        if (k + pl.dk[o] < 0 || k + pl.dk[o] >= n3) continue;
        rp.off[m] = pl.off[o], rp.di[m] = pl.di[o], rp.dk[m] = pl.dk[o];
        rp.dx[m] = pl.dx[o], rp.dz[m] = pl.dz[o], rp.w[m] = pl.w[o], rp.wl[m] = pl.wl[o];
        (o < pl.nx ? rp.nx : o < pl.nx + pl.nz ? rp.nz : rp.nd) += 1;
        ++m;
    }
    return rp;
}

// Each row k in three parts: `body(k, i_begin, i_end, plan)` with plan = nullptr on the R columns
// next to each side face (every offset checked there), else the row's plan, every offset of which
// exists on columns R <= i < n1 - R.
template <class Body>
void for_each_row(const Stencil& st, const Plan& pl, Body&& body) {
    const std::int64_t n1 = st.n1, n3 = st.n3, R = pl.R;
#pragma omp parallel for schedule(static)
    for (std::int64_t k = 0; k < n3; ++k) {
        if (n1 <= 2 * R) {
            body(k, std::int64_t{0}, n1, static_cast<const Plan*>(nullptr));
            continue;
        }
        body(k, std::int64_t{0}, R, static_cast<const Plan*>(nullptr));
        if (k < R || k >= n3 - R) {
            const Plan rp = row_plan(pl, k, n3);
            body(k, R, n1 - R, &rp);
        } else {
            body(k, R, n1 - R, &pl);
        }
        body(k, n1 - R, n1, static_cast<const Plan*>(nullptr));
    }
}

inline bool exists(const Stencil& st, const Plan& pl, int o, std::int64_t i, std::int64_t k) {
    const std::int64_t ii = i + pl.di[o], kk = k + pl.dk[o];
    return ii >= 0 && ii < st.n1 && kk >= 0 && kk < st.n3;
}

// The full-stencil rows [pb, pe) of each pass. NX, NZ, ND > 0 fix the stencil at compile time
// (re = 2.1: 4, 4, 4, and 4, 2, 2 / 4, 3, 4 on the rows next to the top and bottom faces;
// re = 3.1: 6, 6, 16) so the offset loops unroll and their constants sit in
// registers; NX = 0 takes the counts from the plan (any other stencil).
template <int NX, int NZ, int ND>
[[gnu::always_inline]] inline void polar_row_t(const Plan& pl, std::int64_t pb, std::int64_t pe, const double* __restrict U1,
                 const double* __restrict U3, const double* __restrict A11, const double* __restrict A13,
                 const double* __restrict A33, double* __restrict cm1, double* __restrict sn) {
    const int nx = NX > 0 ? NX : pl.nx;
    const int nxz = NX > 0 ? NX + NZ : pl.nx + pl.nz;
    const int nall = NX > 0 ? NX + NZ + ND : pl.nx + pl.nz + pl.nd;
    std::int64_t off[Plan::kMax];
    double wdx[Plan::kMax], wdz[Plan::kMax];
    for (int o = 0; o < nall; ++o) off[o] = pl.off[o], wdx[o] = pl.w[o] * pl.dx[o], wdz[o] = pl.w[o] * pl.dz[o];
#pragma omp simd
    for (std::int64_t p = pb; p < pe; ++p) {
        const double u1c = U1[p], u3c = U3[p];
        double b0 = 0.0, b1 = 0.0, b2 = 0.0, b3 = 0.0;
        #pragma GCC unroll 32
        for (int o = 0; o < nx; ++o) {  // dz = 0
            b0 += (U1[p + off[o]] - u1c) * wdx[o];
            b2 += (U3[p + off[o]] - u3c) * wdx[o];
        }
        #pragma GCC unroll 32
        for (int o = nx; o < nxz; ++o) {  // dx = 0
            b1 += (U1[p + off[o]] - u1c) * wdz[o];
            b3 += (U3[p + off[o]] - u3c) * wdz[o];
        }
        #pragma GCC unroll 32
        for (int o = nxz; o < nall; ++o) {
            const double du1 = U1[p + off[o]] - u1c, du3 = U3[p + off[o]] - u3c;
            b0 += du1 * wdx[o], b1 += du1 * wdz[o], b2 += du3 * wdx[o], b3 += du3 * wdz[o];
        }
        double carg, sarg;
        polar_arguments(b0, b1, b2, b3, A11[p], A13[p], A33[p], carg, sarg);
        store_rotation(carg, sarg, cm1[p], sn[p]);
    }
}

template <int NX, int NZ, int ND>
[[gnu::always_inline]] inline void stress_row_t(const Plan& pl, std::int64_t pb, std::int64_t pe, const double* __restrict U1,
                  const double* __restrict U3, const double* __restrict CM, const double* __restrict SN,
                  double* __restrict P1, double* __restrict P3, double ds, double q11, double q13,
                  double q33) {
    const int nx = NX > 0 ? NX : pl.nx;
    const int nxz = NX > 0 ? NX + NZ : pl.nx + pl.nz;
    const int nall = NX > 0 ? NX + NZ + ND : pl.nx + pl.nz + pl.nd;
    std::int64_t off[Plan::kMax];
    double wdx[Plan::kMax], wdz[Plan::kMax], dx[Plan::kMax], dz[Plan::kMax];
    for (int o = 0; o < nall; ++o)
        off[o] = pl.off[o], wdx[o] = pl.wl[o] * pl.dx[o], wdz[o] = pl.wl[o] * pl.dz[o], dx[o] = pl.dx[o],
        dz[o] = pl.dz[o];
#pragma omp simd
    for (std::int64_t p = pb; p < pe; ++p) {
        const double u1c = U1[p], u3c = U3[p], cc = CM[p], sc = SN[p];
        double e11 = 0.0, e33 = 0.0;
        #pragma GCC unroll 32
        for (int o = 0; o < nx; ++o) {  // dz = 0: only e11 gets a term
            const std::int64_t j = p + off[o];
            e11 += wdx[o] * (U1[j] - u1c - 0.5 * (cc + CM[j]) * dx[o]);
        }
        #pragma GCC unroll 32
        for (int o = nx; o < nxz; ++o) {  // dx = 0: only e33
            const std::int64_t j = p + off[o];
            e33 += wdz[o] * (U3[j] - u3c - 0.5 * (cc + CM[j]) * dz[o]);
        }
        #pragma GCC unroll 32
        for (int o = nxz; o < nall; ++o) {
            const std::int64_t j = p + off[o];
            double q1, q3;
            relative_displacement(U1[j] - u1c, U3[j] - u3c, dx[o], dz[o], cc + CM[j], sc + SN[j], q1, q3);
            e11 += wdx[o] * q1;
            e33 += wdz[o] * q3;
        }
        const double a = ds * e11, b = ds * e33;
        P1[p] = q11 * a + q13 * b;
        P3[p] = q13 * a + q33 * b;
    }
}

template <int NX, int NZ, int ND>
[[gnu::always_inline]] inline void accel_row_t(const Plan& pl, std::int64_t pb, std::int64_t pe, const double* __restrict U1,
                 const double* __restrict U3, const double* __restrict CM, const double* __restrict SN,
                 const double* __restrict P1, const double* __restrict P3, double* __restrict A1,
                 double* __restrict A3, double g, double as) {
    const int nx = NX > 0 ? NX : pl.nx;
    const int nxz = NX > 0 ? NX + NZ : pl.nx + pl.nz;
    const int nall = NX > 0 ? NX + NZ + ND : pl.nx + pl.nz + pl.nd;
    std::int64_t off[Plan::kMax];
    double wlg[Plan::kMax], hwdx[Plan::kMax], hwdz[Plan::kMax], dx[Plan::kMax], dz[Plan::kMax];
    for (int o = 0; o < nall; ++o)
        off[o] = pl.off[o], wlg[o] = pl.wl[o] * g, hwdx[o] = 0.5 * pl.wl[o] * pl.dx[o],
        hwdz[o] = 0.5 * pl.wl[o] * pl.dz[o], dx[o] = pl.dx[o], dz[o] = pl.dz[o];
#pragma omp simd
    for (std::int64_t p = pb; p < pe; ++p) {
        const double u1c = U1[p], u3c = U3[p], cc = CM[p], sc = SN[p], p1c = P1[p], p3c = P3[p];
        double f1 = 0.0, f3 = 0.0;
        #pragma GCC unroll 32
        for (int o = 0; o < nx; ++o) {  // dz = 0
            const std::int64_t j = p + off[o];
            const double q1 = U1[j] - u1c - 0.5 * (cc + CM[j]) * dx[o];
            const double q3 = U3[j] - u3c - 0.5 * (sc + SN[j]) * dx[o];
            f1 += hwdx[o] * (p1c + P1[j]) + wlg[o] * q1;
            f3 += wlg[o] * q3;
        }
        #pragma GCC unroll 32
        for (int o = nx; o < nxz; ++o) {  // dx = 0
            const std::int64_t j = p + off[o];
            const double q1 = U1[j] - u1c + 0.5 * (sc + SN[j]) * dz[o];
            const double q3 = U3[j] - u3c - 0.5 * (cc + CM[j]) * dz[o];
            f1 += wlg[o] * q1;
            f3 += hwdz[o] * (p3c + P3[j]) + wlg[o] * q3;
        }
        #pragma GCC unroll 32
        for (int o = nxz; o < nall; ++o) {
            const std::int64_t j = p + off[o];
            double q1, q3;
            relative_displacement(U1[j] - u1c, U3[j] - u3c, dx[o], dz[o], cc + CM[j], sc + SN[j], q1, q3);
            f1 += hwdx[o] * (p1c + P1[j]) + wlg[o] * q1;
            f3 += hwdz[o] * (p3c + P3[j]) + wlg[o] * q3;
        }
        A1[p] = as * f1;
        A3[p] = as * f3;
    }
}

// Dispatch on the stencil's shape. Each row function is compiled for three instruction sets
// and picked at run time by the CPU (GCC function multi-versioning): the build stays portable
// (x86-64 baseline, SSE2) and an AVX2/FMA or AVX-512 machine runs its wider vectors. FMA
// contraction makes the last bits differ between CPUs (the regression tier's 1e-3 is far above).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(WAVE_NATIVE_BUILD)
#define WAVE_MPS_CLONES __attribute__((target_clones("default", "arch=x86-64-v3", "arch=x86-64-v4")))
#else
#define WAVE_MPS_CLONES
#endif

#define WAVE_MPS_DISPATCH(fn, pl, ...)                                                             \
    do {                                                                                           \
        if ((pl).nx == 4 && (pl).nz == 4 && (pl).nd == 4)                                          \
            fn##_t<4, 4, 4>(pl, __VA_ARGS__);                                                      \
        else if ((pl).nx == 4 && (pl).nz == 2 && (pl).nd == 2)                                     \
            fn##_t<4, 2, 2>(pl, __VA_ARGS__);                                                      \
        else if ((pl).nx == 4 && (pl).nz == 3 && (pl).nd == 4)                                     \
            fn##_t<4, 3, 4>(pl, __VA_ARGS__);                                                      \
        else if ((pl).nx == 6 && (pl).nz == 6 && (pl).nd == 16)                                    \
            fn##_t<6, 6, 16>(pl, __VA_ARGS__);                                                     \
        else                                                                                       \
            fn##_t<0, 0, 0>(pl, __VA_ARGS__);                                                      \
    } while (false)

WAVE_MPS_CLONES void polar_row(const Plan& pl, std::int64_t pb, std::int64_t pe, const double* U1,
                               const double* U3, const double* A11, const double* A13, const double* A33,
                               double* cm1, double* sn) {
    WAVE_MPS_DISPATCH(polar_row, pl, pb, pe, U1, U3, A11, A13, A33, cm1, sn);
}
WAVE_MPS_CLONES void stress_row(const Plan& pl, std::int64_t pb, std::int64_t pe, const double* U1,
                                const double* U3, const double* CM, const double* SN, double* P1, double* P3,
                                double ds, double q11, double q13, double q33) {
    WAVE_MPS_DISPATCH(stress_row, pl, pb, pe, U1, U3, CM, SN, P1, P3, ds, q11, q13, q33);
}
WAVE_MPS_CLONES void accel_row(const Plan& pl, std::int64_t pb, std::int64_t pe, const double* U1,
                               const double* U3, const double* CM, const double* SN, const double* P1,
                               const double* P3, double* A1, double* A3, double g, double as) {
    WAVE_MPS_DISPATCH(accel_row, pl, pb, pe, U1, U3, CM, SN, P1, P3, A1, A3, g, as);
}

}  // namespace

void rotation_stencil(const Stencil& st, Rotation rot, const Geometry& g, std::span<const double> u1,
                      std::span<const double> u3, RotationView out) {
    const std::int64_t n1 = st.n1;
    if (rot == Rotation::none) {
#pragma omp parallel for schedule(static)
        for (std::int64_t p = 0; p < n1 * st.n3; ++p) out.cm1[p] = out.sn[p] = 0.0;
        return;
    }
    const Plan pl = make_plan(st);
    const int nall = pl.size();
    const double* __restrict U1 = u1.data();
    const double* __restrict U3 = u3.data();
    double* __restrict cm1 = out.cm1.data();
    double* __restrict sn = out.sn.data();
    const double* __restrict A11 = g.ainv11.data();
    const double* __restrict A13 = g.ainv13.data();
    const double* __restrict A33 = g.ainv33.data();
    const double* __restrict N = g.n.data();
    // polar: (b0, b1, b2, b3) = sum w du (x) r0; bond: (b0, b1) = sum wl (r0 x du, r0 . du).
    double wdx[Plan::kMax], wdz[Plan::kMax];
    for (int o = 0; o < nall; ++o) {
        const double f = rot == Rotation::polar ? pl.w[o] : pl.wl[o];
        wdx[o] = f * pl.dx[o], wdz[o] = f * pl.dz[o];
    }
    auto finish = [&](std::int64_t p, double b0, double b1, double b2, double b3) {
        double carg, sarg;
        if (rot == Rotation::polar) {
            polar_arguments(b0, b1, b2, b3, A11[p], A13[p], A33[p], carg, sarg);
        } else {
            carg = N[p] + b1;
            sarg = b0;
        }
        store_rotation(carg, sarg, cm1[p], sn[p]);
    };
    for_each_row(st, pl, [&](std::int64_t k, std::int64_t ib, std::int64_t ie, const Plan* rp) {
        const std::int64_t row = k * n1;
        // bond: the vectorised loop on the full-stencil rows only (rows next to a face: per particle).
        if (rp == nullptr || (rot != Rotation::polar && rp != &pl)) {
            for (std::int64_t i = ib; i < ie; ++i) {
                const std::int64_t p = row + i;
                double b0 = 0.0, b1 = 0.0, b2 = 0.0, b3 = 0.0;
                for (int o = 0; o < nall; ++o) {
                    if (!exists(st, pl, o, i, k)) continue;
                    const double du1 = U1[p + pl.off[o]] - U1[p], du3 = U3[p + pl.off[o]] - U3[p];
                    if (rot == Rotation::polar) {
                        b0 += du1 * wdx[o], b1 += du1 * wdz[o], b2 += du3 * wdx[o], b3 += du3 * wdz[o];
                    } else {
                        b0 += wdx[o] * du3 - wdz[o] * du1, b1 += wdx[o] * du1 + wdz[o] * du3;
                    }
                }
                finish(p, b0, b1, b2, b3);
            }
            return;
        }
        if (rot == Rotation::polar) {
            polar_row(*rp, row + ib, row + ie, U1, U3, A11, A13, A33, cm1, sn);
        } else {
#pragma omp simd
            for (std::int64_t p = row + ib; p < row + ie; ++p) {
                const double u1c = U1[p], u3c = U3[p];
                double b0 = 0.0, b1 = 0.0;
                for (int o = 0; o < nall; ++o) {
                    const double du1 = U1[p + pl.off[o]] - u1c, du3 = U3[p + pl.off[o]] - u3c;
                    b0 += wdx[o] * du3 - wdz[o] * du1, b1 += wdx[o] * du1 + wdz[o] * du3;
                }
                finish(p, b0, b1, 0.0, 0.0);
            }
        }
    });
}

void rotation_list(const NeighbourList& nl, Rotation rot, const Geometry& g, std::span<const double> u1,
                   std::span<const double> u3, RotationView out) {
    const auto n = static_cast<std::int64_t>(nl.start.size()) - 1;
#pragma omp parallel for schedule(static)
    for (std::int64_t p = 0; p < n; ++p) {
        if (rot == Rotation::none) {
            out.cm1[p] = out.sn[p] = 0.0;
            continue;
        }
        double b0 = 0.0, b1 = 0.0, b2 = 0.0, b3 = 0.0;
        for (std::int64_t e = nl.start[p]; e < nl.start[p + 1]; ++e) {
            const std::int32_t j = nl.index[e];
            const double du1 = u1[j] - u1[p], du3 = u3[j] - u3[p];
            if (rot == Rotation::polar) {
                const double wdx = nl.w[e] * nl.dx[e], wdz = nl.w[e] * nl.dz[e];
                b0 += du1 * wdx;
                b1 += du1 * wdz;
                b2 += du3 * wdx;
                b3 += du3 * wdz;
            } else {
                const double wdx = nl.wl[e] * nl.dx[e], wdz = nl.wl[e] * nl.dz[e];
                b0 += wdx * du3 - wdz * du1;
                b1 += wdx * du1 + wdz * du3;
            }
        }
        double carg = 0.0, sarg = 0.0;
        if (rot == Rotation::polar) {
            polar_arguments(b0, b1, b2, b3, g.ainv11[p], g.ainv13[p], g.ainv33[p], carg, sarg);
        } else {
            carg = g.n[p] + b1;
            sarg = b0;
        }
        store_rotation(carg, sarg, out.cm1[p], out.sn[p]);
    }
}

void stress_stencil(const Stencil& st, const Coefficients& c, std::span<const double> u1,
                    std::span<const double> u3, std::span<const double> cm1, std::span<const double> sn,
                    std::span<double> p1, std::span<double> p3) {
    const std::int64_t n1 = st.n1;
    const Plan pl = make_plan(st);
    const int nall = pl.size();
    const double* __restrict U1 = u1.data();
    const double* __restrict U3 = u3.data();
    const double* __restrict CM = cm1.data();
    const double* __restrict SN = sn.data();
    double* __restrict P1 = p1.data();
    double* __restrict P3 = p3.data();
    double wdx[Plan::kMax], wdz[Plan::kMax];
    for (int o = 0; o < nall; ++o) wdx[o] = pl.wl[o] * pl.dx[o], wdz[o] = pl.wl[o] * pl.dz[o];
    const double* dx = pl.dx;
    const double* dz = pl.dz;
    const double ds = c.div_scale, q11 = c.q11, q13 = c.q13, q33 = c.q33;
    for_each_row(st, pl, [&](std::int64_t k, std::int64_t ib, std::int64_t ie, const Plan* rp) {
        const std::int64_t row = k * n1;
        if (rp == nullptr) {
            for (std::int64_t i = ib; i < ie; ++i) {
                const std::int64_t p = row + i;
                double e11 = 0.0, e33 = 0.0;
                for (int o = 0; o < nall; ++o) {
                    if (!exists(st, pl, o, i, k)) continue;
                    const std::int64_t j = p + pl.off[o];
                    double q1, q3;
                    relative_displacement(U1[j] - U1[p], U3[j] - U3[p], dx[o], dz[o], CM[p] + CM[j],
                                          SN[p] + SN[j], q1, q3);
                    e11 += wdx[o] * q1;
                    e33 += wdz[o] * q3;
                }
                const double a = ds * e11, b = ds * e33;
                P1[p] = q11 * a + q13 * b;
                P3[p] = q13 * a + q33 * b;
            }
            return;
        }
        stress_row(*rp, row + ib, row + ie, U1, U3, CM, SN, P1, P3, ds, q11, q13, q33);
    });
}

void stress_list(const NeighbourList& nl, const Coefficients& c, std::span<const double> u1,
                 std::span<const double> u3, std::span<const double> cm1, std::span<const double> sn,
                 std::span<double> p1, std::span<double> p3) {
    const auto n = static_cast<std::int64_t>(nl.start.size()) - 1;
#pragma omp parallel for schedule(static)
    for (std::int64_t p = 0; p < n; ++p) {
        double e11 = 0.0, e33 = 0.0;
        for (std::int64_t e = nl.start[p]; e < nl.start[p + 1]; ++e) {
            const std::int32_t j = nl.index[e];
            double q1, q3;
            relative_displacement(u1[j] - u1[p], u3[j] - u3[p], nl.dx[e], nl.dz[e], cm1[p] + cm1[j],
                                  sn[p] + sn[j], q1, q3);
            e11 += nl.wl[e] * nl.dx[e] * q1;
            e33 += nl.wl[e] * nl.dz[e] * q3;
        }
        const double a = c.div_scale * e11, b = c.div_scale * e33;
        p1[p] = c.q11 * a + c.q13 * b;
        p3[p] = c.q13 * a + c.q33 * b;
    }
}

void acceleration_stencil(const Stencil& st, const Coefficients& c, std::span<const double> u1,
                          std::span<const double> u3, std::span<const double> cm1,
                          std::span<const double> sn, std::span<const double> p1,
                          std::span<const double> p3, std::span<double> a1, std::span<double> a3) {
    const std::int64_t n1 = st.n1;
    const Plan pl = make_plan(st);
    const int nall = pl.size();
    const double* __restrict U1 = u1.data();
    const double* __restrict U3 = u3.data();
    const double* __restrict CM = cm1.data();
    const double* __restrict SN = sn.data();
    const double* __restrict P1 = p1.data();
    const double* __restrict P3 = p3.data();
    double* __restrict A1 = a1.data();
    double* __restrict A3 = a3.data();
    double wlg[Plan::kMax], hwdx[Plan::kMax], hwdz[Plan::kMax];
    for (int o = 0; o < nall; ++o)
        wlg[o] = pl.wl[o] * c.c55x2, hwdx[o] = 0.5 * pl.wl[o] * pl.dx[o], hwdz[o] = 0.5 * pl.wl[o] * pl.dz[o];
    const double* dx = pl.dx;
    const double* dz = pl.dz;
    const double as = c.acc_scale;
    for_each_row(st, pl, [&](std::int64_t k, std::int64_t ib, std::int64_t ie, const Plan* rp) {
        const std::int64_t row = k * n1;
        if (rp == nullptr) {
            for (std::int64_t i = ib; i < ie; ++i) {
                const std::int64_t p = row + i;
                double f1 = 0.0, f3 = 0.0;
                for (int o = 0; o < nall; ++o) {
                    if (!exists(st, pl, o, i, k)) continue;
                    const std::int64_t j = p + pl.off[o];
                    double q1, q3;
                    relative_displacement(U1[j] - U1[p], U3[j] - U3[p], dx[o], dz[o], CM[p] + CM[j],
                                          SN[p] + SN[j], q1, q3);
                    f1 += hwdx[o] * (P1[p] + P1[j]) + wlg[o] * q1;
                    f3 += hwdz[o] * (P3[p] + P3[j]) + wlg[o] * q3;
                }
                A1[p] = as * f1;
                A3[p] = as * f3;
            }
            return;
        }
        accel_row(*rp, row + ib, row + ie, U1, U3, CM, SN, P1, P3, A1, A3, c.c55x2, as);
    });
}

void acceleration_list(const NeighbourList& nl, const Coefficients& c, std::span<const double> u1,
                       std::span<const double> u3, std::span<const double> cm1,
                       std::span<const double> sn, std::span<const double> p1,
                       std::span<const double> p3, std::span<double> a1, std::span<double> a3) {
    const auto n = static_cast<std::int64_t>(nl.start.size()) - 1;
    const double g = c.c55x2;
#pragma omp parallel for schedule(static)
    for (std::int64_t p = 0; p < n; ++p) {
        double f1 = 0.0, f3 = 0.0;
        for (std::int64_t e = nl.start[p]; e < nl.start[p + 1]; ++e) {
            const std::int32_t j = nl.index[e];
            double q1, q3;
            relative_displacement(u1[j] - u1[p], u3[j] - u3[p], nl.dx[e], nl.dz[e], cm1[p] + cm1[j],
                                  sn[p] + sn[j], q1, q3);
            const double wl = nl.wl[e];
            f1 += 0.5 * wl * nl.dx[e] * (p1[p] + p1[j]) + wl * g * q1;
            f3 += 0.5 * wl * nl.dz[e] * (p3[p] + p3[j]) + wl * g * q3;
        }
        a1[p] = c.acc_scale * f1;
        a3[p] = c.acc_scale * f3;
    }
}

void variational_gradient_stencil(const Stencil& st, const VariationalParams& vp, const Geometry& g,
                                  std::span<const double> u1, std::span<const double> u3,
                                  std::span<double> y11, std::span<double> y13, std::span<double> y31,
                                  std::span<double> y33, std::span<double> scratch) {
    const std::int64_t n1 = st.n1, n3 = st.n3;
#pragma omp parallel
    {
        double* acc = scratch.data() + static_cast<std::int64_t>(omp_get_thread_num()) * 4 * n1;
        double* __restrict m11 = acc;
        double* __restrict m13 = acc + n1;
        double* __restrict m31 = acc + 2 * n1;
        double* __restrict m33 = acc + 3 * n1;
#pragma omp for schedule(static)
        for (std::int64_t k = 0; k < n3; ++k) {
            std::fill(acc, acc + 4 * n1, 0.0);
            const double* __restrict u1i = u1.data() + k * n1;
            const double* __restrict u3i = u3.data() + k * n1;
            const double* __restrict si = g.cls.data() + k * n1;
            for (const Offset& o : st.offsets) {
                const std::int64_t kk = k + o.dk;
                if (kk < 0 || kk >= n3) continue;
                std::int64_t lo = 0, hi = 0;
                column_range(n1, o.di, lo, hi);
                const double* __restrict u1j = u1.data() + kk * n1 + o.di;
                const double* __restrict u3j = u3.data() + kk * n1 + o.di;
                const double wdx = o.wl * o.dx, wdz = o.wl * o.dz;
                // (V1) numerator sum_j W du (x) r0; a banded offset counts for interior-class i only.
                if (o.banded) {
#pragma omp simd
                    for (std::int64_t i = lo; i < hi; ++i) {
                        const double du1 = si[i] * (u1j[i] - u1i[i]), du3 = si[i] * (u3j[i] - u3i[i]);
                        m11[i] += du1 * wdx, m13[i] += du1 * wdz, m31[i] += du3 * wdx, m33[i] += du3 * wdz;
                    }
                } else {
#pragma omp simd
                    for (std::int64_t i = lo; i < hi; ++i) {
                        const double du1 = u1j[i] - u1i[i], du3 = u3j[i] - u3i[i];
                        m11[i] += du1 * wdx, m13[i] += du1 * wdz, m31[i] += du3 * wdx, m33[i] += du3 * wdz;
                    }
                }
            }
#pragma omp simd
            for (std::int64_t i = 0; i < n1; ++i) {
                const std::int64_t p = k * n1 + i;
                const double b11 = g.binv11[p], b13 = g.binv13[p], b33 = g.binv33[p];
                // G = M B (V1)
                const double g11 = m11[i] * b11 + m13[i] * b13, g13 = m11[i] * b13 + m13[i] * b33;
                const double g31 = m31[i] * b11 + m33[i] * b13, g33 = m31[i] * b13 + m33[i] * b33;
                // Green-Lagrange strain E = 1/2 (G + G^T + G^T G) and S = C : E (V2)
                const double e11 = g11 + 0.5 * (g11 * g11 + g31 * g31);
                const double e33 = g33 + 0.5 * (g13 * g13 + g33 * g33);
                const double e13 = 0.5 * (g13 + g31 + g11 * g13 + g31 * g33);
                const double s11 = vp.C11 * e11 + vp.C13 * e33, s33 = vp.C13 * e11 + vp.C33 * e33;
                const double s13 = 2.0 * vp.C55 * e13;
                // First Piola-Kirchhoff P = F S, F = I + G (V2)
                const double p11 = (1.0 + g11) * s11 + g13 * s13, p13 = (1.0 + g11) * s13 + g13 * s33;
                const double p31 = g31 * s11 + (1.0 + g33) * s13, p33 = g31 * s13 + (1.0 + g33) * s33;
                // Y = (P B - 2c G) / rho (V5)
                y11[p] = vp.inv_rho * (p11 * b11 + p13 * b13 - vp.two_c * g11);
                y13[p] = vp.inv_rho * (p11 * b13 + p13 * b33 - vp.two_c * g13);
                y31[p] = vp.inv_rho * (p31 * b11 + p33 * b13 - vp.two_c * g31);
                y33[p] = vp.inv_rho * (p31 * b13 + p33 * b33 - vp.two_c * g33);
            }
        }
    }
}

void variational_force_stencil(const Stencil& st, const VariationalParams& vp, const Geometry& g,
                               std::span<const double> u1, std::span<const double> u3,
                               std::span<const double> y11, std::span<const double> y13,
                               std::span<const double> y31, std::span<const double> y33,
                               std::span<double> a1, std::span<double> a3) {
    const std::int64_t n1 = st.n1, n3 = st.n3;
    const double c2 = vp.two_c * vp.inv_rho;  // 2c / rho
#pragma omp parallel for schedule(static)
    for (std::int64_t k = 0; k < n3; ++k) {
        double* __restrict f1 = a1.data() + k * n1;
        double* __restrict f3 = a3.data() + k * n1;
        std::fill(f1, f1 + n1, 0.0);
        std::fill(f3, f3 + n1, 0.0);
        const std::int64_t row = k * n1;
        const double* __restrict u1i = u1.data() + row;
        const double* __restrict u3i = u3.data() + row;
        const double* __restrict a11 = y11.data() + row;
        const double* __restrict a13 = y13.data() + row;
        const double* __restrict a31 = y31.data() + row;
        const double* __restrict a33 = y33.data() + row;
        const double* __restrict si = g.cls.data() + row;
        for (const Offset& o : st.offsets) {
            const std::int64_t kk = k + o.dk;
            if (kk < 0 || kk >= n3) continue;
            std::int64_t lo = 0, hi = 0;
            column_range(n1, o.di, lo, hi);
            const std::int64_t off = kk * n1 + o.di;
            const double* __restrict u1j = u1.data() + off;
            const double* __restrict u3j = u3.data() + off;
            const double* __restrict b11 = y11.data() + off;
            const double* __restrict b13 = y13.data() + off;
            const double* __restrict b31 = y31.data() + off;
            const double* __restrict b33 = y33.data() + off;
            const double* __restrict sj = g.cls.data() + off;
            const double wdx = o.wl * o.dx, wdz = o.wl * o.dz, wc = o.wl * c2;
            if (o.banded) {
                // W_kj = W cls_k, W_jk = W cls_j (V5)
#pragma omp simd
                for (std::int64_t i = lo; i < hi; ++i) {
                    const double sk = si[i], sl = sj[i], ss = sk + sl;
                    f1[i] += wdx * (sk * a11[i] + sl * b11[i]) + wdz * (sk * a13[i] + sl * b13[i]) +
                             wc * ss * (u1j[i] - u1i[i]);
                    f3[i] += wdx * (sk * a31[i] + sl * b31[i]) + wdz * (sk * a33[i] + sl * b33[i]) +
                             wc * ss * (u3j[i] - u3i[i]);
                }
            } else if (o.dk == 0) {
#pragma omp simd
                for (std::int64_t i = lo; i < hi; ++i) {  // dz = 0
                    f1[i] += wdx * (a11[i] + b11[i]) + 2.0 * wc * (u1j[i] - u1i[i]);
                    f3[i] += wdx * (a31[i] + b31[i]) + 2.0 * wc * (u3j[i] - u3i[i]);
                }
            } else if (o.di == 0) {
#pragma omp simd
                for (std::int64_t i = lo; i < hi; ++i) {  // dx = 0
                    f1[i] += wdz * (a13[i] + b13[i]) + 2.0 * wc * (u1j[i] - u1i[i]);
                    f3[i] += wdz * (a33[i] + b33[i]) + 2.0 * wc * (u3j[i] - u3i[i]);
                }
            } else {
#pragma omp simd
                for (std::int64_t i = lo; i < hi; ++i) {
                    f1[i] += wdx * (a11[i] + b11[i]) + wdz * (a13[i] + b13[i]) + 2.0 * wc * (u1j[i] - u1i[i]);
                    f3[i] += wdx * (a31[i] + b31[i]) + wdz * (a33[i] + b33[i]) + 2.0 * wc * (u3j[i] - u3i[i]);
                }
            }
        }
    }
}

void lsmps_fit_stencil(const Stencil& st, const VariationalParams& vp, const LsmpsGeometry& lg,
                       std::span<const double> u1, std::span<const double> u3, std::span<double> y,
                       std::span<double> scratch) {
    const std::int64_t n1 = st.n1, n3 = st.n3, n = n1 * n3;
    const double il = 1.0 / lg.l0;
#pragma omp parallel
    {
        double* acc = scratch.data() + static_cast<std::int64_t>(omp_get_thread_num()) * 10 * n1;
#pragma omp for schedule(static)
        for (std::int64_t k = 0; k < n3; ++k) {
            std::fill(acc, acc + 10 * n1, 0.0);
            const double* __restrict u1i = u1.data() + k * n1;
            const double* __restrict u3i = u3.data() + k * n1;
            for (const Offset& o : st.offsets) {
                const std::int64_t kk = k + o.dk;
                if (kk < 0 || kk >= n3) continue;
                std::int64_t lo = 0, hi = 0;
                column_range(n1, o.di, lo, hi);
                const double* __restrict u1j = u1.data() + kk * n1 + o.di;
                const double* __restrict u3j = u3.data() + kk * n1 + o.di;
                // W phi(r0) (L1)
                const double f[5] = {o.wl * o.dx, o.wl * o.dz, o.wl * 0.5 * o.dx * o.dx * il, o.wl * o.dx * o.dz * il,
                                     o.wl * 0.5 * o.dz * o.dz * il};
                for (int m = 0; m < 5; ++m) {
                    double* __restrict r1 = acc + m * n1;
                    double* __restrict r3 = acc + (5 + m) * n1;
                    const double fm = f[m];
                    if (fm == 0.0) continue;
#pragma omp simd
                    for (std::int64_t i = lo; i < hi; ++i) {
                        r1[i] += fm * (u1j[i] - u1i[i]);
                        r3[i] += fm * (u3j[i] - u3i[i]);
                    }
                }
            }
            for (std::int64_t i = 0; i < n1; ++i) {
                const std::int64_t p = k * n1 + i;
                const double* mi = lg.minv.data() + 25 * static_cast<std::size_t>(lg.type[p]);
                double c1[5], c3[5];  // C = rhs M^-1 (M symmetric)
                for (int b = 0; b < 5; ++b) {
                    double s1 = 0.0, s3 = 0.0;
                    for (int m = 0; m < 5; ++m) s1 += acc[m * n1 + i] * mi[m * 5 + b], s3 += acc[(5 + m) * n1 + i] * mi[m * 5 + b];
                    c1[b] = s1, c3[b] = s3;
                }
                const double g11 = c1[0], g13 = c1[1], g31 = c3[0], g33 = c3[1];
                const double e11 = g11 + 0.5 * (g11 * g11 + g31 * g31);
                const double e33 = g33 + 0.5 * (g13 * g13 + g33 * g33);
                const double e13 = 0.5 * (g13 + g31 + g11 * g13 + g31 * g33);
                const double s11 = vp.C11 * e11 + vp.C13 * e33, s33 = vp.C13 * e11 + vp.C33 * e33;
                const double s13 = 2.0 * vp.C55 * e13;
                const double p11 = (1.0 + g11) * s11 + g13 * s13, p13 = (1.0 + g11) * s13 + g13 * s33;
                const double p31 = g31 * s11 + (1.0 + g33) * s13, p33 = g31 * s13 + (1.0 + g33) * s33;
                // Y = (P [M^-1]_{rows 1,2} - 2c C) / rho (L2)
                for (int b = 0; b < 5; ++b) {
                    y[static_cast<std::size_t>(b) * n + p] =
                        vp.inv_rho * (p11 * mi[0 * 5 + b] + p13 * mi[1 * 5 + b] - vp.two_c * c1[b]);
                    y[static_cast<std::size_t>(5 + b) * n + p] =
                        vp.inv_rho * (p31 * mi[0 * 5 + b] + p33 * mi[1 * 5 + b] - vp.two_c * c3[b]);
                }
            }
        }
    }
}

void lsmps_force_stencil(const Stencil& st, const VariationalParams& vp, const LsmpsGeometry& lg,
                         std::span<const double> u1, std::span<const double> u3, std::span<const double> y,
                         std::span<double> a1, std::span<double> a3) {
    const std::int64_t n1 = st.n1, n3 = st.n3, n = n1 * n3;
    const double c4 = 2.0 * vp.two_c * vp.inv_rho, il = 1.0 / lg.l0;
#pragma omp parallel for schedule(static)
    for (std::int64_t k = 0; k < n3; ++k) {
        double* __restrict f1 = a1.data() + k * n1;
        double* __restrict f3 = a3.data() + k * n1;
        std::fill(f1, f1 + n1, 0.0);
        std::fill(f3, f3 + n1, 0.0);
        const std::int64_t row = k * n1;
        const double* __restrict u1i = u1.data() + row;
        const double* __restrict u3i = u3.data() + row;
        for (const Offset& o : st.offsets) {
            const std::int64_t kk = k + o.dk;
            if (kk < 0 || kk >= n3) continue;
            std::int64_t lo = 0, hi = 0;
            column_range(n1, o.di, lo, hi);
            const std::int64_t off = kk * n1 + o.di;
            const double* __restrict u1j = u1.data() + off;
            const double* __restrict u3j = u3.data() + off;
            const double w = o.wl, lx = o.dx, lz = o.dz, q0 = 0.5 * o.dx * o.dx * il, q1 = o.dx * o.dz * il,
                         q2 = 0.5 * o.dz * o.dz * il;
            // Y component b of a = 1 (rows 0-4) and a = 3 (rows 5-9), at i (own row) and j.
            auto yi = [&](int r) { return y.data() + static_cast<std::size_t>(r) * n + row; };
            auto yj = [&](int r) { return y.data() + static_cast<std::size_t>(r) * n + off; };
            const double *__restrict a10 = yi(0), *__restrict a11 = yi(1), *__restrict a12 = yi(2),
                         *__restrict a13 = yi(3), *__restrict a14 = yi(4);
            const double *__restrict a30 = yi(5), *__restrict a31 = yi(6), *__restrict a32 = yi(7),
                         *__restrict a33 = yi(8), *__restrict a34 = yi(9);
            const double *__restrict b10 = yj(0), *__restrict b11 = yj(1), *__restrict b12 = yj(2),
                         *__restrict b13 = yj(3), *__restrict b14 = yj(4);
            const double *__restrict b30 = yj(5), *__restrict b31 = yj(6), *__restrict b32 = yj(7),
                         *__restrict b33 = yj(8), *__restrict b34 = yj(9);
#pragma omp simd
            for (std::int64_t i = lo; i < hi; ++i) {
                f1[i] += w * ((a10[i] + b10[i]) * lx + (a11[i] + b11[i]) * lz + (a12[i] - b12[i]) * q0 +
                              (a13[i] - b13[i]) * q1 + (a14[i] - b14[i]) * q2 + c4 * (u1j[i] - u1i[i]));
                f3[i] += w * ((a30[i] + b30[i]) * lx + (a31[i] + b31[i]) * lz + (a32[i] - b32[i]) * q0 +
                              (a33[i] - b33[i]) * q1 + (a34[i] - b34[i]) * q2 + c4 * (u3j[i] - u3i[i]));
            }
        }
    }
}

UpdateSums symplectic_euler(double dt, std::span<const double> a1, std::span<const double> a3,
                            std::span<double> v1, std::span<double> v3, std::span<double> u1,
                            std::span<double> u3) {
    const auto n = static_cast<std::int64_t>(u1.size());
    double v2 = 0.0, ua = 0.0;
#pragma omp parallel for simd schedule(static) reduction(+ : v2, ua)
    for (std::int64_t p = 0; p < n; ++p) {
        ua += u1[p] * a1[p] + u3[p] * a3[p];
        const double w1 = v1[p] + dt * a1[p], w3 = v3[p] + dt * a3[p];  // (S13)
        v2 += v1[p] * w1 + v3[p] * w3;
        v1[p] = w1;
        v3[p] = w3;
        u1[p] += dt * v1[p];  // (S14)
        u3[p] += dt * v3[p];
    }
    return {v2, ua};
}

}  // namespace wave::mps
