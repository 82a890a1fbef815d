// The face-aligned lattice's volume correction (kernels.hpp "face-aligned lattice"): for each
// particle with v_i < 1, (1 - v_i) times its own energy's share of each of its pair terms is taken
// off it and given to the neighbour (the share on j is minus the share on i), then its force is
// divided by v_i. A particle's share of a pair term is the pair term with the neighbour's class
// factor (variational) or its Y (lsmps) set to zero: the same pair functions as the passes.
// The face particles are O(n1 + n3) and each scatters to its neighbours, so a plain parallel loop
// would race: they are taken in two row strips in parallel (the upper half and the lower half,
// each without the particles within R of the middle row: their neighbours lie in their own half),
// then the few in the seam serially (for_each_face_particle). Rows, not columns: with columns the
// left strip's writes at the start of row k + 1 and the right strip's at the end of row k share cache
// lines (a 2-thread pass ran 1.6x slower than one thread). The partition does not depend on the
// thread count: every a_j gets its terms in the same order on any number of threads.
#include <algorithm>
#include <cstdlib>

#include "mps/kernels.hpp"
#include "pair_terms.hpp"

namespace wave::mps {

namespace {

// body(e) for every face particle e of fv: the strips [0, m - R) and [m + R, n3) of rows
// (m = n3 / 2, R the stencil's reach) in parallel, then the seam [m - R, m + R) in order. fv.index
// is ascending, so each strip is one contiguous range of it.
template <class Body>
void for_each_face_particle(const Stencil& st, const FaceVolumes& fv, Body&& body) {
    int R = 0;
    for (const Offset& o : st.offsets) R = std::max({R, std::abs(o.di), std::abs(o.dk)});
    const std::int64_t m = st.n3 / 2;
    auto first_at_row = [&](std::int64_t k) {  // the first entry at or after row k
        return static_cast<std::size_t>(std::lower_bound(fv.index.begin(), fv.index.end(), k * st.n1) -
                                        fv.index.begin());
    };
    const std::size_t b[4] = {0, first_at_row(std::max<std::int64_t>(0, m - R)), first_at_row(m + R),
                              fv.index.size()};
#pragma omp parallel for schedule(static, 1)
    for (int sp = 0; sp < 2; ++sp)
        for (std::size_t e = b[2 * sp]; e < b[2 * sp + 1]; ++e) body(e);
    for (std::size_t e = b[1]; e < b[2]; ++e) body(e);
}

// body(o, j) for each offset o of particle p whose neighbour j exists.
template <class Body>
void for_each_neighbour(const Stencil& st, std::int64_t p, Body&& body) {
    const std::int64_t i = p % st.n1, k = p / st.n1;
    for (const Offset& o : st.offsets) {
        const std::int64_t ii = i + o.di, kk = k + o.dk;
        if (ii < 0 || ii >= st.n1 || kk < 0 || kk >= st.n3) continue;
        body(o, kk * st.n1 + ii);
    }
}

void divide_by_volume(const FaceVolumes& fv, std::span<double> a1, std::span<double> a3) {
    for (std::size_t e = 0; e < fv.index.size(); ++e) {
        a1[fv.index[e]] *= fv.inv_v[e];
        a3[fv.index[e]] *= fv.inv_v[e];
    }
}

}  // namespace

void variational_face_volumes(const Stencil& st, const VariationalParams& vp, const VariationalGeometry& g,
                              const FaceVolumes& fv, std::span<const double> u1, std::span<const double> u3,
                              std::span<const double> y11, std::span<const double> y13,
                              std::span<const double> y31, std::span<const double> y33, std::span<double> a1,
                              std::span<double> a3) {
    const detail::StabilisationRates c(vp);  // 2c / rho of each pair's axis, as variational_force_stencil's
    for_each_face_particle(st, fv, [&](std::size_t e) {
        const std::int64_t p = fv.index[e];
        double f1 = 0.0, f3 = 0.0;
        for_each_neighbour(st, p, [&](const Offset& o, std::int64_t j) {
            const double s = fv.deficit[e] * (o.banded ? g.cls[p] : 1.0);
            double s1 = 0.0, s3 = 0.0;
            detail::variational_force_pair(s, 0.0, u1[j] - u1[p], u3[j] - u3[p], o.wl * o.dx, o.wl * o.dz,
                                           o.wl * c.c1(o.dz), o.wl * c.c3(o.dz), y11[p], y13[p], y31[p], y33[p],
                                           y11[j], y13[j], y31[j], y33[j], s1, s3);
            f1 += s1, f3 += s3;
            a1[j] += s1, a3[j] += s3;
        });
        a1[p] -= f1;
        a3[p] -= f3;
    });
    divide_by_volume(fv, a1, a3);
}

void lsmps_face_volumes(const Stencil& st, const VariationalParams& vp, const LsmpsGeometry& lg,
                        const FaceVolumes& fv, std::span<const double> u1, std::span<const double> u3,
                        std::span<const double> y, std::span<double> a1, std::span<double> a3) {
    const auto n = static_cast<std::int64_t>(u1.size());
    const double c2 = vp.two_c * vp.inv_rho, il = 1.0 / lg.l0;  // the particle's half of lsmps's 4c / rho
    const double none[10] = {};
    for_each_face_particle(st, fv, [&](std::size_t e) {
        const std::int64_t p = fv.index[e];
        double yk[10];
        for (int b = 0; b < 10; ++b) yk[b] = y[b * n + p];
        double f1 = 0.0, f3 = 0.0;
        for_each_neighbour(st, p, [&](const Offset& o, std::int64_t j) {
            const double dx = o.dx, dz = o.dz;
            double s1 = 0.0, s3 = 0.0;
            detail::lsmps_force_pair(fv.deficit[e] * o.wl, dx, dz, 0.5 * dx * dx * il, dx * dz * il, 0.5 * dz * dz * il,
                                     c2, u1[j] - u1[p], u3[j] - u3[p], yk, none, s1, s3);
            f1 += s1, f3 += s3;
            a1[j] += s1, a3[j] += s3;
        });
        a1[p] -= f1;
        a3[p] -= f3;
    });
    divide_by_volume(fv, a1, a3);
}

}  // namespace wave::mps
