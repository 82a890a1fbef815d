#include "mps/kernels.hpp"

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
    int bx = 0, bz = 0, bd = 0;  // of which `banded` (variational variants): the last of each group
    int R = 0;                   // max |di|, |dk|
    std::int64_t off[kMax];      // (dk n1 + di), grouped x | z | diagonal, each ordinary | banded
    int di[kMax], dk[kMax];
    bool banded[kMax];
    double dx[kMax], dz[kMax], w[kMax], wl[kMax];
    [[nodiscard]] int size() const { return nx + nz + nd; }
};

Plan make_plan(const Stencil& st) {
    Plan pl;
    if (static_cast<int>(st.offsets.size()) > Plan::kMax) throw std::length_error("mps: stencil too large");
    int m = 0;
    auto add = [&](const Offset& o) {
        pl.off[m] = o.dk * st.n1 + o.di, pl.di[m] = o.di, pl.dk[m] = o.dk, pl.banded[m] = o.banded;
        pl.dx[m] = o.dx, pl.dz[m] = o.dz, pl.w[m] = o.w, pl.wl[m] = o.wl;
        pl.R = std::max({pl.R, std::abs(o.di), std::abs(o.dk)});
        ++m;
    };
    auto group = [&](auto in_group, int& count, int& banded) {
        for (const Offset& o : st.offsets) if (in_group(o) && !o.banded) add(o), ++count;
        for (const Offset& o : st.offsets) if (in_group(o) && o.banded) add(o), ++count, ++banded;
    };
    group([](const Offset& o) { return o.dk == 0; }, pl.nx, pl.bx);
    group([](const Offset& o) { return o.di == 0 && o.dk != 0; }, pl.nz, pl.bz);
    group([](const Offset& o) { return o.di != 0 && o.dk != 0; }, pl.nd, pl.bd);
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
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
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

// ---------------------------------------------------------------------------------------------
// The variational variants' stencil passes (V1-V5), in the manner of the seed's: each particle's
// pairs summed in registers, one vectorised loop per row over the full-stencil columns, the edges
// with each offset checked for existence. The axis pairs skip their zero component's terms (they
// would add +-0). A banded offset carries W_o cls_i: its terms are multiplied by the class of the
// particle (and, in the force, of its neighbour) exactly as (V1, V5) are written.
namespace {

// (V1, V2, V5): G = M B, Green-Lagrange E, S = C : E, P = F S, Y = (P B - 2c G) / rho.
[[gnu::always_inline]] inline void variational_y(const VariationalParams& vp, double m11, double m13, double m31,
                                                 double m33, double b11, double b13, double b33, double& y11,
                                                 double& y13, double& y31, double& y33) {
    // G = M B (V1)
    const double g11 = m11 * b11 + m13 * b13, g13 = m11 * b13 + m13 * b33;
    const double g31 = m31 * b11 + m33 * b13, g33 = m31 * b13 + m33 * b33;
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
    y11 = vp.inv_rho * (p11 * b11 + p13 * b13 - vp.two_c * g11);
    y13 = vp.inv_rho * (p11 * b13 + p13 * b33 - vp.two_c * g13);
    y31 = vp.inv_rho * (p31 * b11 + p33 * b13 - vp.two_c * g31);
    y33 = vp.inv_rho * (p31 * b13 + p33 * b33 - vp.two_c * g33);
}

// The full-stencil rows [pb, pe). NX, NZ, ND > 0 fix the stencil's shape at compile time and
// BX, BZ, BD how many of each group are banded (corrected at re = 2.1: 4, 4, 4 / 0, 0, 0; drp:
// 4, 4, 0 / 2, 2, 0); NX = 0 takes all six from the plan.
template <int NX, int NZ, int ND, int BX, int BZ, int BD>
[[gnu::always_inline]] inline void vgrad_row_t(const Plan& pl, std::int64_t pb, std::int64_t pe,
                                               const double* __restrict U1, const double* __restrict U3,
                                               const double* __restrict CL, const double* __restrict B11,
                                               const double* __restrict B13, const double* __restrict B33,
                                               double* __restrict Y11, double* __restrict Y13,
                                               double* __restrict Y31, double* __restrict Y33, const double* wdx_,
                                               const double* wdz_, VariationalParams vp) {
    const int xb = NX > 0 ? NX - BX : pl.nx - pl.bx;  // group x: [0, xb) ordinary, [xb, nx) banded
    const int nx = NX > 0 ? NX : pl.nx;
    const int zb = NX > 0 ? NX + NZ - BZ : pl.nx + pl.nz - pl.bz;
    const int nxz = NX > 0 ? NX + NZ : pl.nx + pl.nz;
    const int db = NX > 0 ? NX + NZ + ND - BD : pl.nx + pl.nz + pl.nd - pl.bd;
    const int nall = NX > 0 ? NX + NZ + ND : pl.nx + pl.nz + pl.nd;
    const bool any_banded = NX > 0 ? BX + BZ + BD > 0 : pl.bx + pl.bz + pl.bd > 0;
    std::int64_t off[Plan::kMax];
    double wdx[Plan::kMax], wdz[Plan::kMax];
    for (int o = 0; o < nall; ++o) off[o] = pl.off[o], wdx[o] = wdx_[o], wdz[o] = wdz_[o];
#pragma omp simd
    for (std::int64_t p = pb; p < pe; ++p) {
        const double u1c = U1[p], u3c = U3[p];
        const double sc = any_banded ? CL[p] : 1.0;
        // (V1) M = sum_j W du (x) r0
        double m11 = 0.0, m13 = 0.0, m31 = 0.0, m33 = 0.0;
        #pragma GCC unroll 32
        for (int o = 0; o < xb; ++o) {  // dz = 0
            m11 += (U1[p + off[o]] - u1c) * wdx[o];
            m31 += (U3[p + off[o]] - u3c) * wdx[o];
        }
        #pragma GCC unroll 32
        for (int o = xb; o < nx; ++o) {
            m11 += sc * (U1[p + off[o]] - u1c) * wdx[o];
            m31 += sc * (U3[p + off[o]] - u3c) * wdx[o];
        }
        #pragma GCC unroll 32
        for (int o = nx; o < zb; ++o) {  // dx = 0
            m13 += (U1[p + off[o]] - u1c) * wdz[o];
            m33 += (U3[p + off[o]] - u3c) * wdz[o];
        }
        #pragma GCC unroll 32
        for (int o = zb; o < nxz; ++o) {
            m13 += sc * (U1[p + off[o]] - u1c) * wdz[o];
            m33 += sc * (U3[p + off[o]] - u3c) * wdz[o];
        }
        #pragma GCC unroll 32
        for (int o = nxz; o < db; ++o) {
            const double du1 = U1[p + off[o]] - u1c, du3 = U3[p + off[o]] - u3c;
            m11 += du1 * wdx[o], m13 += du1 * wdz[o], m31 += du3 * wdx[o], m33 += du3 * wdz[o];
        }
        #pragma GCC unroll 32
        for (int o = db; o < nall; ++o) {
            const double du1 = sc * (U1[p + off[o]] - u1c), du3 = sc * (U3[p + off[o]] - u3c);
            m11 += du1 * wdx[o], m13 += du1 * wdz[o], m31 += du3 * wdx[o], m33 += du3 * wdz[o];
        }
        variational_y(vp, m11, m13, m31, m33, B11[p], B13[p], B33[p], Y11[p], Y13[p], Y31[p], Y33[p]);
    }
}

template <int NX, int NZ, int ND, int BX, int BZ, int BD>
[[gnu::always_inline]] inline void vforce_row_t(const Plan& pl, std::int64_t pb, std::int64_t pe,
                                                const double* __restrict U1, const double* __restrict U3,
                                                const double* __restrict CL, const double* __restrict Y11,
                                                const double* __restrict Y13, const double* __restrict Y31,
                                                const double* __restrict Y33, double* __restrict A1,
                                                double* __restrict A3, const double* wdx_, const double* wdz_,
                                                const double* wc_) {
    const int xb = NX > 0 ? NX - BX : pl.nx - pl.bx;
    const int nx = NX > 0 ? NX : pl.nx;
    const int zb = NX > 0 ? NX + NZ - BZ : pl.nx + pl.nz - pl.bz;
    const int nxz = NX > 0 ? NX + NZ : pl.nx + pl.nz;
    const int db = NX > 0 ? NX + NZ + ND - BD : pl.nx + pl.nz + pl.nd - pl.bd;
    const int nall = NX > 0 ? NX + NZ + ND : pl.nx + pl.nz + pl.nd;
    const bool any_banded = NX > 0 ? BX + BZ + BD > 0 : pl.bx + pl.bz + pl.bd > 0;
    std::int64_t off[Plan::kMax];
    double wdx[Plan::kMax], wdz[Plan::kMax], wc[Plan::kMax], wc2[Plan::kMax];
    for (int o = 0; o < nall; ++o)
        off[o] = pl.off[o], wdx[o] = wdx_[o], wdz[o] = wdz_[o], wc[o] = wc_[o], wc2[o] = 2.0 * wc_[o];
#pragma omp simd
    for (std::int64_t p = pb; p < pe; ++p) {
        const double u1c = U1[p], u3c = U3[p];
        const double a11 = Y11[p], a13 = Y13[p], a31 = Y31[p], a33 = Y33[p];
        const double sk = any_banded ? CL[p] : 1.0;
        const double sa11 = sk * a11, sa13 = sk * a13, sa31 = sk * a31, sa33 = sk * a33;
        double f1 = 0.0, f3 = 0.0;
        // (V5) ordinary: W_kj = W_jk = W; banded: W_kj = W cls_k, W_jk = W cls_j
        #pragma GCC unroll 32
        for (int o = 0; o < xb; ++o) {  // dz = 0
            const std::int64_t j = p + off[o];
            f1 += wdx[o] * (a11 + Y11[j]) + wc2[o] * (U1[j] - u1c);
            f3 += wdx[o] * (a31 + Y31[j]) + wc2[o] * (U3[j] - u3c);
        }
        #pragma GCC unroll 32
        for (int o = xb; o < nx; ++o) {
            const std::int64_t j = p + off[o];
            const double sl = CL[j], ss = sk + sl;
            f1 += wdx[o] * (sa11 + sl * Y11[j]) + wc[o] * ss * (U1[j] - u1c);
            f3 += wdx[o] * (sa31 + sl * Y31[j]) + wc[o] * ss * (U3[j] - u3c);
        }
        #pragma GCC unroll 32
        for (int o = nx; o < zb; ++o) {  // dx = 0
            const std::int64_t j = p + off[o];
            f1 += wdz[o] * (a13 + Y13[j]) + wc2[o] * (U1[j] - u1c);
            f3 += wdz[o] * (a33 + Y33[j]) + wc2[o] * (U3[j] - u3c);
        }
        #pragma GCC unroll 32
        for (int o = zb; o < nxz; ++o) {
            const std::int64_t j = p + off[o];
            const double sl = CL[j], ss = sk + sl;
            f1 += wdz[o] * (sa13 + sl * Y13[j]) + wc[o] * ss * (U1[j] - u1c);
            f3 += wdz[o] * (sa33 + sl * Y33[j]) + wc[o] * ss * (U3[j] - u3c);
        }
        #pragma GCC unroll 32
        for (int o = nxz; o < db; ++o) {
            const std::int64_t j = p + off[o];
            f1 += wdx[o] * (a11 + Y11[j]) + wdz[o] * (a13 + Y13[j]) + wc2[o] * (U1[j] - u1c);
            f3 += wdx[o] * (a31 + Y31[j]) + wdz[o] * (a33 + Y33[j]) + wc2[o] * (U3[j] - u3c);
        }
        #pragma GCC unroll 32
        for (int o = db; o < nall; ++o) {
            const std::int64_t j = p + off[o];
            const double sl = CL[j], ss = sk + sl;
            f1 += wdx[o] * (sa11 + sl * Y11[j]) + wdz[o] * (sa13 + sl * Y13[j]) + wc[o] * ss * (U1[j] - u1c);
            f3 += wdx[o] * (sa31 + sl * Y31[j]) + wdz[o] * (sa33 + sl * Y33[j]) + wc[o] * ss * (U3[j] - u3c);
        }
        A1[p] = f1;
        A3[p] = f3;
    }
}

#define WAVE_MPS_VDISPATCH(fn, pl, ...)                                                            \
    do {                                                                                           \
        const bool plain_ = (pl).bx == 0 && (pl).bz == 0 && (pl).bd == 0;                          \
        if ((pl).nx == 4 && (pl).nz == 4 && (pl).nd == 4 && plain_)                                \
            fn##_t<4, 4, 4, 0, 0, 0>(pl, __VA_ARGS__);                                             \
        else if ((pl).nx == 4 && (pl).nz == 4 && (pl).nd == 0 && (pl).bx == 2 && (pl).bz == 2)     \
            fn##_t<4, 4, 0, 2, 2, 0>(pl, __VA_ARGS__);                                             \
        else                                                                                       \
            fn##_t<0, 0, 0, 0, 0, 0>(pl, __VA_ARGS__);                                             \
    } while (false)

WAVE_MPS_CLONES void vgrad_row(const Plan& pl, std::int64_t pb, std::int64_t pe, const double* U1, const double* U3,
                               const double* CL, const double* B11, const double* B13, const double* B33,
                               double* Y11, double* Y13, double* Y31, double* Y33, const double* wdx,
                               const double* wdz, VariationalParams vp) {
    WAVE_MPS_VDISPATCH(vgrad_row, pl, pb, pe, U1, U3, CL, B11, B13, B33, Y11, Y13, Y31, Y33, wdx, wdz, vp);
}
WAVE_MPS_CLONES void vforce_row(const Plan& pl, std::int64_t pb, std::int64_t pe, const double* U1,
                                const double* U3, const double* CL, const double* Y11, const double* Y13,
                                const double* Y31, const double* Y33, double* A1, double* A3, const double* wdx,
                                const double* wdz, const double* wc) {
    WAVE_MPS_VDISPATCH(vforce_row, pl, pb, pe, U1, U3, CL, Y11, Y13, Y31, Y33, A1, A3, wdx, wdz, wc);
}

}  // namespace

void variational_gradient_stencil(const Stencil& st, const VariationalParams& vp, const Geometry& g,
                                  std::span<const double> u1, std::span<const double> u3,
                                  std::span<double> y11, std::span<double> y13, std::span<double> y31,
                                  std::span<double> y33) {
    const std::int64_t n1 = st.n1;
    const Plan pl = make_plan(st);
    const int nall = pl.size();
    const double* __restrict U1 = u1.data();
    const double* __restrict U3 = u3.data();
    const double* __restrict CL = g.cls.data();
    const double* __restrict B11 = g.binv11.data();
    const double* __restrict B13 = g.binv13.data();
    const double* __restrict B33 = g.binv33.data();
    double* __restrict Y11 = y11.data();
    double* __restrict Y13 = y13.data();
    double* __restrict Y31 = y31.data();
    double* __restrict Y33 = y33.data();
    double wdx[Plan::kMax], wdz[Plan::kMax];
    for (int o = 0; o < nall; ++o) wdx[o] = pl.wl[o] * pl.dx[o], wdz[o] = pl.wl[o] * pl.dz[o];
    const VariationalParams v = vp;
    for_each_row(st, pl, [&](std::int64_t k, std::int64_t ib, std::int64_t ie, const Plan* rp) {
        const bool full = rp == &pl;  // the rows next to the top and bottom faces: per particle
        const std::int64_t row = k * n1;
        if (!full) {
            for (std::int64_t i = ib; i < ie; ++i) {
                const std::int64_t p = row + i;
                double m11 = 0.0, m13 = 0.0, m31 = 0.0, m33 = 0.0;
                for (int o = 0; o < nall; ++o) {
                    if (!exists(st, pl, o, i, k)) continue;
                    const std::int64_t j = p + pl.off[o];
                    double du1 = U1[j] - U1[p], du3 = U3[j] - U3[p];
                    if (pl.banded[o]) du1 = CL[p] * du1, du3 = CL[p] * du3;  // W cls_i
                    m11 += du1 * wdx[o], m13 += du1 * wdz[o], m31 += du3 * wdx[o], m33 += du3 * wdz[o];
                }
                variational_y(v, m11, m13, m31, m33, B11[p], B13[p], B33[p], Y11[p], Y13[p], Y31[p], Y33[p]);
            }
            return;
        }
        vgrad_row(pl, row + ib, row + ie, U1, U3, CL, B11, B13, B33, Y11, Y13, Y31, Y33, wdx, wdz, v);
    });
}

void variational_force_stencil(const Stencil& st, const VariationalParams& vp, const Geometry& g,
                               std::span<const double> u1, std::span<const double> u3,
                               std::span<const double> y11, std::span<const double> y13,
                               std::span<const double> y31, std::span<const double> y33,
                               std::span<double> a1, std::span<double> a3) {
    const std::int64_t n1 = st.n1;
    const Plan pl = make_plan(st);
    const int nall = pl.size();
    const double* __restrict U1 = u1.data();
    const double* __restrict U3 = u3.data();
    const double* __restrict CL = g.cls.data();
    const double* __restrict Y11 = y11.data();
    const double* __restrict Y13 = y13.data();
    const double* __restrict Y31 = y31.data();
    const double* __restrict Y33 = y33.data();
    double* __restrict A1 = a1.data();
    double* __restrict A3 = a3.data();
    const double c2 = vp.two_c * vp.inv_rho;  // 2c / rho
    double wdx[Plan::kMax], wdz[Plan::kMax], wc[Plan::kMax];
    for (int o = 0; o < nall; ++o)
        wdx[o] = pl.wl[o] * pl.dx[o], wdz[o] = pl.wl[o] * pl.dz[o], wc[o] = pl.wl[o] * c2;
    for_each_row(st, pl, [&](std::int64_t k, std::int64_t ib, std::int64_t ie, const Plan* rp) {
        const bool full = rp == &pl;  // the rows next to the top and bottom faces: per particle
        const std::int64_t row = k * n1;
        if (!full) {
            for (std::int64_t i = ib; i < ie; ++i) {
                const std::int64_t p = row + i;
                const double sk = CL[p];
                double f1 = 0.0, f3 = 0.0;
                for (int o = 0; o < nall; ++o) {
                    if (!exists(st, pl, o, i, k)) continue;
                    const std::int64_t j = p + pl.off[o];
                    const double du1 = U1[j] - U1[p], du3 = U3[j] - U3[p];
                    if (pl.banded[o]) {  // W_kj = W cls_k, W_jk = W cls_j (V5)
                        const double sl = CL[j], ss = sk + sl;
                        f1 += wdx[o] * (sk * Y11[p] + sl * Y11[j]) + wdz[o] * (sk * Y13[p] + sl * Y13[j]) +
                              wc[o] * ss * du1;
                        f3 += wdx[o] * (sk * Y31[p] + sl * Y31[j]) + wdz[o] * (sk * Y33[p] + sl * Y33[j]) +
                              wc[o] * ss * du3;
                    } else {
                        f1 += wdx[o] * (Y11[p] + Y11[j]) + wdz[o] * (Y13[p] + Y13[j]) + 2.0 * wc[o] * du1;
                        f3 += wdx[o] * (Y31[p] + Y31[j]) + wdz[o] * (Y33[p] + Y33[j]) + 2.0 * wc[o] * du3;
                    }
                }
                A1[p] = f1;
                A3[p] = f3;
            }
            return;
        }
        vforce_row(pl, row + ib, row + ie, U1, U3, CL, Y11, Y13, Y31, Y33, A1, A3, wdx, wdz, wc);
    });
}

// lsmps (L1, L2) the same way: the fit's ten sums and the force's pair terms in registers, the
// axis pairs skipping the basis terms their zero component makes zero (the former passes skipped
// them too). The full-stencil columns all have the same neighbourhood type (every offset present),
// so a row segment whose types agree reads one M^-1 (broadcast); any other segment takes the
// per-particle loop.
namespace {

// (L1, L2): C = rhs M^-1, G = C's first two columns, Y = (P [M^-1]_{rows 1,2} - 2c C) / rho into
// y[b n + p] (a = 1: b = 0..4, a = 3: b = 5..9).
// The fit's sums rhs = sum_j W (u_j - u_i) (x) phi_ij as scalars (r1m, r3m: component 1, 3; basis m).
[[gnu::always_inline]] inline void lsmps_y(const VariationalParams& vp, const double* mi, double r10, double r11,
                                           double r12, double r13, double r14, double r30, double r31, double r32,
                                           double r33, double r34, double* __restrict y, std::int64_t n,
                                           std::int64_t p) {
    const double r1[5] = {r10, r11, r12, r13, r14}, r3[5] = {r30, r31, r32, r33, r34};
    double c1[5], c3[5];  // C = rhs M^-1 (M symmetric)
    #pragma GCC unroll 5
    for (int b = 0; b < 5; ++b) {
        double s1 = 0.0, s3 = 0.0;
        #pragma GCC unroll 5
        for (int m = 0; m < 5; ++m) s1 += r1[m] * mi[m * 5 + b], s3 += r3[m] * mi[m * 5 + b];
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
    #pragma GCC unroll 5
    for (int b = 0; b < 5; ++b) {
        y[b * n + p] = vp.inv_rho * (p11 * mi[0 * 5 + b] + p13 * mi[1 * 5 + b] - vp.two_c * c1[b]);
        y[(5 + b) * n + p] = vp.inv_rho * (p31 * mi[0 * 5 + b] + p33 * mi[1 * 5 + b] - vp.two_c * c3[b]);
    }
}

// ph[m * kMax + o]: W phi_m(r0_o) (L1).
template <int NX, int NZ, int ND>
[[gnu::always_inline]] inline void lfit_row_t(const Plan& pl, std::int64_t pb, std::int64_t pe,
                                              const double* __restrict U1, const double* __restrict U3,
                                              const double* __restrict MI, double* __restrict Y, std::int64_t n,
                                              const double* ph_, VariationalParams vp) {
    const int nx = NX > 0 ? NX : pl.nx;
    const int nxz = NX > 0 ? NX + NZ : pl.nx + pl.nz;
    const int nall = NX > 0 ? NX + NZ + ND : pl.nx + pl.nz + pl.nd;
    std::int64_t off[Plan::kMax];
    double ph[5][Plan::kMax], mi[25];
    for (int o = 0; o < nall; ++o) {
        off[o] = pl.off[o];
        for (int m = 0; m < 5; ++m) ph[m][o] = ph_[m * Plan::kMax + o];
    }
    for (int m = 0; m < 25; ++m) mi[m] = MI[m];
#pragma omp simd
    for (std::int64_t p = pb; p < pe; ++p) {
        const double u1c = U1[p], u3c = U3[p];
        double r10 = 0.0, r11 = 0.0, r12 = 0.0, r13 = 0.0, r14 = 0.0;
        double r30 = 0.0, r31 = 0.0, r32 = 0.0, r33 = 0.0, r34 = 0.0;
        #pragma GCC unroll 32
        for (int o = 0; o < nx; ++o) {  // dz = 0: phi = (dx, 0, dx^2 / 2 l0, 0, 0)
            const double du1 = U1[p + off[o]] - u1c, du3 = U3[p + off[o]] - u3c;
            r10 += ph[0][o] * du1, r30 += ph[0][o] * du3;
            r12 += ph[2][o] * du1, r32 += ph[2][o] * du3;
        }
        #pragma GCC unroll 32
        for (int o = nx; o < nxz; ++o) {  // dx = 0: phi = (0, dz, 0, 0, dz^2 / 2 l0)
            const double du1 = U1[p + off[o]] - u1c, du3 = U3[p + off[o]] - u3c;
            r11 += ph[1][o] * du1, r31 += ph[1][o] * du3;
            r14 += ph[4][o] * du1, r34 += ph[4][o] * du3;
        }
        #pragma GCC unroll 32
        for (int o = nxz; o < nall; ++o) {
            const double du1 = U1[p + off[o]] - u1c, du3 = U3[p + off[o]] - u3c;
            r10 += ph[0][o] * du1, r30 += ph[0][o] * du3;
            r11 += ph[1][o] * du1, r31 += ph[1][o] * du3;
            r12 += ph[2][o] * du1, r32 += ph[2][o] * du3;
            r13 += ph[3][o] * du1, r33 += ph[3][o] * du3;
            r14 += ph[4][o] * du1, r34 += ph[4][o] * du3;
        }
        lsmps_y(vp, mi, r10, r11, r12, r13, r14, r30, r31, r32, r33, r34, Y, n, p);
    }
}

// lq[m * kMax + o]: (w, dx, dz, q0, q1, q2) of offset o, q = (dx^2 / 2, dx dz, dz^2 / 2) / l0.
template <int NX, int NZ, int ND>
[[gnu::always_inline]] inline void lforce_row_t(const Plan& pl, std::int64_t pb, std::int64_t pe,
                                                const double* __restrict U1, const double* __restrict U3,
                                                const double* __restrict Y, std::int64_t n, double* __restrict A1,
                                                double* __restrict A3, const double* lq_, double c4) {
    const int nx = NX > 0 ? NX : pl.nx;
    const int nxz = NX > 0 ? NX + NZ : pl.nx + pl.nz;
    const int nall = NX > 0 ? NX + NZ + ND : pl.nx + pl.nz + pl.nd;
    std::int64_t off[Plan::kMax];
    double w[Plan::kMax], lx[Plan::kMax], lz[Plan::kMax], q0[Plan::kMax], q1[Plan::kMax], q2[Plan::kMax];
    for (int o = 0; o < nall; ++o) {
        off[o] = pl.off[o], w[o] = lq_[o], lx[o] = lq_[Plan::kMax + o], lz[o] = lq_[2 * Plan::kMax + o];
        q0[o] = lq_[3 * Plan::kMax + o], q1[o] = lq_[4 * Plan::kMax + o], q2[o] = lq_[5 * Plan::kMax + o];
    }
#pragma omp simd
    for (std::int64_t p = pb; p < pe; ++p) {
        const double u1c = U1[p], u3c = U3[p];
        const double a10 = Y[p], a11 = Y[n + p], a12 = Y[2 * n + p], a13 = Y[3 * n + p], a14 = Y[4 * n + p];
        const double a30 = Y[5 * n + p], a31 = Y[6 * n + p], a32 = Y[7 * n + p], a33 = Y[8 * n + p],
                     a34 = Y[9 * n + p];
        double f1 = 0.0, f3 = 0.0;
        #pragma GCC unroll 32
        for (int o = 0; o < nx; ++o) {  // dz = 0: lz = q1 = q2 = 0
            const std::int64_t j = p + off[o];
            f1 += w[o] * ((a10 + Y[j]) * lx[o] + (a12 - Y[2 * n + j]) * q0[o] + c4 * (U1[j] - u1c));
            f3 += w[o] * ((a30 + Y[5 * n + j]) * lx[o] + (a32 - Y[7 * n + j]) * q0[o] + c4 * (U3[j] - u3c));
        }
        #pragma GCC unroll 32
        for (int o = nx; o < nxz; ++o) {  // dx = 0: lx = q0 = q1 = 0
            const std::int64_t j = p + off[o];
            f1 += w[o] * ((a11 + Y[n + j]) * lz[o] + (a14 - Y[4 * n + j]) * q2[o] + c4 * (U1[j] - u1c));
            f3 += w[o] * ((a31 + Y[6 * n + j]) * lz[o] + (a34 - Y[9 * n + j]) * q2[o] + c4 * (U3[j] - u3c));
        }
        #pragma GCC unroll 32
        for (int o = nxz; o < nall; ++o) {
            const std::int64_t j = p + off[o];
            f1 += w[o] * ((a10 + Y[j]) * lx[o] + (a11 + Y[n + j]) * lz[o] + (a12 - Y[2 * n + j]) * q0[o] +
                          (a13 - Y[3 * n + j]) * q1[o] + (a14 - Y[4 * n + j]) * q2[o] + c4 * (U1[j] - u1c));
            f3 += w[o] * ((a30 + Y[5 * n + j]) * lx[o] + (a31 + Y[6 * n + j]) * lz[o] + (a32 - Y[7 * n + j]) * q0[o] +
                          (a33 - Y[8 * n + j]) * q1[o] + (a34 - Y[9 * n + j]) * q2[o] + c4 * (U3[j] - u3c));
        }
        A1[p] = f1;
        A3[p] = f3;
    }
}

WAVE_MPS_CLONES void lfit_row(const Plan& pl, std::int64_t pb, std::int64_t pe, const double* U1, const double* U3,
                              const double* MI, double* Y, std::int64_t n, const double* ph, VariationalParams vp) {
    WAVE_MPS_DISPATCH(lfit_row, pl, pb, pe, U1, U3, MI, Y, n, ph, vp);
}
WAVE_MPS_CLONES void lforce_row(const Plan& pl, std::int64_t pb, std::int64_t pe, const double* U1,
                                const double* U3, const double* Y, std::int64_t n, double* A1, double* A3,
                                const double* lq, double c4) {
    WAVE_MPS_DISPATCH(lforce_row, pl, pb, pe, U1, U3, Y, n, A1, A3, lq, c4);
}

}  // namespace

void lsmps_fit_stencil(const Stencil& st, const VariationalParams& vp, const LsmpsGeometry& lg,
                       std::span<const double> u1, std::span<const double> u3, std::span<double> y) {
    const std::int64_t n1 = st.n1, n = st.n1 * st.n3;
    const Plan pl = make_plan(st);
    const int nall = pl.size();
    const double il = 1.0 / lg.l0;
    const double* __restrict U1 = u1.data();
    const double* __restrict U3 = u3.data();
    const std::int32_t* __restrict T = lg.type.data();
    const double* MINV = lg.minv.data();
    double* __restrict Y = y.data();
    // W phi(r0) (L1)
    double ph[5 * Plan::kMax];
    for (int o = 0; o < nall; ++o) {
        const double wl = pl.wl[o], dx = pl.dx[o], dz = pl.dz[o];
        const double f[5] = {wl * dx, wl * dz, wl * 0.5 * dx * dx * il, wl * dx * dz * il, wl * 0.5 * dz * dz * il};
        for (int m = 0; m < 5; ++m) ph[m * Plan::kMax + o] = f[m];
    }
    const VariationalParams v = vp;
    auto particle = [&](std::int64_t i, std::int64_t k) {
        const std::int64_t p = k * n1 + i;
        double r1[5] = {0.0, 0.0, 0.0, 0.0, 0.0}, r3[5] = {0.0, 0.0, 0.0, 0.0, 0.0};
        for (int o = 0; o < nall; ++o) {
            if (!exists(st, pl, o, i, k)) continue;
            const double du1 = U1[p + pl.off[o]] - U1[p], du3 = U3[p + pl.off[o]] - U3[p];
            for (int m = 0; m < 5; ++m) {
                const double fm = ph[m * Plan::kMax + o];
                if (fm == 0.0) continue;
                r1[m] += fm * du1, r3[m] += fm * du3;
            }
        }
        lsmps_y(v, MINV + 25 * static_cast<std::size_t>(T[p]), r1[0], r1[1], r1[2], r1[3], r1[4], r3[0], r3[1],
                r3[2], r3[3], r3[4], Y, n, p);
    };
    for_each_row(st, pl, [&](std::int64_t k, std::int64_t ib, std::int64_t ie, const Plan* rp) {
        const bool full = rp == &pl;  // the rows next to the top and bottom faces: per particle
        const std::int64_t row = k * n1;
        bool uniform = full;
        for (std::int64_t i = ib; uniform && i < ie; ++i) uniform = T[row + i] == T[row + ib];
        if (!uniform) {
            for (std::int64_t i = ib; i < ie; ++i) particle(i, k);
            return;
        }
        lfit_row(pl, row + ib, row + ie, U1, U3, MINV + 25 * static_cast<std::size_t>(T[row + ib]), Y, n, ph, v);
    });
}

void lsmps_force_stencil(const Stencil& st, const VariationalParams& vp, const LsmpsGeometry& lg,
                         std::span<const double> u1, std::span<const double> u3, std::span<const double> y,
                         std::span<double> a1, std::span<double> a3) {
    const std::int64_t n1 = st.n1, n = st.n1 * st.n3;
    const Plan pl = make_plan(st);
    const int nall = pl.size();
    const double c4 = 2.0 * vp.two_c * vp.inv_rho, il = 1.0 / lg.l0;
    const double* __restrict U1 = u1.data();
    const double* __restrict U3 = u3.data();
    const double* __restrict Y = y.data();
    double* __restrict A1 = a1.data();
    double* __restrict A3 = a3.data();
    double lq[6 * Plan::kMax];
    for (int o = 0; o < nall; ++o) {
        const double dx = pl.dx[o], dz = pl.dz[o];
        lq[o] = pl.wl[o], lq[Plan::kMax + o] = dx, lq[2 * Plan::kMax + o] = dz;
        lq[3 * Plan::kMax + o] = 0.5 * dx * dx * il, lq[4 * Plan::kMax + o] = dx * dz * il;
        lq[5 * Plan::kMax + o] = 0.5 * dz * dz * il;
    }
    for_each_row(st, pl, [&](std::int64_t k, std::int64_t ib, std::int64_t ie, const Plan* rp) {
        const bool full = rp == &pl;  // the rows next to the top and bottom faces: per particle
        const std::int64_t row = k * n1;
        if (!full) {
            for (std::int64_t i = ib; i < ie; ++i) {
                const std::int64_t p = row + i;
                double f1 = 0.0, f3 = 0.0;
                for (int o = 0; o < nall; ++o) {
                    if (!exists(st, pl, o, i, k)) continue;
                    const std::int64_t j = p + pl.off[o];
                    const double w = lq[o], lx = lq[Plan::kMax + o], lz = lq[2 * Plan::kMax + o];
                    const double q0 = lq[3 * Plan::kMax + o], q1 = lq[4 * Plan::kMax + o], q2 = lq[5 * Plan::kMax + o];
                    auto Yb = [&](int r, std::int64_t q) { return Y[r * n + q]; };
                    f1 += w * ((Yb(0, p) + Yb(0, j)) * lx + (Yb(1, p) + Yb(1, j)) * lz + (Yb(2, p) - Yb(2, j)) * q0 +
                               (Yb(3, p) - Yb(3, j)) * q1 + (Yb(4, p) - Yb(4, j)) * q2 + c4 * (U1[j] - U1[p]));
                    f3 += w * ((Yb(5, p) + Yb(5, j)) * lx + (Yb(6, p) + Yb(6, j)) * lz + (Yb(7, p) - Yb(7, j)) * q0 +
                               (Yb(8, p) - Yb(8, j)) * q1 + (Yb(9, p) - Yb(9, j)) * q2 + c4 * (U3[j] - U3[p]));
                }
                A1[p] = f1;
                A3[p] = f3;
            }
            return;
        }
        lforce_row(pl, row + ib, row + ie, U1, U3, Y, n, A1, A3, lq, c4);
    });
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
