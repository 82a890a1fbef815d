// The seed's three passes (formulation.md §2): rotation (S6-S7), strain and particle stress (S3),
// acceleration (S12 with S4/S5), each on the stencil path and the neighbour-list path. Every pass
// is one pair term of pair_terms.hpp summed over the particle's neighbours; the stencil path sums
// it in registers (stencil_plan.hpp).
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "mps/kernels.hpp"
#include "pair_terms.hpp"
#include "stencil_plan.hpp"

namespace wave::mps {

namespace {

using namespace detail;

// cos and sin from the (unnormalised) atan2 arguments, without trigonometry; see RotationView.
// linear (small_strain): their first order about the rest state, whose arguments are (c0, 0):
// sin = sarg / c0, cos - 1 = 0 (c0 = 2 for polar, n_i for bond).
inline void store_rotation(double carg, double sarg, double c0, bool linear, double& cm1, double& sn) {
    if (linear) {
        sn = sarg / c0;
        cm1 = 0.0;
        return;
    }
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

// One particle's rotation from its pair sums, for either option (the rows next to a face and the
// list path; the full polar rows call the two steps inline): polar, (b0..b3) = sum w du (x) r0
// with A^-1 (a11, a13, a33), at rest carg = 2; bond, (b0, b1) = sum wl (r0 x du, r0 . du), carg =
// n_i + b1, at rest n_i.
inline void particle_rotation(Rotation rot, bool linear, double b0, double b1, double b2, double b3, double a11,
                              double a13, double a33, double n, double& cm1, double& sn) {
    double carg, sarg, c0;
    if (rot == Rotation::polar) {
        polar_arguments(b0, b1, b2, b3, a11, a13, a33, carg, sarg);
        c0 = 2.0;
    } else {
        carg = n + b1;
        sarg = b0;
        c0 = n;
    }
    store_rotation(carg, sarg, c0, linear, cm1, sn);
}

// The full-stencil rows [pb, pe) of each pass, for a stencil of shape S (kLatticeShapes; Shape{}:
// the counts from the plan). The offsets' constants are copied to local arrays first, so that with
// S fixed they sit in registers.
template <Shape S>
[[gnu::always_inline]] inline void polar_row_t(const Plan& pl, std::int64_t pb, std::int64_t pe,
                                               const double* __restrict U1, const double* __restrict U3,
                                               const double* __restrict A11, const double* __restrict A13,
                                               const double* __restrict A33, double* __restrict cm1,
                                               double* __restrict sn, bool linear) {
    const int nall = S.fixed() ? S.nx + S.nz + S.nd : pl.size();
    std::int64_t off[Plan::kMax];
    double wdx[Plan::kMax], wdz[Plan::kMax];
    for (int o = 0; o < nall; ++o) off[o] = pl.off[o], wdx[o] = pl.w[o] * pl.dx[o], wdz[o] = pl.w[o] * pl.dz[o];
#pragma omp simd
    for (std::int64_t p = pb; p < pe; ++p) {
        const double u1c = U1[p], u3c = U3[p];
        double b0 = 0.0, b1 = 0.0, b2 = 0.0, b3 = 0.0;
        for_each_offset<S>(pl, [&](int o, auto kind, auto) __attribute__((always_inline)) {
            polar_pair(U1[p + off[o]] - u1c, U3[p + off[o]] - u3c, x_part(kind, wdx[o]), z_part(kind, wdz[o]), b0,
                       b1, b2, b3);
        });
        double carg, sarg;
        polar_arguments(b0, b1, b2, b3, A11[p], A13[p], A33[p], carg, sarg);
        store_rotation(carg, sarg, 2.0, linear, cm1[p], sn[p]);
    }
}

template <Shape S>
[[gnu::always_inline]] inline void stress_row_t(const Plan& pl, std::int64_t pb, std::int64_t pe,
                                                const double* __restrict U1, const double* __restrict U3,
                                                const double* __restrict CM, const double* __restrict SN,
                                                double* __restrict P1, double* __restrict P3, double ds, double q11,
                                                double q13, double q33) {
    const int nall = S.fixed() ? S.nx + S.nz + S.nd : pl.size();
    std::int64_t off[Plan::kMax];
    double wdx[Plan::kMax], wdz[Plan::kMax], dx[Plan::kMax], dz[Plan::kMax];
    for (int o = 0; o < nall; ++o)
        off[o] = pl.off[o], wdx[o] = pl.wl[o] * pl.dx[o], wdz[o] = pl.wl[o] * pl.dz[o], dx[o] = pl.dx[o],
        dz[o] = pl.dz[o];
#pragma omp simd
    for (std::int64_t p = pb; p < pe; ++p) {
        const double u1c = U1[p], u3c = U3[p], cc = CM[p], sc = SN[p];
        double e11 = 0.0, e33 = 0.0;
        for_each_offset<S>(pl, [&](int o, auto kind, auto) __attribute__((always_inline)) {
            const std::int64_t j = p + off[o];
            strain_pair(U1[j] - u1c, U3[j] - u3c, x_part(kind, dx[o]), z_part(kind, dz[o]), x_part(kind, wdx[o]),
                        z_part(kind, wdz[o]), cc + CM[j], sc + SN[j], e11, e33);
        });
        particle_stress(ds, q11, q13, q33, e11, e33, P1[p], P3[p]);
    }
}

template <Shape S>
[[gnu::always_inline]] inline void accel_row_t(const Plan& pl, std::int64_t pb, std::int64_t pe,
                                               const double* __restrict U1, const double* __restrict U3,
                                               const double* __restrict CM, const double* __restrict SN,
                                               const double* __restrict P1, const double* __restrict P3,
                                               double* __restrict A1, double* __restrict A3, double g, double as) {
    const int nall = S.fixed() ? S.nx + S.nz + S.nd : pl.size();
    std::int64_t off[Plan::kMax];
    double wlg[Plan::kMax], hwdx[Plan::kMax], hwdz[Plan::kMax], dx[Plan::kMax], dz[Plan::kMax];
    for (int o = 0; o < nall; ++o)
        off[o] = pl.off[o], wlg[o] = pl.wl[o] * g, hwdx[o] = 0.5 * pl.wl[o] * pl.dx[o],
        hwdz[o] = 0.5 * pl.wl[o] * pl.dz[o], dx[o] = pl.dx[o], dz[o] = pl.dz[o];
#pragma omp simd
    for (std::int64_t p = pb; p < pe; ++p) {
        const double u1c = U1[p], u3c = U3[p], cc = CM[p], sc = SN[p], p1c = P1[p], p3c = P3[p];
        double f1 = 0.0, f3 = 0.0;
        for_each_offset<S>(pl, [&](int o, auto kind, auto) __attribute__((always_inline)) {
            const std::int64_t j = p + off[o];
            force_pair(U1[j] - u1c, U3[j] - u3c, x_part(kind, dx[o]), z_part(kind, dz[o]), x_part(kind, hwdx[o]),
                       z_part(kind, hwdz[o]), wlg[o], cc + CM[j], sc + SN[j], p1c, P1[j], p3c, P3[j], f1, f3);
        });
        A1[p] = as * f1;
        A3[p] = as * f3;
    }
}

WAVE_MPS_CLONES void polar_row(const Plan& pl, std::int64_t pb, std::int64_t pe, const double* U1,
                               const double* U3, const double* A11, const double* A13, const double* A33,
                               double* cm1, double* sn, bool linear) {
    with_shape<kLatticeShapes>(pl, [&]<Shape S>() __attribute__((always_inline)) {
        polar_row_t<S>(pl, pb, pe, U1, U3, A11, A13, A33, cm1, sn, linear);
    });
}
WAVE_MPS_CLONES void stress_row(const Plan& pl, std::int64_t pb, std::int64_t pe, const double* U1,
                                const double* U3, const double* CM, const double* SN, double* P1, double* P3,
                                double ds, double q11, double q13, double q33) {
    with_shape<kLatticeShapes>(pl, [&]<Shape S>() __attribute__((always_inline)) {
        stress_row_t<S>(pl, pb, pe, U1, U3, CM, SN, P1, P3, ds, q11, q13, q33);
    });
}
WAVE_MPS_CLONES void accel_row(const Plan& pl, std::int64_t pb, std::int64_t pe, const double* U1,
                               const double* U3, const double* CM, const double* SN, const double* P1,
                               const double* P3, double* A1, double* A3, double g, double as) {
    with_shape<kLatticeShapes>(pl, [&]<Shape S>() __attribute__((always_inline)) {
        accel_row_t<S>(pl, pb, pe, U1, U3, CM, SN, P1, P3, A1, A3, g, as);
    });
}

// The three passes' stencil arithmetic on the rows `loop` visits, the fields at the particles'
// indices of the pointers given (whole arrays, or tile buffers shifted by their first row).
template <class Loop>
void rotation_pass(const Stencil& st, Rotation rot, const Geometry& g, const double* U1, const double* U3,
                   double* cm1, double* sn, const Loop& loop) {
    const std::int64_t n1 = st.n1;
    const Plan pl = make_plan(st);
    const int nall = pl.size();
    const double* __restrict A11 = g.ainv11.data();
    const double* __restrict A13 = g.ainv13.data();
    const double* __restrict A33 = g.ainv33.data();
    const double* __restrict N = g.n.data();
    const bool linear = g.kinematics == Kinematics::small_strain;
    // polar: (b0, b1, b2, b3) = sum w du (x) r0; bond: (b0, b1) = sum wl (r0 x du, r0 . du).
    double wdx[Plan::kMax], wdz[Plan::kMax];
    for (int o = 0; o < nall; ++o) {
        const double f = rot == Rotation::polar ? pl.w[o] : pl.wl[o];
        wdx[o] = f * pl.dx[o], wdz[o] = f * pl.dz[o];
    }
    auto finish = [&](std::int64_t p, double b0, double b1, double b2, double b3) {
        particle_rotation(rot, linear, b0, b1, b2, b3, A11[p], A13[p], A33[p], N[p], cm1[p], sn[p]);
    };
    loop(st, pl, [&](std::int64_t k, std::int64_t ib, std::int64_t ie, const Plan* rp) {
        const std::int64_t row = k * n1;
        // bond: the vectorised loop on the full-stencil rows only (rows next to a face: per particle).
        if (rp == nullptr || (rot != Rotation::polar && rp != &pl)) {
            for (std::int64_t i = ib; i < ie; ++i) {
                const std::int64_t p = row + i;
                double b0 = 0.0, b1 = 0.0, b2 = 0.0, b3 = 0.0;
                for (int o = 0; o < nall; ++o) {
                    if (!exists(st, pl, o, i, k)) continue;
                    const double du1 = U1[p + pl.off[o]] - U1[p], du3 = U3[p + pl.off[o]] - U3[p];
                    if (rot == Rotation::polar) polar_pair(du1, du3, wdx[o], wdz[o], b0, b1, b2, b3);
                    else bond_pair(du1, du3, wdx[o], wdz[o], b0, b1);
                }
                finish(p, b0, b1, b2, b3);
            }
            return;
        }
        if (rot == Rotation::polar) {
            polar_row(*rp, row + ib, row + ie, U1, U3, A11, A13, A33, cm1, sn, linear);
        } else {
#pragma omp simd
            for (std::int64_t p = row + ib; p < row + ie; ++p) {
                const double u1c = U1[p], u3c = U3[p];
                double b0 = 0.0, b1 = 0.0;
                for (int o = 0; o < nall; ++o)
                    bond_pair(U1[p + pl.off[o]] - u1c, U3[p + pl.off[o]] - u3c, wdx[o], wdz[o], b0, b1);
                finish(p, b0, b1, 0.0, 0.0);
            }
        }
    });
}

template <class Loop>
void stress_pass(const Stencil& st, const Coefficients& c, const double* U1, const double* U3, const double* CM,
                 const double* SN, double* P1, double* P3, const Loop& loop) {
    const std::int64_t n1 = st.n1;
    const Plan pl = make_plan(st);
    const int nall = pl.size();
    double wdx[Plan::kMax], wdz[Plan::kMax];
    for (int o = 0; o < nall; ++o) wdx[o] = pl.wl[o] * pl.dx[o], wdz[o] = pl.wl[o] * pl.dz[o];
    const double ds = c.div_scale, q11 = c.q11, q13 = c.q13, q33 = c.q33;
    loop(st, pl, [&](std::int64_t k, std::int64_t ib, std::int64_t ie, const Plan* rp) {
        const std::int64_t row = k * n1;
        if (rp == nullptr) {
            for (std::int64_t i = ib; i < ie; ++i) {
                const std::int64_t p = row + i;
                double e11 = 0.0, e33 = 0.0;
                for (int o = 0; o < nall; ++o) {
                    if (!exists(st, pl, o, i, k)) continue;
                    const std::int64_t j = p + pl.off[o];
                    strain_pair(U1[j] - U1[p], U3[j] - U3[p], pl.dx[o], pl.dz[o], wdx[o], wdz[o], CM[p] + CM[j],
                                SN[p] + SN[j], e11, e33);
                }
                particle_stress(ds, q11, q13, q33, e11, e33, P1[p], P3[p]);
            }
            return;
        }
        stress_row(*rp, row + ib, row + ie, U1, U3, CM, SN, P1, P3, ds, q11, q13, q33);
    });
}

template <class Loop>
void acceleration_pass(const Stencil& st, const Coefficients& c, const double* U1, const double* U3,
                       const double* CM, const double* SN, const double* P1, const double* P3, double* A1,
                       double* A3, const Loop& loop) {
    const std::int64_t n1 = st.n1;
    const Plan pl = make_plan(st);
    const int nall = pl.size();
    double wlg[Plan::kMax], hwdx[Plan::kMax], hwdz[Plan::kMax];
    for (int o = 0; o < nall; ++o)
        wlg[o] = pl.wl[o] * c.c55x2, hwdx[o] = 0.5 * pl.wl[o] * pl.dx[o], hwdz[o] = 0.5 * pl.wl[o] * pl.dz[o];
    const double as = c.acc_scale;
    loop(st, pl, [&](std::int64_t k, std::int64_t ib, std::int64_t ie, const Plan* rp) {
        const std::int64_t row = k * n1;
        if (rp == nullptr) {
            for (std::int64_t i = ib; i < ie; ++i) {
                const std::int64_t p = row + i;
                double f1 = 0.0, f3 = 0.0;
                for (int o = 0; o < nall; ++o) {
                    if (!exists(st, pl, o, i, k)) continue;
                    const std::int64_t j = p + pl.off[o];
                    force_pair(U1[j] - U1[p], U3[j] - U3[p], pl.dx[o], pl.dz[o], hwdx[o], hwdz[o], wlg[o],
                               CM[p] + CM[j], SN[p] + SN[j], P1[p], P1[j], P3[p], P3[j], f1, f3);
                }
                A1[p] = as * f1;
                A3[p] = as * f3;
            }
            return;
        }
        accel_row(*rp, row + ib, row + ie, U1, U3, CM, SN, P1, P3, A1, A3, c.c55x2, as);
    });
}

}  // namespace

void rotation_stencil(const Stencil& st, Rotation rot, const Geometry& g, std::span<const double> u1,
                      std::span<const double> u3, RotationView out) {
    if (rot == Rotation::none) {
#pragma omp parallel for schedule(static)
        for (std::int64_t p = 0; p < st.n1 * st.n3; ++p) out.cm1[p] = out.sn[p] = 0.0;
        return;
    }
    rotation_pass(st, rot, g, u1.data(), u3.data(), out.cm1.data(), out.sn.data(), AllRows{});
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
            if (rot == Rotation::polar) polar_pair(du1, du3, nl.w[e] * nl.dx[e], nl.w[e] * nl.dz[e], b0, b1, b2, b3);
            else bond_pair(du1, du3, nl.wl[e] * nl.dx[e], nl.wl[e] * nl.dz[e], b0, b1);
        }
        particle_rotation(rot, g.kinematics == Kinematics::small_strain, b0, b1, b2, b3, g.ainv11[p], g.ainv13[p],
                          g.ainv33[p], g.n[p], out.cm1[p], out.sn[p]);
    }
}

void stress_stencil(const Stencil& st, const Coefficients& c, std::span<const double> u1,
                    std::span<const double> u3, std::span<const double> cm1, std::span<const double> sn,
                    std::span<double> p1, std::span<double> p3) {
    stress_pass(st, c, u1.data(), u3.data(), cm1.data(), sn.data(), p1.data(), p3.data(), AllRows{});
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
            strain_pair(u1[j] - u1[p], u3[j] - u3[p], nl.dx[e], nl.dz[e], nl.wl[e] * nl.dx[e], nl.wl[e] * nl.dz[e],
                        cm1[p] + cm1[j], sn[p] + sn[j], e11, e33);
        }
        particle_stress(c.div_scale, c.q11, c.q13, c.q33, e11, e33, p1[p], p3[p]);
    }
}

void acceleration_stencil(const Stencil& st, const Coefficients& c, std::span<const double> u1,
                          std::span<const double> u3, std::span<const double> cm1,
                          std::span<const double> sn, std::span<const double> p1,
                          std::span<const double> p3, std::span<double> a1, std::span<double> a3) {
    acceleration_pass(st, c, u1.data(), u3.data(), cm1.data(), sn.data(), p1.data(), p3.data(), a1.data(), a3.data(),
                      AllRows{});
}

std::size_t seed_tile_doubles(const Stencil& st, std::int64_t rows) {
    const std::int64_t R = make_plan(st).R;
    return static_cast<std::size_t>((2 * (rows + 4 * R) + 2 * (rows + 2 * R) + 2 * rows) * st.n1);
}

UpdateSums seed_fused_stencil(const Stencil& st, Rotation rot, const Geometry& g, const Coefficients& c,
                              TileScratch& ts, std::span<const double> u1, std::span<const double> u3,
                              std::span<double> a1, std::span<double> a3, const FusedUpdate* up) {
    const std::int64_t n1 = st.n1, n3 = st.n3, R = make_plan(st).R, T = ts.rows;
    if (T < 1 || ts.thread.empty() || ts.thread.front().size() < seed_tile_doubles(st, T))
        throw std::logic_error("mps: tile buffers not reserved for this stencil and tile height");
    const std::int64_t tiles = (n3 + T - 1) / T;
    const std::int64_t rot_rows = T + 4 * R, str_rows = T + 2 * R;
    const std::int64_t D = up ? up->band : 0;
    const int threads = std::min(omp_get_max_threads(), static_cast<int>(ts.thread.size()));
    const double* U1 = u1.data();
    const double* U3 = u3.data();
    double v2 = 0.0, ua = 0.0;
#pragma omp parallel num_threads(threads) reduction(+ : v2, ua)
    {
        double* buf = ts.thread[static_cast<std::size_t>(omp_get_thread_num())].data();
        std::int64_t t0, t1, rb = 0, re = 0, sb = 0, se = 0;
        thread_block(tiles, omp_get_thread_num(), omp_get_num_threads(), t0, t1);
        for (std::int64_t t = t0; t < t1; ++t) {
            // Tile rows [k0, k1): the rotation of rows [kr0, kr1) (2R either side), the stress of
            // rows [ks0, ks1) (R either side) from it, the acceleration of the tile's rows from both,
            // all in the thread's buffer (index = particle index - the buffer's first row x n1; the
            // rows shared with the thread's previous tile slid to the front, not computed again).
            const std::int64_t k0 = t * T, k1 = std::min(n3, k0 + T);
            const std::int64_t kr0 = std::max<std::int64_t>(0, k0 - 2 * R), kr1 = std::min(n3, k1 + 2 * R);
            const std::int64_t ks0 = std::max<std::int64_t>(0, k0 - R), ks1 = std::min(n3, k1 + R);
            double* rot_buf = buf;
            double* str_buf = buf + 2 * rot_rows * n1;
            const std::int64_t rfrom = slide_window(rot_buf, 2, rot_rows, n1, rb, re, kr0, kr1);
            const std::int64_t sfrom = slide_window(str_buf, 2, str_rows, n1, sb, se, ks0, ks1);
            double* CM = rot_buf - kr0 * n1;
            double* SN = rot_buf + rot_rows * n1 - kr0 * n1;
            double* P1 = str_buf - ks0 * n1;
            double* P3 = str_buf + str_rows * n1 - ks0 * n1;
            double* ab = buf + (2 * rot_rows + 2 * str_rows) * n1;
            double* A1 = up ? ab - k0 * n1 : a1.data();
            double* A3 = up ? ab + T * n1 - k0 * n1 : a3.data();
            if (rot == Rotation::none) {
                for (std::int64_t p = rfrom * n1; p < kr1 * n1; ++p) CM[p] = SN[p] = 0.0;
            } else {
                rotation_pass(st, rot, g, U1, U3, CM, SN, RowRange{rfrom, kr1});
            }
            stress_pass(st, c, U1, U3, CM, SN, P1, P3, RowRange{sfrom, ks1});
            acceleration_pass(st, c, U1, U3, CM, SN, P1, P3, A1, A3, RowRange{k0, k1});
            if (!up) continue;
            // The band within D of a face: a into a1, a3, no update (the caller's terms come first).
            for (std::int64_t k = k0; k < k1; ++k) {
                const std::int64_t row = k * n1;
                auto copy = [&](std::int64_t i0, std::int64_t i1) {
                    for (std::int64_t p = row + i0; p < row + i1; ++p) a1[p] = A1[p], a3[p] = A3[p];
                };
                if (k < D || k >= n3 - D || n1 <= 2 * D) {
                    copy(0, n1);
                    continue;
                }
                copy(0, D), copy(n1 - D, n1);
                const std::int64_t p = row + D, m = n1 - 2 * D;
                const UpdateSums sums =
                    symplectic_euler_range(up->dt, A1 + p, A3 + p, up->v1.data() + p, up->v3.data() + p, U1 + p,
                                           U3 + p, up->un1.data() + p, up->un3.data() + p, m);
                v2 += sums.v2, ua += sums.ua;
            }
        }
    }
    return {v2, ua};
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
            const double wl = nl.wl[e];
            force_pair(u1[j] - u1[p], u3[j] - u3[p], nl.dx[e], nl.dz[e], 0.5 * wl * nl.dx[e], 0.5 * wl * nl.dz[e],
                       wl * g, cm1[p] + cm1[j], sn[p] + sn[j], p1[p], p1[j], p3[p], p3[j], f1, f3);
        }
        a1[p] = c.acc_scale * f1;
        a3[p] = c.acc_scale * f3;
    }
}

}  // namespace wave::mps
