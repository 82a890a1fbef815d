#include "efit/kernels.hpp"

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <stdexcept>

#include <omp.h>

// The row kernels are compiled for the x86-64 baseline (SSE2) and for AVX2 and picked at run time
// by the CPU (GCC function multi-versioning, as mps/ and fem_reference/ do). AVX2 without FMA: no
// contraction of a * b + c, so both clones give the same fields bit for bit (the updates are
// element-wise; only the energy sums' vector partial sums differ, at round-off). An attribute,
// not code: a macro because it exists on GCC/x86-64 alone.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define WAVE_EFIT_CLONES __attribute__((target_clones("default", "avx2")))
#else
#define WAVE_EFIT_CLONES
#endif

namespace efit {

namespace {

// Below this many cells per call a parallel region costs more than it saves (and on a loaded
// machine an oversubscribed barrier costs milliseconds), so small grids run on one thread.
constexpr std::int64_t min_parallel_cells = std::int64_t{1} << 15;

struct StressCoefficients {
    explicit StressCoefficients(const Stiffness& c, double a)
        : a11(a * c.C11), a13(a * c.C13), a33(a * c.C33), a55(a * c.C55) {
        const double det = c.C11 * c.C33 - c.C13 * c.C13;
        i11 = c.C33 / det, i13 = -c.C13 / det, i33 = c.C11 / det, i55 = 1.0 / c.C55;
    }
    double a11, a13, a33, a55;  // dt/h C
    double i11, i13, i33, i55;  // the compliance, for the strain energy density
};

// The five fields' base pointers.
struct Fields {
    double *t11, *t33, *t13, *v1, *v3;
};

// Normal stresses of cell row j (0 <= j < n3): T11, T33 from v1 row j and v3 rows j, j + 1.
// Returns the row's sum of T : C^-1 : T (normal part) when energy.
// (The bodies are templates inlined into the cloned functions: a lambda's body would be a function
// of its own, compiled for the baseline only.)
template <bool Energy>
inline __attribute__((always_inline)) double normal_row_t(const Layout& g, const StressCoefficients& q,
                                                          std::int64_t j, const Fields& f) {
    const std::int64_t n1 = g.n1, s1 = n1 + 1;
    const double* v1r = f.v1 + j * s1;
    const double* v3a = f.v3 + j * n1;
    const double* v3b = v3a + n1;
    double* p11 = f.t11 + j * n1;
    double* p33 = f.t33 + j * n1;
    // The coefficients in locals: the stores could alias q, so the loop would reload them.
    const double a11 = q.a11, a13 = q.a13, a33 = q.a33, i11 = q.i11, i13 = q.i13, i33 = q.i33;
    double e = 0.0;
#pragma omp simd reduction(+ : e)
    for (std::int64_t i = 0; i < n1; ++i) {
        const double d1 = v1r[i + 1] - v1r[i];
        const double d3 = v3b[i] - v3a[i];
        const double x = p11[i] + (a11 * d1 + a13 * d3);
        const double y = p33[i] + (a13 * d1 + a33 * d3);
        p11[i] = x;
        p33[i] = y;
        if constexpr (Energy) e += i11 * x * x + 2.0 * i13 * x * y + i33 * y * y;
    }
    return e;
}

WAVE_EFIT_CLONES double normal_row(const Layout& g, const StressCoefficients& q, std::int64_t j,
                                   const Fields& f, bool energy) {
    return energy ? normal_row_t<true>(g, q, j, f) : normal_row_t<false>(g, q, j, f);
}

// Shear stress of corner row j (1 <= j < n3; the face rows 0 and n3 and the face corners i = 0,
// n1 stay zero): T13 from v1 rows j - 1, j and v3 row j. Returns its energy sum when energy.
template <bool Energy>
inline __attribute__((always_inline)) double shear_row_t(const Layout& g, const StressCoefficients& q,
                                                         std::int64_t j, const Fields& f) {
    const std::int64_t n1 = g.n1, s1 = n1 + 1;
    const double* v1r = f.v1 + j * s1;
    const double* v1u = v1r - s1;
    const double* v3a = f.v3 + j * n1;
    double* p13 = f.t13 + j * s1;
    const double a55 = q.a55, i55 = q.i55;
    double e = 0.0;
#pragma omp simd reduction(+ : e)
    for (std::int64_t i = 1; i < n1; ++i) {
        const double z = p13[i] + a55 * ((v1r[i] - v1u[i]) + (v3a[i] - v3a[i - 1]));
        p13[i] = z;
        if constexpr (Energy) e += i55 * z * z;
    }
    return e;
}

WAVE_EFIT_CLONES double shear_row(const Layout& g, const StressCoefficients& q, std::int64_t j,
                                  const Fields& f, bool energy) {
    return energy ? shear_row_t<true>(g, q, j, f) : shear_row_t<false>(g, q, j, f);
}

// A row's contribution to the velocity sums (VelocitySums, before the caller adds it up).
struct RowSums {
    double dot = 0.0, sq = 0.0;
};

// Velocity row k (0 <= k <= n3): v1 row k (k < n3) and v3 row k, from the stresses of rows
// k - 1 .. k + 1. Returns the row's contribution to the sums when sums.
template <bool Sums>
inline __attribute__((always_inline)) RowSums velocity_row_t(const Layout& g, double b, std::int64_t k,
                                                             const TopBoundary& top, const Fields& f) {
    const std::int64_t n1 = g.n1, n3 = g.n3, s1 = n1 + 1;
    double dd = 0.0, ss = 0.0;
    if (k < n3) {
        // v1: interior faces, then the two side faces (half cells; T11 = 0 outside and T13 = 0
        // on the face, so the increment is 2 dt/(rho h) (+-T11 of the cell inside)).
        const double* a11 = f.t11 + k * n1;
        const double* t13u = f.t13 + k * s1;
        const double* t13d = t13u + s1;
        double* v = f.v1 + k * s1;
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
    }
    double* v = f.v3 + k * n1;
    double d = 0.0, s = 0.0;
    if (k == 0 || k == n3) {
        // A face row (top k = 0, bottom k = n3): half cells, so the increment is doubled;
        // T13 = 0 on the face, and the normal stress outside is zero except on the top patch,
        // where it is the applied sigma33, or where the velocity is prescribed (hard source).
        // Weight 1/2 in the sums.
        const double* inside = k == 0 ? f.t33 : f.t33 + (n3 - 1) * n1;
        const double sign = k == 0 ? 1.0 : -1.0;
        const std::int64_t begin = k == 0 ? top.begin : 0;
        const auto n_sig = k == 0 ? static_cast<std::int64_t>(top.sigma33.size()) : 0;
        const auto n_hard = k == 0 ? static_cast<std::int64_t>(top.hard_v3.size()) : 0;
        for (std::int64_t i = 0; i < n1; ++i) {
            const double old = v[i];
            const std::int64_t j = i - begin;
            const double outside = (j >= 0 && j < n_sig) ? top.sigma33[static_cast<std::size_t>(j)] : 0.0;
            double nv = old + 2.0 * b * sign * (inside[i] - outside);
            if (j >= 0 && j < n_hard) nv = top.hard_v3[static_cast<std::size_t>(j)];
            v[i] = nv;
            if constexpr (Sums) {
                d += old * nv;
                s += nv * nv;
            }
        }
        d *= 0.5, s *= 0.5;
    } else {
        // Interior: between the T33 rows k - 1 (above) and k (below).
        const double* above = f.t33 + (k - 1) * n1;
        const double* below = above + n1;
        const double* t13r = f.t13 + k * s1;
#pragma omp simd reduction(+ : d, s)
        for (std::int64_t i = 0; i < n1; ++i) {
            const double old = v[i];
            const double nv = old + b * ((t13r[i + 1] - t13r[i]) + (below[i] - above[i]));
            v[i] = nv;
            if constexpr (Sums) {
                d += old * nv;
                s += nv * nv;
            }
        }
    }
    return RowSums{dd + d, ss + s};
}

WAVE_EFIT_CLONES RowSums velocity_row(const Layout& g, double b, std::int64_t k, const TopBoundary& top,
                                      const Fields& f, bool sums) {
    return sums ? velocity_row_t<true>(g, b, k, top, f) : velocity_row_t<false>(g, b, k, top, f);
}

WAVE_EFIT_CLONES void accumulate_range(double dt, const double* v, double* u, std::int64_t n) {
#pragma omp simd
    for (std::int64_t i = 0; i < n; ++i) u[i] += dt * v[i];
}

// The per-row sums of one step (row_sums_size(g) values): velocity dot and sq by velocity row,
// the normal and the shear strain sums by stress row. Every path writes each row's values once,
// and StepSums adds them up in row order: the sums do not depend on the thread count, the
// blocking or the order of the rows' work.
struct RowSumsView {
    double* p = nullptr;
    std::int64_t rows = 0;
    void velocity(std::int64_t k, RowSums r) const { p[k] = r.dot, p[rows + k] = r.sq; }
    void normal(std::int64_t j, double e) const { p[2 * rows + j] = e; }
    void shear(std::int64_t j, double e) const { p[3 * rows + j] = e; }
    [[nodiscard]] StepSums total(const Layout& g, bool sums, bool energy) const {
        StepSums out;
        if (sums)
            for (std::int64_t k = 0; k < rows; ++k) out.velocity.old_dot_new += p[k], out.velocity.new_sq += p[rows + k];
        if (energy)
            for (std::int64_t j = 0; j < g.n3; ++j) out.strain += p[2 * rows + j] + (j >= 1 ? p[3 * rows + j] : 0.0);
        return out;
    }
};

// The row updates of one step, with its sums into `rs` when wanted.
struct StepRows {
    const Layout& g;
    const StressCoefficients& q;
    double b;
    const TopBoundary& top;
    const Fields& f;
    bool sums, energy;
    RowSumsView rs;
    void vel(std::int64_t k) const {
        const RowSums r = velocity_row(g, b, k, top, f, sums);
        if (sums) rs.velocity(k, r);
    }
    void normal(std::int64_t j) const {
        const double e = normal_row(g, q, j, f, energy);
        if (energy) rs.normal(j, e);
    }
    void shear(std::int64_t j) const {
        const double e = shear_row(g, q, j, f, energy);
        if (energy) rs.shear(j, e);
    }
};

}  // namespace

double update_stress(const Layout& g, const Stiffness& c, double dt_over_h,
                     std::span<const double> v1, std::span<const double> v3, std::span<double> t11,
                     std::span<double> t33, std::span<double> t13, bool want_energy) {
    const StressCoefficients q(c, dt_over_h);
    // The kernels take one pointer set; the velocities are only read.
    const Fields f{t11.data(), t33.data(), t13.data(), const_cast<double*>(v1.data()), const_cast<double*>(v3.data())};
    double energy = 0.0;
#pragma omp parallel for schedule(static) reduction(+ : energy) if (g.n1 * g.n3 >= min_parallel_cells)
    for (std::int64_t j = 0; j < g.n3; ++j)
        energy += normal_row(g, q, j, f, want_energy) + (j >= 1 ? shear_row(g, q, j, f, want_energy) : 0.0);
    return energy;
}

VelocitySums update_velocity(const Layout& g, double dt_over_rho_h, std::span<const double> t11,
                             std::span<const double> t33, std::span<const double> t13,
                             const TopBoundary& top, std::span<double> v1, std::span<double> v3,
                             bool want_sums) {
    const Fields f{const_cast<double*>(t11.data()), const_cast<double*>(t33.data()), const_cast<double*>(t13.data()),
                   v1.data(), v3.data()};
    double dot = 0.0, sq = 0.0;
#pragma omp parallel for schedule(static) reduction(+ : dot, sq) if (g.n1 * g.n3 >= min_parallel_cells)
    for (std::int64_t k = 0; k <= g.n3; ++k) {
        const RowSums r = velocity_row(g, dt_over_rho_h, k, top, f, want_sums);
        dot += r.dot;
        sq += r.sq;
    }
    return {dot, sq};
}

// The fused step: velocity row k needs the old stresses of rows k - 1 .. k + 1, stress row j the
// new velocities of rows j - 1 .. j + 1, so stress row k - 1 can follow velocity row k in one
// sweep that streams every field once. Each thread sweeps a block of rows [b, e); the two rows
// of a block that its neighbours' stress rows need (b and e - 1) are updated first, before a
// barrier, and no thread overwrites a stress row that a neighbour's pending velocity row reads.
StepSums leapfrog_step(const Layout& g, const Stiffness& c, double dt_over_h, double dt_over_rho_h,
                       const TopBoundary& top, std::span<double> t11, std::span<double> t33,
                       std::span<double> t13, std::span<double> v1, std::span<double> v3,
                       bool want_sums, bool want_energy, std::span<double> row_sums) {
    const std::int64_t rows = g.n3 + 1;  // velocity rows; stress rows are 0 .. n3 - 1
    if ((want_sums || want_energy) && static_cast<std::int64_t>(row_sums.size()) < row_sums_size(g))
        throw std::invalid_argument("efit::leapfrog_step: row_sums holds fewer than row_sums_size(g) values");
    const StressCoefficients q(c, dt_over_h);
    const Fields f{t11.data(), t33.data(), t13.data(), v1.data(), v3.data()};
    const StepRows step{g, q, dt_over_rho_h, top, f, want_sums, want_energy, {row_sums.data(), rows}};
#pragma omp parallel if (g.n1 * g.n3 >= min_parallel_cells)
    {
        const std::int64_t nt = omp_get_num_threads(), t = omp_get_thread_num();
        const std::int64_t begin = rows * t / nt, end = rows * (t + 1) / nt;
        auto str = [&](std::int64_t j) {
            if (j >= g.n3) return;
            step.normal(j);
            if (j >= 1) step.shear(j);
        };
        if (begin < end) {
            step.vel(begin);
            if (end - 1 > begin) step.vel(end - 1);
        }
#pragma omp barrier
        for (std::int64_t k = begin + 1; k < end - 1; ++k) {
            step.vel(k);
            if (k - 1 >= begin) str(k - 1);
        }
        for (std::int64_t j = std::max(begin, end - 2); j < end; ++j) str(j);
    }
    return step.rs.total(g, want_sums, want_energy);
}

// Temporal blocking. The velocity rows of a step depend on the stress rows k - 1 .. k + 1 of the
// step before, the stress rows on the velocity rows j - 1 .. j + 1 of the same step: a cone of one
// row per half step. So the rows are split at `split` into two regions, one per thread, each
// swept by its thread over all the block's steps as a wave front that starts at the split and
// moves away from it (the upper region upwards, the lower downwards), the steps two rows apart.
// The only exchange is at the split, once per step: the lower region's first velocity row
// (split) of step s waits for the upper region's first iteration of step s - 1, the upper
// region's first iteration of step s for the lower region's first velocity row of step s
// (release / acquire counters). A wave front touches about 2 m rows of each field, which stay in
// cache: the fields are streamed from memory about once per block instead of once per step.
//
// Downward iteration k (rows >= split): velocity row k, normal stress row k - 1 (if k - 1 >=
// split) and shear row k - 1 (if k - 1 > split: shear row `split` belongs to the upper region).
// Upward iteration k (rows < split): velocity row k, normal row k, shear row k + 1. With one
// thread (or a small grid), a single downward region from row 0. Every row is updated with the
// same arithmetic as leapfrog_step and the sums are kept per row, so each step is leapfrog_step's
// bit for bit.
void leapfrog_block(const Layout& g, const Stiffness& c, double dt_over_h, double dt_over_rho_h,
                    std::span<const BlockStep> steps, std::span<double> t11, std::span<double> t33,
                    std::span<double> t13, std::span<double> v1, std::span<double> v3, RowHook hook,
                    std::span<double> row_sums, std::span<StepSums> sums, std::int64_t split) {
    const auto m = static_cast<std::int64_t>(steps.size());
    const std::int64_t rows = g.n3 + 1, per_step = row_sums_size(g);
    if (m > max_block_steps)
        throw std::invalid_argument("efit::leapfrog_block: more than max_block_steps steps");
    if (static_cast<std::int64_t>(sums.size()) < m || static_cast<std::int64_t>(row_sums.size()) < m * per_step)
        throw std::invalid_argument("efit::leapfrog_block: sums or row_sums too small for the steps");
    if (m == 0) return;
    const StressCoefficients q(c, dt_over_h);
    const Fields f{t11.data(), t33.data(), t13.data(), v1.data(), v3.data()};
    struct alignas(64) Counter {
        std::atomic<std::int64_t> done{0};  // the region's iterations of the step completed
    };
    Counter up_done[max_block_steps], down_done[max_block_steps];
    const bool parallel = g.n1 * g.n3 >= min_parallel_cells;
    auto pause = [] {
#if defined(__x86_64__)
        __builtin_ia32_pause();
#endif
    };
#pragma omp parallel if (parallel)
    {
        const std::int64_t nt = omp_get_num_threads(), t = omp_get_thread_num();
        const bool two = nt >= 2 && split >= 1 && split <= g.n3 - 2;
        const std::int64_t h = two ? split : 0;
        // Thread 0: the upper region (two regions) or everything; thread 1: the lower region.
        const int role = !two ? (t == 0 ? 1 : 0) : (t == 0 ? 2 : (t == 1 ? 1 : 0));  // 1 down, 2 up
        const std::int64_t len = role == 1 ? rows - h : h;
        for (std::int64_t p = 0; role != 0 && p < len + 2 * (m - 1); ++p) {
            for (std::int64_t s = 0; s < m; ++s) {
                const std::int64_t idx = p - 2 * s;
                if (idx < 0 || idx >= len) continue;
                const BlockStep& st = steps[static_cast<std::size_t>(s)];
                const StepRows step{g, q, dt_over_rho_h, st.top, f, st.want_sums, st.want_energy,
                                    {row_sums.data() + s * per_step, rows}};
                if (role == 1) {
                    const std::int64_t k = h + idx;
                    if (two && idx == 0 && s > 0)
                        while (up_done[s - 1].done.load(std::memory_order_acquire) < 1) pause();
                    step.vel(k);
                    if (hook.fn) hook.fn(hook.ctx, s, k);
                    if (k - 1 >= h) step.normal(k - 1);
                    if (k - 1 >= std::max<std::int64_t>(h + (two ? 1 : 0), 1)) step.shear(k - 1);
                    down_done[s].done.store(idx + 1, std::memory_order_release);
                } else {
                    const std::int64_t k = h - 1 - idx;
                    step.vel(k);
                    if (hook.fn) hook.fn(hook.ctx, s, k);
                    if (idx == 0)
                        while (down_done[s].done.load(std::memory_order_acquire) < 1) pause();
                    step.normal(k);
                    step.shear(k + 1);
                    up_done[s].done.store(idx + 1, std::memory_order_release);
                }
            }
        }
    }
    for (std::int64_t s = 0; s < m; ++s) {
        const BlockStep& st = steps[static_cast<std::size_t>(s)];
        sums[static_cast<std::size_t>(s)] =
            RowSumsView{row_sums.data() + s * per_step, rows}.total(g, st.want_sums, st.want_energy);
    }
}

void accumulate(double dt, std::span<const double> v, std::span<double> u) {
    const auto n = static_cast<std::int64_t>(v.size());
    const double* pv = v.data();
    double* pu = u.data();
#pragma omp parallel if (n >= min_parallel_cells)
    {
        const std::int64_t nt = omp_get_num_threads(), t = omp_get_thread_num();
        const std::int64_t b = n * t / nt, e = n * (t + 1) / nt;
        accumulate_range(dt, pv + b, pu + b, e - b);
    }
}

void accumulate_rows(double dt, std::span<const double> v, std::span<double> u, std::int64_t begin,
                     std::int64_t count) {
    accumulate_range(dt, v.data() + begin, u.data() + begin, count);
}

}  // namespace efit
