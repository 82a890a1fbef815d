#include "efit/kernels.hpp"

#include <algorithm>
#include <cstddef>

#include <omp.h>

namespace efit {

namespace {

// Below this many cells per call a parallel region costs more than it saves (and on a loaded
// machine an oversubscribed barrier costs milliseconds), so small grids run on one thread.
constexpr std::int64_t min_parallel_cells = std::int64_t{1} << 15;

// Stress row j: T11, T33 of cell row j (v1 row j, v3 rows j and j + 1) and T13 of corner row j
// (v1 rows j - 1 and j, v3 row j; the face rows j = 0 and n3 stay zero). Returns the row's
// sum of T : C^-1 : T when Energy.
struct StressCoefficients {
    explicit StressCoefficients(const Stiffness& c, double a)
        : a11(a * c.C11), a13(a * c.C13), a33(a * c.C33), a55(a * c.C55) {
        const double det = c.C11 * c.C33 - c.C13 * c.C13;
        i11 = c.C33 / det, i13 = -c.C13 / det, i33 = c.C11 / det, i55 = 1.0 / c.C55;
    }
    double a11, a13, a33, a55;  // dt/h C
    double i11, i13, i33, i55;  // the compliance, for the strain energy density
};

template <bool Energy>
double stress_row(const Layout& g, const StressCoefficients& q, std::int64_t j, const double* v1,
                  const double* v3, double* t11, double* t33, double* t13) {
    const std::int64_t n1 = g.n1, s1 = n1 + 1;
    double e = 0.0;
    const double* v1r = v1 + j * s1;
    const double* v3a = v3 + j * n1;
    const double* v3b = v3a + n1;
    double* p11 = t11 + j * n1;
    double* p33 = t33 + j * n1;
#pragma omp simd reduction(+ : e)
    for (std::int64_t i = 0; i < n1; ++i) {
        const double d1 = v1r[i + 1] - v1r[i];
        const double d3 = v3b[i] - v3a[i];
        const double x = p11[i] + (q.a11 * d1 + q.a13 * d3);
        const double y = p33[i] + (q.a13 * d1 + q.a33 * d3);
        p11[i] = x;
        p33[i] = y;
        if constexpr (Energy) e += q.i11 * x * x + 2.0 * q.i13 * x * y + q.i33 * y * y;
    }
    if (j > 0) {
        const double* v1u = v1r - s1;
        double* p13 = t13 + j * s1;
#pragma omp simd reduction(+ : e)
        for (std::int64_t i = 1; i < n1; ++i) {
            const double z = p13[i] + q.a55 * ((v1r[i] - v1u[i]) + (v3a[i] - v3a[i - 1]));
            p13[i] = z;
            if constexpr (Energy) e += q.i55 * z * z;
        }
    }
    return e;
}

template <bool Energy>
double stress_rows(const Layout& g, const Stiffness& c, double a, const double* v1, const double* v3,
                   double* t11, double* t33, double* t13) {
    const StressCoefficients q(c, a);
    double energy = 0.0;
#pragma omp parallel for schedule(static) reduction(+ : energy) if (g.n1 * g.n3 >= min_parallel_cells)
    for (std::int64_t j = 0; j < g.n3; ++j) energy += stress_row<Energy>(g, q, j, v1, v3, t11, t33, t13);
    return energy;
}

// An interior row of v3 nodes (row k of [n3 + 1][n1]) between the T33 rows `above` and `below`.
template <bool Sums>
void v3_interior_row(std::int64_t n1, double b, const double* above, const double* below,
                     const double* t13r, double* v3r, double& dot, double& sq) {
    double d = 0.0, s = 0.0;
#pragma omp simd reduction(+ : d, s)
    for (std::int64_t i = 0; i < n1; ++i) {
        const double old = v3r[i];
        const double nv = old + b * ((t13r[i + 1] - t13r[i]) + (below[i] - above[i]));
        v3r[i] = nv;
        if constexpr (Sums) {
            d += old * nv;
            s += nv * nv;
        }
    }
    dot += d;
    sq += s;
}

// A face row of v3 nodes (top k = 0 or bottom k = n3): half cells, so the increment is doubled;
// T13 = 0 on the face, and the normal stress outside is zero except on the top patch, where it is
// the applied sigma33, or where the velocity is prescribed (hard source). Weight 1/2 in the sums.
template <bool Sums>
void v3_face_row(std::int64_t n1, double b, const double* inside, double sign, const TopBoundary* top,
                 double* v3r, double& dot, double& sq) {
    const std::int64_t begin = top ? top->begin : 0;
    const auto n_sig = top ? static_cast<std::int64_t>(top->sigma33.size()) : 0;
    const auto n_hard = top ? static_cast<std::int64_t>(top->hard_v3.size()) : 0;
    double d = 0.0, s = 0.0;
    for (std::int64_t i = 0; i < n1; ++i) {
        const double old = v3r[i];
        const std::int64_t j = i - begin;
        const double outside = (j >= 0 && j < n_sig) ? top->sigma33[static_cast<std::size_t>(j)] : 0.0;
        double nv = old + 2.0 * b * sign * (inside[i] - outside);
        if (j >= 0 && j < n_hard) nv = top->hard_v3[static_cast<std::size_t>(j)];
        v3r[i] = nv;
        if constexpr (Sums) {
            d += old * nv;
            s += nv * nv;
        }
    }
    dot += 0.5 * d;
    sq += 0.5 * s;
}

// Velocity row k: v1 row k (k < n3) and v3 row k, from the stresses of rows k - 1 .. k + 1.
template <bool Sums>
void velocity_row(const Layout& g, double b, std::int64_t k, const double* t11, const double* t33,
                  const double* t13, const TopBoundary& top, double* v1, double* v3, double& dot,
                  double& sq) {
    const std::int64_t n1 = g.n1, n3 = g.n3, s1 = n1 + 1;
    if (k < n3) {
        // v1 row k: interior faces, then the two side faces (half cells; T11 = 0 outside and
        // T13 = 0 on the face, so the increment is 2 dt/(rho h) (+-T11 of the cell inside)).
        const double* a11 = t11 + k * n1;
        const double* t13u = t13 + k * s1;
        const double* t13d = t13u + s1;
        double* v = v1 + k * s1;
        double dd = 0.0, ss = 0.0;
#pragma omp simd reduction(+ : dd, ss)
        for (std::int64_t i = 1; i < n1; ++i) {
            const double old = v[i];
            const double nv = old + b * ((a11[i] - a11[i - 1]) + (t13d[i] - t13u[i]));
            v[i] = nv;
            if constexpr (Sums) {
                dd += old * nv;
                ss += nv * nv;
            }
        }
        const double o0 = v[0], on = v[n1];
        v[0] = g.mirror_x0 ? 0.0 : o0 + 2.0 * b * a11[0];
        v[n1] = on - 2.0 * b * a11[n1 - 1];
        if constexpr (Sums) {
            dd += 0.5 * (o0 * v[0] + on * v[n1]);
            ss += 0.5 * (v[0] * v[0] + v[n1] * v[n1]);
        }
        dot += dd;
        sq += ss;
    }
    double* v = v3 + k * n1;
    if (k == 0) {
        // Top face: the cell below is row 0; the applied sigma33 (if any) is the stress outside.
        v3_face_row<Sums>(n1, b, t33, 1.0, &top, v, dot, sq);
    } else if (k == n3) {
        v3_face_row<Sums>(n1, b, t33 + (n3 - 1) * n1, -1.0, nullptr, v, dot, sq);
    } else {
        v3_interior_row<Sums>(n1, b, t33 + (k - 1) * n1, t33 + k * n1, t13 + k * s1, v, dot, sq);
    }
}

template <bool Sums>
VelocitySums velocity_rows(const Layout& g, double b, const double* t11, const double* t33,
                           const double* t13, const TopBoundary& top, double* v1, double* v3) {
    double dot = 0.0, sq = 0.0;
#pragma omp parallel for schedule(static) reduction(+ : dot, sq) if (g.n1 * g.n3 >= min_parallel_cells)
    for (std::int64_t k = 0; k <= g.n3; ++k) velocity_row<Sums>(g, b, k, t11, t33, t13, top, v1, v3, dot, sq);
    return {dot, sq};
}

// The fused step: velocity row k needs the old stresses of rows k - 1 .. k + 1, stress row j the
// new velocities of rows j - 1 .. j + 1, so stress row k - 1 can follow velocity row k in one
// sweep that streams every field once. Each thread sweeps a block of rows [b, e); the two rows
// of a block that its neighbours' stress rows need (b and e - 1) are updated first, before a
// barrier, and no thread overwrites a stress row that a neighbour's pending velocity row reads.
template <bool Sums, bool Energy>
StepSums fused_rows(const Layout& g, const Stiffness& c, double dt_over_h, double dt_over_rho_h,
                    const TopBoundary& top, double* t11, double* t33, double* t13, double* v1,
                    double* v3) {
    const StressCoefficients q(c, dt_over_h);
    const double b = dt_over_rho_h;
    const std::int64_t rows = g.n3 + 1;  // velocity rows; stress rows are 0 .. n3 - 1
    double dot = 0.0, sq = 0.0, energy = 0.0;
#pragma omp parallel reduction(+ : dot, sq, energy) if (g.n1 * g.n3 >= min_parallel_cells)
    {
        const std::int64_t nt = omp_get_num_threads(), t = omp_get_thread_num();
        const std::int64_t begin = rows * t / nt, end = rows * (t + 1) / nt;
        auto vel = [&](std::int64_t k) { velocity_row<Sums>(g, b, k, t11, t33, t13, top, v1, v3, dot, sq); };
        auto str = [&](std::int64_t j) {
            if (j < g.n3) energy += stress_row<Energy>(g, q, j, v1, v3, t11, t33, t13);
        };
        if (begin < end) {
            vel(begin);
            if (end - 1 > begin) vel(end - 1);
        }
#pragma omp barrier
        for (std::int64_t k = begin + 1; k < end - 1; ++k) {
            vel(k);
            if (k - 1 >= begin) str(k - 1);
        }
        for (std::int64_t j = std::max(begin, end - 2); j < end; ++j) str(j);
    }
    return {{dot, sq}, energy};
}

}  // namespace

double update_stress(const Layout& g, const Stiffness& c, double dt_over_h,
                     std::span<const double> v1, std::span<const double> v3, std::span<double> t11,
                     std::span<double> t33, std::span<double> t13, bool want_energy) {
    return want_energy
               ? stress_rows<true>(g, c, dt_over_h, v1.data(), v3.data(), t11.data(), t33.data(),
                                   t13.data())
               : stress_rows<false>(g, c, dt_over_h, v1.data(), v3.data(), t11.data(), t33.data(),
                                    t13.data());
}

VelocitySums update_velocity(const Layout& g, double dt_over_rho_h, std::span<const double> t11,
                             std::span<const double> t33, std::span<const double> t13,
                             const TopBoundary& top, std::span<double> v1, std::span<double> v3,
                             bool want_sums) {
    if (want_sums)
        return velocity_rows<true>(g, dt_over_rho_h, t11.data(), t33.data(), t13.data(), top,
                                   v1.data(), v3.data());
    velocity_rows<false>(g, dt_over_rho_h, t11.data(), t33.data(), t13.data(), top, v1.data(),
                         v3.data());
    return {};
}

StepSums leapfrog_step(const Layout& g, const Stiffness& c, double dt_over_h, double dt_over_rho_h,
                        const TopBoundary& top, std::span<double> t11, std::span<double> t33,
                        std::span<double> t13, std::span<double> v1, std::span<double> v3,
                        bool want_sums, bool want_energy) {
    double* a = t11.data();
    double* b = t33.data();
    double* d = t13.data();
    double* x = v1.data();
    double* y = v3.data();
    if (want_sums && want_energy)
        return fused_rows<true, true>(g, c, dt_over_h, dt_over_rho_h, top, a, b, d, x, y);
    if (want_sums) return fused_rows<true, false>(g, c, dt_over_h, dt_over_rho_h, top, a, b, d, x, y);
    if (want_energy) return fused_rows<false, true>(g, c, dt_over_h, dt_over_rho_h, top, a, b, d, x, y);
    return fused_rows<false, false>(g, c, dt_over_h, dt_over_rho_h, top, a, b, d, x, y);
}

void accumulate(double dt, std::span<const double> v, std::span<double> u) {
    const auto n = static_cast<std::int64_t>(v.size());
    const double* pv = v.data();
    double* pu = u.data();
#pragma omp parallel for simd schedule(static) if (n >= min_parallel_cells)
    for (std::int64_t i = 0; i < n; ++i) pu[i] += dt * pv[i];
}

}  // namespace efit
