// lsmps's two passes (L1, L2, kernels.hpp) in the manner of the seed's: the fit's ten sums and the
// force's pair terms in registers, the axis pairs skipping the basis terms their zero component
// makes zero (passed as Zero). The full-stencil columns all have the same neighbourhood type (every
// offset present), so a row segment whose types agree reads one M^-1 (broadcast); any other segment
// takes the per-particle loop.
#include <omp.h>

#include <algorithm>
#include <stdexcept>

#include "mps/kernels.hpp"
#include "pair_terms.hpp"
#include "stencil_plan.hpp"

namespace wave::mps {

namespace {

using namespace detail;

// The basis functions of a pair of kind K, phi(r0) = (dx, dz, dx^2 / 2 l0, dx dz / l0, dz^2 / 2 l0)
// (times the pair weight in the fit), given their values h[m]: an axis pair's zero ones as Zero.
template <class K, class Body>
[[gnu::always_inline]] inline void with_basis(K kind, const double (&h)[5], Body&& body) {
    const auto h3 = [&] {
        if constexpr (K::has_x && K::has_z) return h[3];
        else return Zero{};
    }();
    body(x_part(kind, h[0]), z_part(kind, h[1]), x_part(kind, h[2]), h3, z_part(kind, h[4]));
}

// ph[m * kMax + o]: W phi_m(r0_o) (L1).
template <Shape S>
[[gnu::always_inline]] inline void lfit_row_t(const Plan& pl, std::int64_t pb, std::int64_t pe,
                                              const double* __restrict U1, const double* __restrict U3,
                                              const double* __restrict MI, double* __restrict Y, std::int64_t n,
                                              const double* ph_, VariationalParams vp) {
    const int nall = S.fixed() ? S.nx + S.nz + S.nd : pl.size();
    std::int64_t off[Plan::kMax];
    double ph[Plan::kMax][5], mi[25];
    for (int o = 0; o < nall; ++o) {
        off[o] = pl.off[o];
        for (int m = 0; m < 5; ++m) ph[o][m] = ph_[m * Plan::kMax + o];
    }
    for (int m = 0; m < 25; ++m) mi[m] = MI[m];
#pragma omp simd
    for (std::int64_t p = pb; p < pe; ++p) {
        const double u1c = U1[p], u3c = U3[p];
        FitSums r;
        for_each_offset<S>(pl, [&](int o, auto kind, auto) __attribute__((always_inline)) {
            const double du1 = U1[p + off[o]] - u1c, du3 = U3[p + off[o]] - u3c;
            with_basis(kind, ph[o], [&](auto h0, auto h1, auto h2, auto h3, auto h4) __attribute__((always_inline)) {
                fit_pair(du1, du3, h0, h1, h2, h3, h4, r);
            });
        });
        lsmps_y(vp, mi, r, Y, n, p);
    }
}

// lq[m * kMax + o]: (w, dx, dz, q0, q1, q2) of offset o, q = (dx^2 / 2, dx dz, dz^2 / 2) / l0.
template <Shape S>
[[gnu::always_inline]] inline void lforce_row_t(const Plan& pl, std::int64_t pb, std::int64_t pe,
                                                const double* __restrict U1, const double* __restrict U3,
                                                const double* __restrict Y, std::int64_t n, double* __restrict A1,
                                                double* __restrict A3, const double* lq_, double c4) {
    const int nall = S.fixed() ? S.nx + S.nz + S.nd : pl.size();
    std::int64_t off[Plan::kMax];
    double w[Plan::kMax], lq[Plan::kMax][5];
    for (int o = 0; o < nall; ++o) {
        off[o] = pl.off[o], w[o] = lq_[o];
        for (int m = 0; m < 5; ++m) lq[o][m] = lq_[(m + 1) * Plan::kMax + o];
    }
#pragma omp simd
    for (std::int64_t p = pb; p < pe; ++p) {
        const double u1c = U1[p], u3c = U3[p];
        const double yk[10] = {Y[p],         Y[n + p],     Y[2 * n + p], Y[3 * n + p], Y[4 * n + p],
                               Y[5 * n + p], Y[6 * n + p], Y[7 * n + p], Y[8 * n + p], Y[9 * n + p]};
        double f1 = 0.0, f3 = 0.0;
        for_each_offset<S>(pl, [&](int o, auto kind, auto) __attribute__((always_inline)) {
            const std::int64_t j = p + off[o];
            const double yj[10] = {Y[j],         Y[n + j],     Y[2 * n + j], Y[3 * n + j], Y[4 * n + j],
                                   Y[5 * n + j], Y[6 * n + j], Y[7 * n + j], Y[8 * n + j], Y[9 * n + j]};
            with_basis(kind, lq[o], [&](auto lx, auto lz, auto q0, auto q1, auto q2) __attribute__((always_inline)) {
                lsmps_force_pair(w[o], lx, lz, q0, q1, q2, c4, U1[j] - u1c, U3[j] - u3c, yk, yj, f1, f3);
            });
        });
        A1[p] = f1;
        A3[p] = f3;
    }
}

WAVE_MPS_CLONES void lfit_row(const Plan& pl, std::int64_t pb, std::int64_t pe, const double* U1, const double* U3,
                              const double* MI, double* Y, std::int64_t n, const double* ph, VariationalParams vp) {
    with_shape<kLatticeShapes>(pl, [&]<Shape S>() __attribute__((always_inline)) {
        lfit_row_t<S>(pl, pb, pe, U1, U3, MI, Y, n, ph, vp);
    });
}
WAVE_MPS_CLONES void lforce_row(const Plan& pl, std::int64_t pb, std::int64_t pe, const double* U1,
                                const double* U3, const double* Y, std::int64_t n, double* A1, double* A3,
                                const double* lq, double c4) {
    with_shape<kLatticeShapes>(pl, [&]<Shape S>() __attribute__((always_inline)) {
        lforce_row_t<S>(pl, pb, pe, U1, U3, Y, n, A1, A3, lq, c4);
    });
}

// The kind of offset o of a full plan, as a type for `body`.
template <class Body>
[[gnu::always_inline]] inline void with_kind(const Plan& pl, int o, Body&& body) {
    if (o < pl.nx) body(AlongX{});
    else if (o < pl.nx + pl.nz) body(AlongZ{});
    else body(Diagonal{});
}

// The two passes on the rows `loop` visits; Y's ten fields at Y[b n + p] (n: the whole arrays'
// size, or a tile buffer's field stride with Y shifted by its first row).
template <class Loop>
void lsmps_fit_pass(const Stencil& st, const VariationalParams& vp, const LsmpsGeometry& lg, const double* U1,
                    const double* U3, double* Y, std::int64_t n, const Loop& loop) {
    const std::int64_t n1 = st.n1;
    const Plan pl = make_plan(st);
    const int nall = pl.size();
    const double il = 1.0 / lg.l0;
    const std::int32_t* __restrict T = lg.type.data();
    const double* MINV = lg.minv.data();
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
        FitSums r;
        for (int o = 0; o < nall; ++o) {
            if (!exists(st, pl, o, i, k)) continue;
            const double du1 = U1[p + pl.off[o]] - U1[p], du3 = U3[p + pl.off[o]] - U3[p];
            const double h[5] = {ph[o], ph[Plan::kMax + o], ph[2 * Plan::kMax + o], ph[3 * Plan::kMax + o],
                                 ph[4 * Plan::kMax + o]};
            with_kind(pl, o, [&](auto kind) {
                with_basis(kind, h, [&](auto h0, auto h1, auto h2, auto h3, auto h4) {
                    fit_pair(du1, du3, h0, h1, h2, h3, h4, r);
                });
            });
        }
        lsmps_y(v, MINV + 25 * static_cast<std::size_t>(T[p]), r, Y, n, p);
    };
    loop(st, pl, [&](std::int64_t k, std::int64_t ib, std::int64_t ie, const Plan* rp) {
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

template <class Loop>
void lsmps_force_pass(const Stencil& st, const VariationalParams& vp, const LsmpsGeometry& lg, const double* U1,
                      const double* U3, const double* Y, std::int64_t n, double* A1, double* A3, const Loop& loop) {
    const std::int64_t n1 = st.n1;
    const Plan pl = make_plan(st);
    const int nall = pl.size();
    const double c4 = 2.0 * vp.two_c * vp.inv_rho, il = 1.0 / lg.l0;
    double lq[6 * Plan::kMax];
    for (int o = 0; o < nall; ++o) {
        const double dx = pl.dx[o], dz = pl.dz[o];
        lq[o] = pl.wl[o], lq[Plan::kMax + o] = dx, lq[2 * Plan::kMax + o] = dz;
        lq[3 * Plan::kMax + o] = 0.5 * dx * dx * il, lq[4 * Plan::kMax + o] = dx * dz * il;
        lq[5 * Plan::kMax + o] = 0.5 * dz * dz * il;
    }
    loop(st, pl, [&](std::int64_t k, std::int64_t ib, std::int64_t ie, const Plan* rp) {
        const bool full = rp == &pl;  // the rows next to the top and bottom faces: per particle
        const std::int64_t row = k * n1;
        if (!full) {
            for (std::int64_t i = ib; i < ie; ++i) {
                const std::int64_t p = row + i;
                const double yk[10] = {Y[p],         Y[n + p],     Y[2 * n + p], Y[3 * n + p], Y[4 * n + p],
                                       Y[5 * n + p], Y[6 * n + p], Y[7 * n + p], Y[8 * n + p], Y[9 * n + p]};
                double f1 = 0.0, f3 = 0.0;
                for (int o = 0; o < nall; ++o) {
                    if (!exists(st, pl, o, i, k)) continue;
                    const std::int64_t j = p + pl.off[o];
                    const double yj[10] = {Y[j],         Y[n + j],     Y[2 * n + j], Y[3 * n + j], Y[4 * n + j],
                                           Y[5 * n + j], Y[6 * n + j], Y[7 * n + j], Y[8 * n + j], Y[9 * n + j]};
                    lsmps_force_pair(lq[o], lq[Plan::kMax + o], lq[2 * Plan::kMax + o], lq[3 * Plan::kMax + o],
                                     lq[4 * Plan::kMax + o], lq[5 * Plan::kMax + o], c4, U1[j] - U1[p], U3[j] - U3[p],
                                     yk, yj, f1, f3);
                }
                A1[p] = f1;
                A3[p] = f3;
            }
            return;
        }
        lforce_row(pl, row + ib, row + ie, U1, U3, Y, n, A1, A3, lq, c4);
    });
}

}  // namespace

void lsmps_fit_stencil(const Stencil& st, const VariationalParams& vp, const LsmpsGeometry& lg,
                       std::span<const double> u1, std::span<const double> u3, std::span<double> y) {
    lsmps_fit_pass(st, vp, lg, u1.data(), u3.data(), y.data(), st.n1 * st.n3, AllRows{});
}

void lsmps_force_stencil(const Stencil& st, const VariationalParams& vp, const LsmpsGeometry& lg,
                         std::span<const double> u1, std::span<const double> u3, std::span<const double> y,
                         std::span<double> a1, std::span<double> a3) {
    lsmps_force_pass(st, vp, lg, u1.data(), u3.data(), y.data(), st.n1 * st.n3, a1.data(), a3.data(), AllRows{});
}

std::size_t lsmps_tile_doubles(const Stencil& st, std::int64_t rows) {
    const std::int64_t R = make_plan(st).R;
    return static_cast<std::size_t>((10 * (rows + 2 * R) + 2 * rows) * st.n1);
}

UpdateSums lsmps_fused_stencil(const Stencil& st, const VariationalParams& vp, const LsmpsGeometry& lg,
                               TileScratch& ts, std::span<const double> u1, std::span<const double> u3,
                               std::span<double> a1, std::span<double> a3, const FusedUpdate* up,
                               std::span<double> y) {
    const std::int64_t n1 = st.n1, n3 = st.n3, n = n1 * n3, R = make_plan(st).R, T = ts.rows;
    if (T < 1 || ts.thread.empty() || ts.thread.front().size() < lsmps_tile_doubles(st, T))
        throw std::logic_error("mps: tile buffers not reserved for this stencil and tile height");
    const std::int64_t tiles = (n3 + T - 1) / T, cap = T + 2 * R, stride = cap * n1;
    const bool band_y = !y.empty();
    const std::int64_t D = up ? up->band : (band_y ? R + 1 : 0);
    const int threads = std::min(omp_get_max_threads(), static_cast<int>(ts.thread.size()));
    const double* U1 = u1.data();
    const double* U3 = u3.data();
    double v2 = 0.0, ua = 0.0;
#pragma omp parallel num_threads(threads) reduction(+ : v2, ua)
    {
        double* buf = ts.thread[static_cast<std::size_t>(omp_get_thread_num())].data();
        std::int64_t t0, t1, hb = 0, he = 0;
        thread_block(tiles, omp_get_thread_num(), omp_get_num_threads(), t0, t1);
        for (std::int64_t t = t0; t < t1; ++t) {
            // Tile rows [k0, k1): Y of rows [kb, ke) (R either side; those shared with the thread's
            // previous tile slid to the front) in the buffer, then the force of the tile's rows.
            const std::int64_t k0 = t * T, k1 = std::min(n3, k0 + T);
            const std::int64_t kb = std::max<std::int64_t>(0, k0 - R), ke = std::min(n3, k1 + R);
            const std::int64_t from = slide_window(buf, 10, cap, n1, hb, he, kb, ke);
            double* Y = buf - kb * n1;
            lsmps_fit_pass(st, vp, lg, U1, U3, Y, stride, RowRange{from, ke});
            double* ab = buf + 10 * stride;
            double* A1 = up ? ab - k0 * n1 : a1.data();
            double* A3 = up ? ab + T * n1 - k0 * n1 : a3.data();
            lsmps_force_pass(st, vp, lg, U1, U3, Y, stride, A1, A3, RowRange{k0, k1});
            for (std::int64_t k = k0; k < k1; ++k) {
                const std::int64_t row = k * n1;
                auto copy = [&](std::int64_t i0, std::int64_t i1) {
                    for (std::int64_t p = row + i0; p < row + i1; ++p) {
                        if (band_y)
                            for (int b = 0; b < 10; ++b) y[b * n + p] = Y[b * stride + p];
                        if (up) a1[p] = A1[p], a3[p] = A3[p];
                    }
                };
                if (k < D || k >= n3 - D || n1 <= 2 * D) {
                    copy(0, n1);
                    continue;
                }
                copy(0, D), copy(n1 - D, n1);
                if (up) {
                    const std::int64_t p = row + D, m = n1 - 2 * D;
                    const UpdateSums sums =
                        symplectic_euler_range(up->dt, A1 + p, A3 + p, up->v1.data() + p, up->v3.data() + p, U1 + p,
                                               U3 + p, up->un1.data() + p, up->un3.data() + p, m);
                    v2 += sums.v2, ua += sums.ua;
                }
            }
        }
    }
    return {v2, ua};
}

// phi(r0) = (dx, dz, dx^2 / 2 l0, dx dz / l0, dz^2 / 2 l0) of list entry e (L2).
namespace {
inline void basis(const NeighbourList& nl, std::int64_t e, double il, double (&phi)[5]) {
    const double dx = nl.dx[e], dz = nl.dz[e];
    phi[0] = dx, phi[1] = dz, phi[2] = 0.5 * dx * dx * il, phi[3] = dx * dz * il, phi[4] = 0.5 * dz * dz * il;
}
}  // namespace

void lsmps_fit_list(const NeighbourList& nl, const VariationalParams& vp, const LsmpsGeometry& lg,
                    std::span<const double> u1, std::span<const double> u3, std::span<double> y) {
    const auto n = static_cast<std::int64_t>(nl.start.size()) - 1;
    const double il = 1.0 / lg.l0;
#pragma omp parallel for schedule(static)
    for (std::int64_t p = 0; p < n; ++p) {
        FitSums r;
        for (std::int64_t e = nl.start[p]; e < nl.start[p + 1]; ++e) {
            const std::int32_t j = nl.index[e];
            const double wl = nl.wl[e], dx = nl.dx[e], dz = nl.dz[e];  // W phi(r0), as the stencil's
            fit_pair(u1[j] - u1[p], u3[j] - u3[p], wl * dx, wl * dz, wl * 0.5 * dx * dx * il, wl * dx * dz * il,
                     wl * 0.5 * dz * dz * il, r);
        }
        lsmps_y(vp, lg.minv.data() + 25 * static_cast<std::size_t>(lg.type[p]), r, y.data(), n, p);
    }
}

void lsmps_force_list(const NeighbourList& nl, const VariationalParams& vp, const LsmpsGeometry& lg,
                      std::span<const double> u1, std::span<const double> u3, std::span<const double> y,
                      std::span<double> a1, std::span<double> a3) {
    const auto n = static_cast<std::int64_t>(nl.start.size()) - 1;
    const double c4 = 2.0 * vp.two_c * vp.inv_rho, il = 1.0 / lg.l0;
    auto ys = [&](std::int64_t q, double (&v)[10]) {
        for (int b = 0; b < 10; ++b) v[b] = y[b * n + q];
    };
#pragma omp parallel for schedule(static)
    for (std::int64_t p = 0; p < n; ++p) {
        double yk[10], yj[10];
        ys(p, yk);
        double f1 = 0.0, f3 = 0.0;
        for (std::int64_t e = nl.start[p]; e < nl.start[p + 1]; ++e) {
            const std::int32_t j = nl.index[e];
            ys(j, yj);
            double phi[5];
            basis(nl, e, il, phi);
            lsmps_force_pair(nl.wl[e], phi[0], phi[1], phi[2], phi[3], phi[4], c4, u1[j] - u1[p], u3[j] - u3[p], yk, yj,
                             f1, f3);
        }
        a1[p] = f1;
        a3[p] = f3;
    }
}

}  // namespace wave::mps
