// The variational variants' two passes, corrected and drp (V1-V5, kernels.hpp): the least-squares
// gradient and Y (pass 1), the force (pass 2), in the manner of the seed's: each particle's pairs
// summed in registers, one vectorised loop per row over the full-stencil columns, the edges with
// each offset checked for existence. A banded offset carries W_o cls_i: its terms are multiplied by
// the class of the particle (and, in the force, of its neighbour) exactly as (V1, V5) are written.
#include <omp.h>

#include <algorithm>
#include <stdexcept>

#include "mps/kernels.hpp"
#include "pair_terms.hpp"
#include "stencil_plan.hpp"

namespace wave::mps {

namespace {

using namespace detail;

// A pair's class factor: cls of the particle for a banded pair, One for an ordinary one.
template <class C>
[[gnu::always_inline]] inline auto class_factor(C, double cls) {
    if constexpr (C::banded) return cls;
    else return One{};
}

// The full-stencil rows [pb, pe) for a stencil of shape S (kVariationalShapes; Shape{}: the counts
// from the plan).
template <Shape S>
[[gnu::always_inline]] inline void vgrad_row_t(const Plan& pl, std::int64_t pb, std::int64_t pe,
                                               const double* __restrict U1, const double* __restrict U3,
                                               const double* __restrict CL, const double* __restrict B11,
                                               const double* __restrict B13, const double* __restrict B33,
                                               double* __restrict Y11, double* __restrict Y13,
                                               double* __restrict Y31, double* __restrict Y33, const double* wdx_,
                                               const double* wdz_, VariationalParams vp) {
    const int nall = S.fixed() ? S.nx + S.nz + S.nd : pl.size();
    const bool banded = any_banded<S>(pl);
    std::int64_t off[Plan::kMax];
    double wdx[Plan::kMax], wdz[Plan::kMax];
    for (int o = 0; o < nall; ++o) off[o] = pl.off[o], wdx[o] = wdx_[o], wdz[o] = wdz_[o];
#pragma omp simd
    for (std::int64_t p = pb; p < pe; ++p) {
        const double u1c = U1[p], u3c = U3[p];
        const double sc = banded ? CL[p] : 1.0;
        double m11 = 0.0, m13 = 0.0, m31 = 0.0, m33 = 0.0;
        for_each_offset<S>(pl, [&](int o, auto kind, auto cls) __attribute__((always_inline)) {
            gradient_pair(class_factor(cls, sc), U1[p + off[o]] - u1c, U3[p + off[o]] - u3c, x_part(kind, wdx[o]),
                          z_part(kind, wdz[o]), m11, m13, m31, m33);
        });
        variational_y(vp, m11, m13, m31, m33, B11[p], B13[p], B33[p], Y11[p], Y13[p], Y31[p], Y33[p]);
    }
}

template <Shape S>
[[gnu::always_inline]] inline void vforce_row_t(const Plan& pl, std::int64_t pb, std::int64_t pe,
                                                const double* __restrict U1, const double* __restrict U3,
                                                const double* __restrict CL, const double* __restrict Y11,
                                                const double* __restrict Y13, const double* __restrict Y31,
                                                const double* __restrict Y33, double* __restrict A1,
                                                double* __restrict A3, const double* wdx_, const double* wdz_,
                                                const double* wc1_, const double* wc3_) {
    const int nall = S.fixed() ? S.nx + S.nz + S.nd : pl.size();
    const bool banded = any_banded<S>(pl);
    std::int64_t off[Plan::kMax];
    double wdx[Plan::kMax], wdz[Plan::kMax], wc1[Plan::kMax], wc3[Plan::kMax];
    for (int o = 0; o < nall; ++o)
        off[o] = pl.off[o], wdx[o] = wdx_[o], wdz[o] = wdz_[o], wc1[o] = wc1_[o], wc3[o] = wc3_[o];
#pragma omp simd
    for (std::int64_t p = pb; p < pe; ++p) {
        const double u1c = U1[p], u3c = U3[p];
        const double a11 = Y11[p], a13 = Y13[p], a31 = Y31[p], a33 = Y33[p];
        const double sk = banded ? CL[p] : 1.0;
        double f1 = 0.0, f3 = 0.0;
        for_each_offset<S>(pl, [&](int o, auto kind, auto cls) __attribute__((always_inline)) {
            const std::int64_t j = p + off[o];
            variational_force_pair(class_factor(cls, sk), class_factor(cls, CL[j]), U1[j] - u1c, U3[j] - u3c,
                                   x_part(kind, wdx[o]), z_part(kind, wdz[o]), wc1[o], wc3[o], a11, a13, a31, a33, Y11[j],
                                   Y13[j], Y31[j], Y33[j], f1, f3);
        });
        A1[p] = f1;
        A3[p] = f3;
    }
}

WAVE_MPS_CLONES void vgrad_row(const Plan& pl, std::int64_t pb, std::int64_t pe, const double* U1, const double* U3,
                               const double* CL, const double* B11, const double* B13, const double* B33,
                               double* Y11, double* Y13, double* Y31, double* Y33, const double* wdx,
                               const double* wdz, VariationalParams vp) {
    with_shape<kVariationalShapes>(pl, [&]<Shape S>() __attribute__((always_inline)) {
        vgrad_row_t<S>(pl, pb, pe, U1, U3, CL, B11, B13, B33, Y11, Y13, Y31, Y33, wdx, wdz, vp);
    });
}
WAVE_MPS_CLONES void vforce_row(const Plan& pl, std::int64_t pb, std::int64_t pe, const double* U1,
                                const double* U3, const double* CL, const double* Y11, const double* Y13,
                                const double* Y31, const double* Y33, double* A1, double* A3, const double* wdx,
                                const double* wdz, const double* wc1, const double* wc3) {
    with_shape<kVariationalShapes>(pl, [&]<Shape S>() __attribute__((always_inline)) {
        vforce_row_t<S>(pl, pb, pe, U1, U3, CL, Y11, Y13, Y31, Y33, A1, A3, wdx, wdz, wc1, wc3);
    });
}

// The gradient pass (V1, V2, V5) on the columns [ib, ie) of row k (row_parts' body): Y at the
// particles' indices into Y11..Y33, which point at whole arrays or at a tile buffer shifted by its
// first row (the fused pass). The full-stencil columns of the inner rows by vgrad_row (vectorised,
// multi-versioned); the rows next to the top and bottom faces and the side columns per particle,
// every offset checked.
struct GradientRows {
    const Stencil& st;
    const Plan& pl;
    VariationalParams v;
    const double *U1, *U3, *CL, *B11, *B13, *B33;
    double *Y11 = nullptr, *Y13 = nullptr, *Y31 = nullptr, *Y33 = nullptr;
    double wdx[Plan::kMax], wdz[Plan::kMax];

    GradientRows(const Stencil& s, const Plan& p, const VariationalParams& vp, const VariationalGeometry& g,
                 std::span<const double> u1, std::span<const double> u3)
        : st(s), pl(p), v(vp), U1(u1.data()), U3(u3.data()), CL(g.cls.data()), B11(g.binv11.data()),
          B13(g.binv13.data()), B33(g.binv33.data()) {
        for (int o = 0; o < pl.size(); ++o) wdx[o] = pl.wl[o] * pl.dx[o], wdz[o] = pl.wl[o] * pl.dz[o];
    }
    void operator()(std::int64_t k, std::int64_t ib, std::int64_t ie, const Plan* rp) const {
        const bool full = rp == &pl;  // the rows next to the top and bottom faces: per particle
        const std::int64_t row = k * st.n1;
        if (!full) {
            const int nall = pl.size();
            for (std::int64_t i = ib; i < ie; ++i) {
                const std::int64_t p = row + i;
                double m11 = 0.0, m13 = 0.0, m31 = 0.0, m33 = 0.0;
                for (int o = 0; o < nall; ++o) {
                    if (!exists(st, pl, o, i, k)) continue;
                    const std::int64_t j = p + pl.off[o];
                    const double du1 = U1[j] - U1[p], du3 = U3[j] - U3[p];
                    if (pl.banded[o]) gradient_pair(CL[p], du1, du3, wdx[o], wdz[o], m11, m13, m31, m33);
                    else gradient_pair(One{}, du1, du3, wdx[o], wdz[o], m11, m13, m31, m33);
                }
                variational_y(v, m11, m13, m31, m33, B11[p], B13[p], B33[p], Y11[p], Y13[p], Y31[p], Y33[p]);
            }
            return;
        }
        vgrad_row(pl, row + ib, row + ie, U1, U3, CL, B11, B13, B33, Y11, Y13, Y31, Y33, wdx, wdz, v);
    }
};

// The force pass (V5) on the columns [ib, ie) of row k, reading Y at the particles' indices from
// Y11..Y33 and writing a at them into A1, A3 (whole arrays or tile buffers, as GradientRows).
struct ForceRows {
    const Stencil& st;
    const Plan& pl;
    const double *U1, *U3, *CL;
    const double *Y11 = nullptr, *Y13 = nullptr, *Y31 = nullptr, *Y33 = nullptr;
    double *A1 = nullptr, *A3 = nullptr;
    double wdx[Plan::kMax], wdz[Plan::kMax], wc1[Plan::kMax], wc3[Plan::kMax];

    ForceRows(const Stencil& s, const Plan& p, const VariationalParams& vp, const VariationalGeometry& g,
              std::span<const double> u1, std::span<const double> u3)
        : st(s), pl(p), U1(u1.data()), U3(u3.data()), CL(g.cls.data()) {
        const StabilisationRates c(vp);  // 2c / rho of each pair's axis
        for (int o = 0; o < pl.size(); ++o)
            wdx[o] = pl.wl[o] * pl.dx[o], wdz[o] = pl.wl[o] * pl.dz[o], wc1[o] = pl.wl[o] * c.c1(pl.dz[o]),
            wc3[o] = pl.wl[o] * c.c3(pl.dz[o]);
    }
    void operator()(std::int64_t k, std::int64_t ib, std::int64_t ie, const Plan* rp) const {
        const bool full = rp == &pl;  // the rows next to the top and bottom faces: per particle
        const std::int64_t row = k * st.n1;
        if (!full) {
            const int nall = pl.size();
            for (std::int64_t i = ib; i < ie; ++i) {
                const std::int64_t p = row + i;
                double f1 = 0.0, f3 = 0.0;
                for (int o = 0; o < nall; ++o) {
                    if (!exists(st, pl, o, i, k)) continue;
                    const std::int64_t j = p + pl.off[o];
                    const double du1 = U1[j] - U1[p], du3 = U3[j] - U3[p];
                    if (pl.banded[o])
                        variational_force_pair(CL[p], CL[j], du1, du3, wdx[o], wdz[o], wc1[o], wc3[o], Y11[p], Y13[p], Y31[p],
                                               Y33[p], Y11[j], Y13[j], Y31[j], Y33[j], f1, f3);
                    else
                        variational_force_pair(One{}, One{}, du1, du3, wdx[o], wdz[o], wc1[o], wc3[o], Y11[p], Y13[p], Y31[p],
                                               Y33[p], Y11[j], Y13[j], Y31[j], Y33[j], f1, f3);
                }
                A1[p] = f1;
                A3[p] = f3;
            }
            return;
        }
        vforce_row(pl, row + ib, row + ie, U1, U3, CL, Y11, Y13, Y31, Y33, A1, A3, wdx, wdz, wc1, wc3);
    }
};

}  // namespace

void variational_gradient_stencil(const Stencil& st, const VariationalParams& vp, const VariationalGeometry& g,
                                  std::span<const double> u1, std::span<const double> u3,
                                  std::span<double> y11, std::span<double> y13, std::span<double> y31,
                                  std::span<double> y33) {
    const Plan pl = make_plan(st);
    GradientRows gr(st, pl, vp, g, u1, u3);
    gr.Y11 = y11.data(), gr.Y13 = y13.data(), gr.Y31 = y31.data(), gr.Y33 = y33.data();
    for_each_row(st, pl, gr);
}

void variational_force_stencil(const Stencil& st, const VariationalParams& vp, const VariationalGeometry& g,
                               std::span<const double> u1, std::span<const double> u3,
                               std::span<const double> y11, std::span<const double> y13,
                               std::span<const double> y31, std::span<const double> y33,
                               std::span<double> a1, std::span<double> a3) {
    const Plan pl = make_plan(st);
    ForceRows fr(st, pl, vp, g, u1, u3);
    fr.Y11 = y11.data(), fr.Y13 = y13.data(), fr.Y31 = y31.data(), fr.Y33 = y33.data();
    fr.A1 = a1.data(), fr.A3 = a3.data();
    for_each_row(st, pl, fr);
}

std::size_t variational_tile_doubles(const Stencil& st, std::int64_t rows) {
    const std::int64_t R = make_plan(st).R;
    // Y over T + 2R rows, a over T, and the composite stencil's ring of 5 row differences of u1, u3.
    return static_cast<std::size_t>((4 * (rows + 2 * R) + 2 * rows + 10) * st.n1);
}

UpdateSums variational_fused_stencil(const Stencil& st, const VariationalParams& vp, const VariationalGeometry& g,
                                     TileScratch& ts, std::span<const double> u1, std::span<const double> u3,
                                     std::span<double> a1, std::span<double> a3, const FusedUpdate* up,
                                     std::span<double> y11, std::span<double> y13, std::span<double> y31,
                                     std::span<double> y33, const CompositeStencil* composite) {
    const Plan pl = make_plan(st);
    const std::int64_t n1 = st.n1, n3 = st.n3, R = pl.R, T = ts.rows;
    if (T < 1 || ts.thread.empty() || ts.thread.front().size() < variational_tile_doubles(st, T))
        throw std::logic_error("mps: tile buffers not reserved for this stencil and tile height");
    const GradientRows gr0(st, pl, vp, g, u1, u3);
    const ForceRows fr0(st, pl, vp, g, u1, u3);
    const std::int64_t tiles = (n3 + T - 1) / T;
    const std::int64_t halo_rows = T + 2 * R;
    const bool band_y = !y11.empty();
    const std::int64_t D = up ? up->band : (band_y ? R + 1 : 0);
    // The composite stencil's rows and columns [C, n - C) (C = its reach, 2R), and Y's [CY, n - CY);
    // without it (or on a lattice too small for it) C = CY = n: the passes everywhere.
    const bool use_composite = composite && n1 > 2 * (composite->reach + R) && n3 > 2 * (composite->reach + R);
    if (use_composite && composite->reach < std::max<std::int64_t>(D, 2 * R))
        throw std::logic_error("mps: the composite stencil's band is narrower than the passes need");
    const std::int64_t C = use_composite ? composite->reach : std::max(n1, n3), CY = use_composite ? C + R : C;
    const int threads = std::min(omp_get_max_threads(), static_cast<int>(ts.thread.size()));
    double v2 = 0.0, ua = 0.0;
#pragma omp parallel num_threads(threads) reduction(+ : v2, ua)
    {
        double* buf = ts.thread[static_cast<std::size_t>(omp_get_thread_num())].data();
        GradientRows gr = gr0;
        ForceRows fr = fr0;
        std::int64_t t0, t1, hb = 0, he = 0;
        thread_block(tiles, omp_get_thread_num(), omp_get_num_threads(), t0, t1);
        // A separable composite stencil's row differences: row j's D of u1 in slot j mod 5 of the
        // ring, of u3 in the second ring; d_next the next row to compute (the thread's rows come in
        // order: each row's D once, but for the first 4 of the thread's block).
        double* ring = buf + (4 * halo_rows + 2 * T) * n1;
        const bool separable = use_composite && composite->separable;
        std::int64_t d_next = -1;
        auto slot = [&](int comp, std::int64_t j) { return ring + (5 * comp + j % 5) * n1 - j * n1; };
        auto composite_rows = [&](std::int64_t k) {
            if (d_next < k - 2 || d_next > k + 3) d_next = k - 2;
            for (; d_next <= k + 2; ++d_next)
                composite_drow(*composite, d_next * n1 + C, d_next * n1 + n1 - C, u1.data(), u3.data(),
                               slot(0, d_next), slot(1, d_next));
            CompositeRows d;
            const std::int64_t rows[4] = {k - 2, k - 1, k + 1, k + 2};
            // Indexed by the particles of row k (the sweep's p): row j's D at p + (j - k) n1.
            for (int q = 0; q < 4; ++q) {
                const std::int64_t shift = (rows[q] - k) * n1;
                d.d1[q] = slot(0, rows[q]) + shift, d.d3[q] = slot(1, rows[q]) + shift;
            }
            return d;
        };
        for (std::int64_t t = t0; t < t1; ++t) {
            // Tile rows [k0, k1): Y of rows [kb, ke) (the tile and R rows either side; those shared
            // with the thread's previous tile slid to the front) in the thread's buffer, the force of
            // the tile's rows from it, while both are in cache.
            const std::int64_t k0 = t * T, k1 = std::min(n3, k0 + T);
            const std::int64_t kb = std::max<std::int64_t>(0, k0 - R), ke = std::min(n3, k1 + R);
            const std::int64_t shift = kb * n1;  // buffer index = particle index - shift
            double* yb = buf;
            const std::int64_t from = slide_window(yb, 4, halo_rows, n1, hb, he, kb, ke);
            gr.Y11 = yb - shift, gr.Y13 = yb + halo_rows * n1 - shift;
            gr.Y31 = yb + 2 * halo_rows * n1 - shift, gr.Y33 = yb + 3 * halo_rows * n1 - shift;
            // With the composite stencil, Y only where the passes' force reads it: within C + R of a face.
            for (std::int64_t k = from; k < ke; ++k) {
                if (k < CY || k >= n3 - CY) {
                    row_parts(st, pl, k, gr);
                } else {
                    row_cols(st, pl, k, 0, CY, gr);
                    row_cols(st, pl, k, n1 - CY, n1, gr);
                }
            }
            fr.Y11 = gr.Y11, fr.Y13 = gr.Y13, fr.Y31 = gr.Y31, fr.Y33 = gr.Y33;
            const std::int64_t ashift = k0 * n1;
            double* ab = buf + 4 * halo_rows * n1;
            fr.A1 = up ? ab - ashift : a1.data();
            fr.A3 = up ? ab + T * n1 - ashift : a3.data();
            for (std::int64_t k = k0; k < k1; ++k) {
                if (k < C || k >= n3 - C) {
                    row_parts(st, pl, k, fr);
                } else {
                    row_cols(st, pl, k, 0, C, fr);
                    CompositeRows d;
                    if (separable) d = composite_rows(k);
                    const UpdateSums s = composite_row(*composite, n1, k * n1 + C, k * n1 + n1 - C, u1.data(),
                                                       u3.data(), fr.A1, fr.A3, up, separable ? &d : nullptr);
                    v2 += s.v2, ua += s.ua;
                    row_cols(st, pl, k, n1 - C, n1, fr);
                }
            }
            // The band within D of a face: its Y (for the face-volume pass) and, with an update,
            // its a into a1, a3 and no update here (the caller's corrections come first).
            for (std::int64_t k = k0; k < k1; ++k) {
                const std::int64_t row = k * n1;
                const bool band_row = k < D || k >= n3 - D || n1 <= 2 * D;
                auto copy = [&](std::int64_t i0, std::int64_t i1) {
                    for (std::int64_t p = row + i0; p < row + i1; ++p) {
                        if (band_y) y11[p] = gr.Y11[p], y13[p] = gr.Y13[p], y31[p] = gr.Y31[p], y33[p] = gr.Y33[p];
                        if (up) a1[p] = fr.A1[p], a3[p] = fr.A3[p];
                    }
                };
                if (band_row) {
                    copy(0, n1);
                    continue;
                }
                copy(0, D), copy(n1 - D, n1);
                // The columns [D, n1 - D), but on the composite stencil's rows only those the passes
                // computed: composite_row updated [C, n1 - C) itself.
                auto update = [&](std::int64_t i0, std::int64_t i1) {
                    const std::int64_t p = row + i0;
                    const UpdateSums s = symplectic_euler_range(up->dt, fr.A1 + p, fr.A3 + p, up->v1.data() + p,
                                                                up->v3.data() + p, u1.data() + p, u3.data() + p,
                                                                up->un1.data() + p, up->un3.data() + p, i1 - i0);
                    v2 += s.v2, ua += s.ua;
                };
                if (up) {
                    if (k >= C && k < n3 - C) update(D, C), update(n1 - C, n1 - D);
                    else update(D, n1 - D);
                }
            }
        }
    }
    return {v2, ua};
}

void variational_gradient_list(const NeighbourList& nl, const VariationalParams& vp, const VariationalGeometry& g,
                               std::span<const double> u1, std::span<const double> u3, std::span<double> y11,
                               std::span<double> y13, std::span<double> y31, std::span<double> y33) {
    const auto n = static_cast<std::int64_t>(nl.start.size()) - 1;
    const bool any_banded = !nl.banded.empty();
#pragma omp parallel for schedule(static)
    for (std::int64_t p = 0; p < n; ++p) {
        double m11 = 0.0, m13 = 0.0, m31 = 0.0, m33 = 0.0;
        for (std::int64_t e = nl.start[p]; e < nl.start[p + 1]; ++e) {
            const std::int32_t j = nl.index[e];
            const double du1 = u1[j] - u1[p], du3 = u3[j] - u3[p];
            const double wx = nl.wl[e] * nl.dx[e], wz = nl.wl[e] * nl.dz[e];
            if (any_banded && nl.banded[e]) gradient_pair(g.cls[p], du1, du3, wx, wz, m11, m13, m31, m33);
            else gradient_pair(One{}, du1, du3, wx, wz, m11, m13, m31, m33);
        }
        variational_y(vp, m11, m13, m31, m33, g.binv11[p], g.binv13[p], g.binv33[p], y11[p], y13[p], y31[p], y33[p]);
    }
}

void variational_force_list(const NeighbourList& nl, const VariationalParams& vp, const VariationalGeometry& g,
                            std::span<const double> u1, std::span<const double> u3, std::span<const double> y11,
                            std::span<const double> y13, std::span<const double> y31, std::span<const double> y33,
                            std::span<double> a1, std::span<double> a3) {
    const auto n = static_cast<std::int64_t>(nl.start.size()) - 1;
    const bool any_banded = !nl.banded.empty();
    const StabilisationRates c(vp);  // 2c / rho of each pair's axis
#pragma omp parallel for schedule(static)
    for (std::int64_t p = 0; p < n; ++p) {
        double f1 = 0.0, f3 = 0.0;
        for (std::int64_t e = nl.start[p]; e < nl.start[p + 1]; ++e) {
            const std::int32_t j = nl.index[e];
            const double du1 = u1[j] - u1[p], du3 = u3[j] - u3[p];
            const double wx = nl.wl[e] * nl.dx[e], wz = nl.wl[e] * nl.dz[e];
            const double wc1 = nl.wl[e] * c.c1(nl.dz[e]), wc3 = nl.wl[e] * c.c3(nl.dz[e]);
            if (any_banded && nl.banded[e])
                variational_force_pair(g.cls[p], g.cls[j], du1, du3, wx, wz, wc1, wc3, y11[p], y13[p], y31[p], y33[p],
                                       y11[j], y13[j], y31[j], y33[j], f1, f3);
            else
                variational_force_pair(One{}, One{}, du1, du3, wx, wz, wc1, wc3, y11[p], y13[p], y31[p], y33[p],
                                       y11[j], y13[j], y31[j], y33[j], f1, f3);
        }
        a1[p] = f1;
        a3[p] = f3;
    }
}

}  // namespace wave::mps
