// The cell-batched stiffness kernel (cell_kernel.hpp): one template body per degree, inlined into
// a plain function per degree that carries the target_clones attribute (GCC clones plain
// functions reliably; the threads are started outside the clones, so every thread runs the
// clone the CPU picked).
#include "cell_kernel.hpp"

#include <omp.h>

#include <algorithm>

// Compiled for three instruction sets and picked at run time by the CPU (GCC function
// multi-versioning, as mps/src/stencil_plan.hpp's WAVE_MPS_CLONES): portable x86-64 baseline
// (SSE2), AVX2 + FMA, AVX-512. FMA contraction moves the last bits between CPUs, far below the
// regression tier. An attribute, not code: a macro only because it exists on GCC/x86-64 alone.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define WAVE_FEM_CLONES __attribute__((target_clones("default", "arch=x86-64-v3", "arch=x86-64-v4")))
#else
#define WAVE_FEM_CLONES
#endif

namespace wave::fem::kernel {

namespace {

constexpr int W = kLanes;

// The 1-D derivative matrix in its even-odd form. The Gauss-Lobatto nodes are symmetric about
// 1/2, so D[n-1-a][n-1-k] = -D[a][k] (and so for D^T). With m = n / 2 pairs (k, k' = n-1-k), e_k
// = v_k + v_k', o_k = v_k - v_k' and, for odd n, the centre c:
//   y_a = P_a + Q_a,  y_a' = Q_a - P_a  (a < m),  y_c = sum_k D[c][k] o_k,
//   P_a = sum_{k<m} Dp[a][k] e_k + D[a][c] v_c,  Q_a = sum_{k<m} Dm[a][k] o_k,
//   Dp = (D[a][k] + D[a][k']) / 2,  Dm = (D[a][k] - D[a][k']) / 2:
// n^2 / 2 + n multiplies where the plain sum has n^2 (p = 4: 12 fused multiply-adds and 8 adds
// instead of 25). The halves are exact; the sums round differently from the plain ones (1e-16).
template <int n>
struct EvenOdd {
    static constexpr int m = n / 2, c = n / 2;
    static constexpr bool odd = n % 2 == 1;
    double dp[m > 0 ? m : 1][m > 0 ? m : 1], dm[m > 0 ? m : 1][m > 0 ? m : 1], dcol[m > 0 ? m : 1],
        drow[m > 0 ? m : 1];
    // From D (transposed: from D^T, i.e. t[a][k] = d[k][a]).
    template <bool Transposed>
    void build(const double (&d)[n][n]) {
        auto at = [&](int a, int k) { return Transposed ? d[k][a] : d[a][k]; };
        for (int a = 0; a < m; ++a) {
            for (int k = 0; k < m; ++k) {
                dp[a][k] = 0.5 * (at(a, k) + at(a, n - 1 - k));
                dm[a][k] = 0.5 * (at(a, k) - at(a, n - 1 - k));
            }
            if constexpr (odd) dcol[a] = at(a, c), drow[a] = at(c, a);
        }
    }
    // y[a][l] = sum_k D[a][k] v(k)[l] for the n values v(k) = v[k * stride] (W lanes each).
    template <class In, class Out>
    [[gnu::always_inline]] void apply(In&& v, Out&& y) const {
        double e[m > 0 ? m : 1][W], o[m > 0 ? m : 1][W];
#pragma GCC unroll 8
        for (int k = 0; k < m; ++k)
#pragma omp simd
            for (int l = 0; l < W; ++l) {
                const double x = v(k, l), xr = v(n - 1 - k, l);
                e[k][l] = x + xr, o[k][l] = x - xr;
            }
#pragma GCC unroll 8
        for (int a = 0; a < m; ++a) {
#pragma omp simd
            for (int l = 0; l < W; ++l) {
                double P = 0.0, Q = 0.0;
                if constexpr (odd) P = dcol[a] * v(c, l);
#pragma GCC unroll 8
                for (int k = 0; k < m; ++k) P += dp[a][k] * e[k][l], Q += dm[a][k] * o[k][l];
                y(a, l) = P + Q;
                y(n - 1 - a, l) = Q - P;
            }
        }
        if constexpr (odd) {
#pragma omp simd
            for (int l = 0; l < W; ++l) {
                double Y = 0.0;
#pragma GCC unroll 8
                for (int k = 0; k < m; ++k) Y += drow[k] * o[k][l];
                y(c, l) = Y;
            }
        }
    }
};

// K u on one batch of kLanes cells of degree p: gather, d/dxi and d/deta by the 1-D derivative
// matrix (sum factorisation, its even-odd form; the points are the nodes), sigma = C eps times
// w_q |J|, the transposed derivatives, scatter-add lane by lane (cells of a batch may share nodes).
template <int p>
[[gnu::always_inline]] inline void stiffness_batch(const CellBatches& cb, const Orthotropic& c,
                                                   std::size_t batch, const double* __restrict src,
                                                   double* __restrict dst) {
    constexpr int n = p + 1, N = n * n;
    double d[n][n], wq[n];
    for (int a = 0; a < n; ++a) {
        wq[a] = cb.weight[a];
        for (int k = 0; k < n; ++k) d[a][k] = cb.derivative[a * n + k];
    }
    EvenOdd<n> fwd, bwd;
    fwd.template build<false>(d);
    bwd.template build<true>(d);
    const std::uint32_t* __restrict idx = cb.index.data() + batch * (2 * N * W);
    const double* __restrict rx = cb.inv_hx.data() + batch * W;
    const double* __restrict rz = cb.inv_hz.data() + batch * W;
    const double* __restrict jw = cb.jxw.data() + batch * W;

    alignas(64) double u[2][N][W];
    alignas(64) double gx[2][N][W];
    alignas(64) double gz[2][N][W];
    for (int comp = 0; comp < 2; ++comp)
        for (int i = 0; i < N; ++i) {
            const std::uint32_t* ix = idx + (comp * N + i) * W;
#pragma omp simd
            for (int l = 0; l < W; ++l) u[comp][i][l] = src[ix[l]];
        }

    // Reference derivatives at every point (b, a) = node b n + a: along x1 a row b at a time, along
    // x3 a column a at a time (each the even-odd apply over the n nodes of the line).
    for (int comp = 0; comp < 2; ++comp)
        for (int b = 0; b < n; ++b) {
            fwd.apply([&](int k, int l) { return u[comp][b * n + k][l]; },
                      [&](int a, int l) -> double& { return gx[comp][b * n + a][l]; });
            fwd.apply([&](int k, int l) { return u[comp][k * n + b][l]; },
                      [&](int a, int l) -> double& { return gz[comp][a * n + b][l]; });
        }

    // Strain, stress (formulation.md §1), times w_q |J|, times the test functions' metric terms.
    for (int b = 0; b < n; ++b)
        for (int a = 0; a < n; ++a) {
            const int q = b * n + a;
            const double w = wq[a] * wq[b];
#pragma omp simd
            for (int l = 0; l < W; ++l) {
                const double e11 = gx[0][q][l] * rx[l];
                const double e33 = gz[1][q][l] * rz[l];
                const double g13 = gz[0][q][l] * rz[l] + gx[1][q][l] * rx[l];
                const double jxw = w * jw[l];
                const double s11 = jxw * (c.c11 * e11 + c.c13 * e33);
                const double s33 = jxw * (c.c13 * e11 + c.c33 * e33);
                const double s13 = jxw * (c.c55 * g13);
                gx[0][q][l] = s11 * rx[l];
                gz[0][q][l] = s13 * rz[l];
                gx[1][q][l] = s13 * rx[l];
                gz[1][q][l] = s33 * rz[l];
            }
        }

    // The transposed derivatives: r(i, j) = sum_k D[k][i] fx(k, j) + sum_k D[k][j] fz(i, k): the
    // x1 part a row j at a time into u, the x3 part a column i at a time added to it.
    for (int comp = 0; comp < 2; ++comp) {
        for (int j = 0; j < n; ++j)
            bwd.apply([&](int k, int l) { return gx[comp][j * n + k][l]; },
                      [&](int i, int l) -> double& { return u[comp][j * n + i][l]; });
        for (int i = 0; i < n; ++i) {
            double t[n][W];
            bwd.apply([&](int k, int l) { return gz[comp][k * n + i][l]; },
                      [&](int j, int l) -> double& { return t[j][l]; });
#pragma GCC unroll 8
            for (int j = 0; j < n; ++j)
#pragma omp simd
                for (int l = 0; l < W; ++l) u[comp][j * n + i][l] += t[j][l];
        }
    }

    const int lanes = cb.lanes[batch];
    for (int l = 0; l < lanes; ++l)
        for (int comp = 0; comp < 2; ++comp)
            for (int i = 0; i < N; ++i) dst[idx[(comp * N + i) * W + l]] += u[comp][i][l];
}

template <int p>
[[gnu::always_inline]] inline void stiffness_range(const CellBatches& cb, const Orthotropic& c,
                                                   std::size_t first, std::size_t last,
                                                   const double* src, double* dst) {
    for (std::size_t b = first; b < last; ++b) stiffness_batch<p>(cb, c, b, src, dst);
}

// One cloned function per degree (the clone attribute on plain functions, the body a template).
using RangeFn = void (*)(const CellBatches&, const Orthotropic&, std::size_t, std::size_t,
                         const double*, double*);
WAVE_FEM_CLONES void stiffness_p1(const CellBatches& cb, const Orthotropic& c, std::size_t f,
                                  std::size_t l, const double* s, double* d) {
    stiffness_range<1>(cb, c, f, l, s, d);
}
WAVE_FEM_CLONES void stiffness_p2(const CellBatches& cb, const Orthotropic& c, std::size_t f,
                                  std::size_t l, const double* s, double* d) {
    stiffness_range<2>(cb, c, f, l, s, d);
}
WAVE_FEM_CLONES void stiffness_p3(const CellBatches& cb, const Orthotropic& c, std::size_t f,
                                  std::size_t l, const double* s, double* d) {
    stiffness_range<3>(cb, c, f, l, s, d);
}
WAVE_FEM_CLONES void stiffness_p4(const CellBatches& cb, const Orthotropic& c, std::size_t f,
                                  std::size_t l, const double* s, double* d) {
    stiffness_range<4>(cb, c, f, l, s, d);
}
WAVE_FEM_CLONES void stiffness_p5(const CellBatches& cb, const Orthotropic& c, std::size_t f,
                                  std::size_t l, const double* s, double* d) {
    stiffness_range<5>(cb, c, f, l, s, d);
}
WAVE_FEM_CLONES void stiffness_p6(const CellBatches& cb, const Orthotropic& c, std::size_t f,
                                  std::size_t l, const double* s, double* d) {
    stiffness_range<6>(cb, c, f, l, s, d);
}

RangeFn range_function(int degree) {
    switch (degree) {
        case 1: return &stiffness_p1;
        case 2: return &stiffness_p2;
        case 3: return &stiffness_p3;
        case 4: return &stiffness_p4;
        case 5: return &stiffness_p5;
        case 6: return &stiffness_p6;
        default: return nullptr;
    }
}

}  // namespace

bool supports_degree(int degree) { return range_function(degree) != nullptr; }

void add_stiffness(const CellBatches& cb, const Orthotropic& c, const double* src, double* dst,
                   int threads) {
    const RangeFn fn = range_function(cb.degree);
    const int n_phases = static_cast<int>(cb.phase_begin.size()) - 1;
    // One parallel region; each phase's chunks split into contiguous runs of chunks, one run a
    // thread (its batches contiguous too), a barrier between the phases (the chunks of one phase
    // share no node, so no two threads add to one entry).
#pragma omp parallel num_threads(std::max(1, threads))
    {
        const auto t = static_cast<std::size_t>(omp_get_thread_num());
        const auto nt = static_cast<std::size_t>(omp_get_num_threads());
        for (int phase = 0; phase < n_phases; ++phase) {
            const std::size_t k0 = cb.phase_begin[phase], k1 = cb.phase_begin[phase + 1];
            const std::size_t first = k0 + (k1 - k0) * t / nt, last = k0 + (k1 - k0) * (t + 1) / nt;
            if (first < last) fn(cb, c, cb.chunk_begin[first], cb.chunk_begin[last], src, dst);
#pragma omp barrier
        }
    }
}

void add_lumped_mass(const CellBatches& cb, double rho, double* m) {
    const int n = cb.degree + 1, N = cb.n_nodes;
    for (std::size_t b = 0; b < cb.n_batches(); ++b)
        for (int l = 0; l < cb.lanes[b]; ++l)
            for (int comp = 0; comp < 2; ++comp)
                for (int j = 0; j < n; ++j)
                    for (int i = 0; i < n; ++i) {
                        const std::uint32_t g = cb.index[((b * 2 + comp) * N + j * n + i) * W + l];
                        m[g] += rho * (cb.weight[i] * cb.weight[j]) * cb.jxw[b * W + l];
                    }
}

}  // namespace wave::fem::kernel
