#include "mps/kernels.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>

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

void rotation_stencil(const Stencil& st, Rotation rot, const Geometry& g, std::span<const double> u1,
                      std::span<const double> u3, RotationView out, std::span<double> scratch) {
    const std::int64_t n1 = st.n1, n3 = st.n3;
    if (rot == Rotation::none) {
#pragma omp parallel for schedule(static)
        for (std::int64_t p = 0; p < n1 * n3; ++p) out.cm1[p] = out.sn[p] = 0.0;
        return;
    }
#pragma omp parallel
    {
        double* acc = scratch.data() + static_cast<std::int64_t>(omp_get_thread_num()) * 4 * n1;
        double* __restrict a0 = acc;
        double* __restrict a1 = acc + n1;
        double* __restrict a2 = acc + 2 * n1;
        double* __restrict a3 = acc + 3 * n1;
#pragma omp for schedule(static)
        for (std::int64_t k = 0; k < n3; ++k) {
            std::fill(acc, acc + 4 * n1, 0.0);
            const double* __restrict u1i = u1.data() + k * n1;
            const double* __restrict u3i = u3.data() + k * n1;
            for (const Offset& o : st.offsets) {
                const std::int64_t kk = k + o.dk;
                if (kk < 0 || kk >= n3) continue;
                std::int64_t lo = 0, hi = 0;
                column_range(n1, o.di, lo, hi);
                const double* __restrict u1j = u1.data() + kk * n1 + o.di;
                const double* __restrict u3j = u3.data() + kk * n1 + o.di;
                if (rot == Rotation::polar) {
                    const double wdx = o.w * o.dx, wdz = o.w * o.dz;
#pragma omp simd
                    for (std::int64_t i = lo; i < hi; ++i) {
                        const double du1 = u1j[i] - u1i[i], du3 = u3j[i] - u3i[i];
                        a0[i] += du1 * wdx;
                        a1[i] += du1 * wdz;
                        a2[i] += du3 * wdx;
                        a3[i] += du3 * wdz;
                    }
                } else {
                    const double wdx = o.wl * o.dx, wdz = o.wl * o.dz;
#pragma omp simd
                    for (std::int64_t i = lo; i < hi; ++i) {
                        const double du1 = u1j[i] - u1i[i], du3 = u3j[i] - u3i[i];
                        a0[i] += wdx * du3 - wdz * du1;  // r0 x r / |r0|^2 (r0 x r0 = 0)
                        a1[i] += wdx * du1 + wdz * du3;  // r0 . r / |r0|^2 minus the 1 in w
                    }
                }
            }
            for (std::int64_t i = 0; i < n1; ++i) {
                const std::int64_t p = k * n1 + i;
                double carg = 0.0, sarg = 0.0;
                if (rot == Rotation::polar) {
                    polar_arguments(a0[i], a1[i], a2[i], a3[i], g.ainv11[p], g.ainv13[p], g.ainv33[p],
                                    carg, sarg);
                } else {
                    carg = g.n[p] + a1[i];
                    sarg = a0[i];
                }
                store_rotation(carg, sarg, out.cm1[p], out.sn[p]);
            }
        }
    }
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
    const std::int64_t n1 = st.n1, n3 = st.n3;
#pragma omp parallel for schedule(static)
    for (std::int64_t k = 0; k < n3; ++k) {
        double* __restrict e11 = p1.data() + k * n1;
        double* __restrict e33 = p3.data() + k * n1;
        std::fill(e11, e11 + n1, 0.0);
        std::fill(e33, e33 + n1, 0.0);
        const double* __restrict u1i = u1.data() + k * n1;
        const double* __restrict u3i = u3.data() + k * n1;
        const double* __restrict ci = cm1.data() + k * n1;
        const double* __restrict si = sn.data() + k * n1;
        for (const Offset& o : st.offsets) {
            const std::int64_t kk = k + o.dk;
            if (kk < 0 || kk >= n3) continue;
            std::int64_t lo = 0, hi = 0;
            column_range(n1, o.di, lo, hi);
            const std::int64_t off = kk * n1 + o.di;
            const double* __restrict u1j = u1.data() + off;
            const double* __restrict u3j = u3.data() + off;
            const double* __restrict cj = cm1.data() + off;
            const double* __restrict sj = sn.data() + off;
            // Axis offsets (8 of the 12 at re = 2.1) have one zero component: their loops skip the
            // terms it multiplies (the same arithmetic, fewer flops and loads).
            const double dx = o.dx, dz = o.dz, wdx = o.wl * o.dx, wdz = o.wl * o.dz;
            if (o.dk == 0) {
#pragma omp simd
                for (std::int64_t i = lo; i < hi; ++i)  // dz = 0: only e11 gets a term
                    e11[i] += wdx * (u1j[i] - u1i[i] - 0.5 * (ci[i] + cj[i]) * dx);
            } else if (o.di == 0) {
#pragma omp simd
                for (std::int64_t i = lo; i < hi; ++i)  // dx = 0: only e33 gets a term
                    e33[i] += wdz * (u3j[i] - u3i[i] - 0.5 * (ci[i] + cj[i]) * dz);
            } else {
#pragma omp simd
                for (std::int64_t i = lo; i < hi; ++i) {
                    double q1, q3;
                    relative_displacement(u1j[i] - u1i[i], u3j[i] - u3i[i], dx, dz, ci[i] + cj[i],
                                          si[i] + sj[i], q1, q3);
                    e11[i] += wdx * q1;
                    e33[i] += wdz * q3;
                }
            }
        }
        for (std::int64_t i = 0; i < n1; ++i) {
            const double a = c.div_scale * e11[i], b = c.div_scale * e33[i];
            e11[i] = c.q11 * a + c.q13 * b;
            e33[i] = c.q13 * a + c.q33 * b;
        }
    }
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
    const std::int64_t n1 = st.n1, n3 = st.n3;
    const double g = c.c55x2;
#pragma omp parallel for schedule(static)
    for (std::int64_t k = 0; k < n3; ++k) {
        double* __restrict f1 = a1.data() + k * n1;
        double* __restrict f3 = a3.data() + k * n1;
        std::fill(f1, f1 + n1, 0.0);
        std::fill(f3, f3 + n1, 0.0);
        const double* __restrict u1i = u1.data() + k * n1;
        const double* __restrict u3i = u3.data() + k * n1;
        const double* __restrict ci = cm1.data() + k * n1;
        const double* __restrict si = sn.data() + k * n1;
        const double* __restrict p1i = p1.data() + k * n1;
        const double* __restrict p3i = p3.data() + k * n1;
        for (const Offset& o : st.offsets) {
            const std::int64_t kk = k + o.dk;
            if (kk < 0 || kk >= n3) continue;
            std::int64_t lo = 0, hi = 0;
            column_range(n1, o.di, lo, hi);
            const std::int64_t off = kk * n1 + o.di;
            const double* __restrict u1j = u1.data() + off;
            const double* __restrict u3j = u3.data() + off;
            const double* __restrict cj = cm1.data() + off;
            const double* __restrict sj = sn.data() + off;
            const double* __restrict p1j = p1.data() + off;
            const double* __restrict p3j = p3.data() + off;
            const double dx = o.dx, dz = o.dz, wlg = o.wl * g, hwdx = 0.5 * o.wl * o.dx,
                         hwdz = 0.5 * o.wl * o.dz;
            if (o.dk == 0) {
#pragma omp simd
                for (std::int64_t i = lo; i < hi; ++i) {  // dz = 0
                    const double q1 = u1j[i] - u1i[i] - 0.5 * (ci[i] + cj[i]) * dx;
                    const double q3 = u3j[i] - u3i[i] - 0.5 * (si[i] + sj[i]) * dx;
                    f1[i] += hwdx * (p1i[i] + p1j[i]) + wlg * q1;
                    f3[i] += wlg * q3;
                }
            } else if (o.di == 0) {
#pragma omp simd
                for (std::int64_t i = lo; i < hi; ++i) {  // dx = 0
                    const double q1 = u1j[i] - u1i[i] + 0.5 * (si[i] + sj[i]) * dz;
                    const double q3 = u3j[i] - u3i[i] - 0.5 * (ci[i] + cj[i]) * dz;
                    f1[i] += wlg * q1;
                    f3[i] += hwdz * (p3i[i] + p3j[i]) + wlg * q3;
                }
            } else {
#pragma omp simd
                for (std::int64_t i = lo; i < hi; ++i) {
                    double q1, q3;
                    relative_displacement(u1j[i] - u1i[i], u3j[i] - u3i[i], dx, dz, ci[i] + cj[i],
                                          si[i] + sj[i], q1, q3);
                    f1[i] += hwdx * (p1i[i] + p1j[i]) + wlg * q1;
                    f3[i] += hwdz * (p3i[i] + p3j[i]) + wlg * q3;
                }
            }
        }
        for (std::int64_t i = 0; i < n1; ++i) {
            f1[i] *= c.acc_scale;
            f3[i] *= c.acc_scale;
        }
    }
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
