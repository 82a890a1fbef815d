// The stencil plans and shape tables shared by every operator family's stencil passes
// (seed_kernels.cpp, variational_kernels.cpp, lsmps_kernels.cpp). Each pass visits a particle once
// and sums its pairs in registers: on the rows and columns where every offset of the stencil exists
// (all but R rows and columns at each face) a vectorised loop over the row with the offsets as an
// inner loop; elsewhere (the "edge") the same pair terms with each offset checked for existence.
// The offsets are grouped by kind (Plan): the axis pairs have a zero component of r0, passed to the
// pair terms as the compile-time zero `Zero` (pair_terms.hpp), so its terms vanish at compile time
// (the same arithmetic: they would add +-0).
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include "mps/kernels.hpp"
#include "pair_terms.hpp"

// Each row function is compiled for three instruction sets and picked at run time by the CPU (GCC
// function multi-versioning): the build stays portable (x86-64 baseline, SSE2) and an AVX2/FMA or
// AVX-512 machine runs its wider vectors. FMA contraction makes the last bits differ between CPUs
// (the regression tier is far above). An attribute, not code: a macro only because the attribute
// exists on GCC/x86-64 alone.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define WAVE_MPS_CLONES __attribute__((target_clones("default", "arch=x86-64-v3", "arch=x86-64-v4")))
#else
#define WAVE_MPS_CLONES
#endif

namespace wave::mps::detail {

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

inline Plan make_plan(const Stencil& st) {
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
// particles away from the side faces (all of `pl` on the rows R <= k < n3 - R). The seed's passes
// only (no banded offsets).
inline Plan row_plan(const Plan& pl, std::int64_t k, std::int64_t n3) {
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

// Row k in three parts: `body(k, i_begin, i_end, plan)` with plan = nullptr on the R columns next
// to each side face (every offset checked there), else the row's plan, every offset of which exists
// on columns R <= i < n1 - R (the full plan itself on the rows R <= k < n3 - R). row_cols: only the
// columns [c0, c1) of it (each part intersected with them; the band of a face the composite stencil
// leaves to the passes, kernels.hpp CompositeStencil); row_parts: the whole row.
template <class Body>
[[gnu::always_inline]] inline void row_cols(const Stencil& st, const Plan& pl, std::int64_t k, std::int64_t c0,
                                            std::int64_t c1, Body&& body) {
    const std::int64_t n1 = st.n1, n3 = st.n3, R = pl.R;
    if (n1 <= 2 * R) {
        if (c0 < c1) body(k, c0, c1, static_cast<const Plan*>(nullptr));
        return;
    }
    auto part = [&](std::int64_t b, std::int64_t e, const Plan* p) {
        b = std::max(b, c0), e = std::min(e, c1);
        if (b < e) body(k, b, e, p);
    };
    part(0, R, nullptr);
    if (c0 < n1 - R && c1 > R) {
        if (k < R || k >= n3 - R) {
            const Plan rp = row_plan(pl, k, n3);
            part(R, n1 - R, &rp);
        } else {
            part(R, n1 - R, &pl);
        }
    }
    part(n1 - R, n1, nullptr);
}

template <class Body>
[[gnu::always_inline]] inline void row_parts(const Stencil& st, const Plan& pl, std::int64_t k, Body&& body) {
    row_cols(st, pl, k, 0, st.n1, body);
}

// Every row in its three parts (row_parts), the rows shared among the OpenMP threads: an unfused
// pass over the whole lattice.
template <class Body>
void for_each_row(const Stencil& st, const Plan& pl, Body&& body) {
#pragma omp parallel for schedule(static)
    for (std::int64_t k = 0; k < st.n3; ++k) row_parts(st, pl, k, body);
}

// How a pass visits the rows: all of them, shared among the threads (the unfused passes), or the
// rows [kb, ke) on the calling thread (a tile of the fused passes).
struct AllRows {
    template <class Body>
    void operator()(const Stencil& st, const Plan& pl, Body&& body) const {
        for_each_row(st, pl, body);
    }
};
struct RowRange {
    std::int64_t kb, ke;
    template <class Body>
    void operator()(const Stencil& st, const Plan& pl, Body&& body) const {
        for (std::int64_t k = kb; k < ke; ++k) row_parts(st, pl, k, body);
    }
};

// The fused passes' tile buffers hold an intermediate on a window of rows, `fields` arrays of
// `cap` rows each (index = particle index - first row x n1). The next tile's window [kb, ke) of
// the same thread overlaps the last one's [hb, he) by the halo: those rows are moved to the front
// instead of computed again (the same values: each is one particle's sum). Returns the first row
// still to compute; the window becomes [kb, ke).
inline std::int64_t slide_window(double* buf, int fields, std::int64_t cap, std::int64_t n1, std::int64_t& hb,
                                 std::int64_t& he, std::int64_t kb, std::int64_t ke) {
    std::int64_t from = kb;
    if (hb <= kb && kb < he) {
        const std::size_t bytes = static_cast<std::size_t>((he - kb) * n1) * sizeof(double);
        for (int f = 0; f < fields; ++f) {
            double* a = buf + f * cap * n1;
            std::memmove(a, a + (kb - hb) * n1, bytes);
        }
        from = he;
    }
    hb = kb, he = ke;
    return from;
}

// The contiguous block of [0, count) that thread t of nt takes (as schedule(static)), so that its
// tiles follow each other and each slides its window.
inline void thread_block(std::int64_t count, int t, int nt, std::int64_t& b, std::int64_t& e) {
    b = count * t / nt, e = count * (t + 1) / nt;
}

inline bool exists(const Stencil& st, const Plan& pl, int o, std::int64_t i, std::int64_t k) {
    const std::int64_t ii = i + pl.di[o], kk = k + pl.dk[o];
    return ii >= 0 && ii < st.n1 && kk >= 0 && kk < st.n3;
}

// ---------------------------------------------------------------------------------------------
// Stencil shapes fixed at compile time: the group counts of a plan (Plan::nx, nz, nd and their
// banded bx, bz, bd). A row function instantiated for a shape has constant offset loops that
// unroll, with the offsets' constants in registers; Shape{} (all zero) takes the counts from the
// plan (any other stencil).
struct Shape {
    int nx = 0, nz = 0, nd = 0;
    int bx = 0, bz = 0, bd = 0;
    [[nodiscard]] constexpr bool fixed() const { return nx > 0; }
    [[nodiscard]] constexpr bool matches(const Plan& pl) const {
        return nx == pl.nx && nz == pl.nz && nd == pl.nd && bx == pl.bx && bz == pl.bz && bd == pl.bd;
    }
};

// The seed's and lsmps's lattice stencils: re = 2.1 on the full rows (4, 4, 4) and on the rows next
// to the top and bottom faces (4, 2, 2 / 4, 3, 4); re = 3.1 (6, 6, 16).
inline constexpr Shape kLatticeShapes[] = {{4, 4, 4}, {4, 2, 2}, {4, 3, 4}, {6, 6, 16}};
// The variational variants: corrected at re = 2.1 (4, 4, 4, no banded offset); drp (4, 4, 0 with
// the two long offsets of each axis banded).
inline constexpr Shape kVariationalShapes[] = {{4, 4, 4, 0, 0, 0}, {4, 4, 0, 2, 2, 0}};

// Calls row.template operator()<S>() with the first shape S of `table` that matches `pl`, else with
// Shape{}. Always inlined, so the instantiation is compiled into the (multi-versioned) caller.
template <const auto& table, std::size_t I = 0, class Row>
[[gnu::always_inline]] inline void with_shape(const Plan& pl, Row&& row) {
    if constexpr (I == std::size(table)) {
        row.template operator()<Shape{}>();
    } else {
        if (table[I].matches(pl)) row.template operator()<table[I]>();
        else with_shape<table, I + 1>(pl, row);
    }
}

// The kinds of pair by which a plan groups its offsets, as types: along x1 (dz = 0, passed as Zero),
// along x3 (dx = 0) or diagonal; ordinary or banded.
struct AlongX {
    static constexpr bool has_x = true, has_z = false;
};
struct AlongZ {
    static constexpr bool has_x = false, has_z = true;
};
struct Diagonal {
    static constexpr bool has_x = true, has_z = true;
};
struct Ordinary {
    static constexpr bool banded = false;
};
struct Banded {
    static constexpr bool banded = true;
};

// A pair's component of kind K: v, or the compile-time zero when r0 has no such component.
template <class K>
[[gnu::always_inline]] inline auto x_part(K, double v) {
    if constexpr (K::has_x) return v;
    else return Zero{};
}
template <class K>
[[gnu::always_inline]] inline auto z_part(K, double v) {
    if constexpr (K::has_z) return v;
    else return Zero{};
}

// The offsets of a full-stencil plan of shape S in plan order, each group as its own loop:
// pair(o, kind, class) with kind AlongX / AlongZ / Diagonal and class Ordinary / Banded. The loops
// have constant trip counts for a fixed S and unroll completely.
template <Shape S, class Pair>
[[gnu::always_inline]] inline void for_each_offset(const Plan& pl, Pair&& pair) {
    const int xb = S.fixed() ? S.nx - S.bx : pl.nx - pl.bx;  // group x: [0, xb) ordinary, [xb, nx) banded
    const int nx = S.fixed() ? S.nx : pl.nx;
    const int zb = S.fixed() ? S.nx + S.nz - S.bz : pl.nx + pl.nz - pl.bz;
    const int nxz = S.fixed() ? S.nx + S.nz : pl.nx + pl.nz;
    const int db = S.fixed() ? S.nx + S.nz + S.nd - S.bd : pl.nx + pl.nz + pl.nd - pl.bd;
    const int nall = S.fixed() ? S.nx + S.nz + S.nd : pl.nx + pl.nz + pl.nd;
#pragma GCC unroll 32
    for (int o = 0; o < xb; ++o) pair(o, AlongX{}, Ordinary{});
#pragma GCC unroll 32
    for (int o = xb; o < nx; ++o) pair(o, AlongX{}, Banded{});
#pragma GCC unroll 32
    for (int o = nx; o < zb; ++o) pair(o, AlongZ{}, Ordinary{});
#pragma GCC unroll 32
    for (int o = zb; o < nxz; ++o) pair(o, AlongZ{}, Banded{});
#pragma GCC unroll 32
    for (int o = nxz; o < db; ++o) pair(o, Diagonal{}, Ordinary{});
#pragma GCC unroll 32
    for (int o = db; o < nall; ++o) pair(o, Diagonal{}, Banded{});
}

// Whether a plan of shape S has banded offsets at all.
template <Shape S>
[[nodiscard]] inline bool any_banded(const Plan& pl) {
    return S.fixed() ? S.bx + S.bz + S.bd > 0 : pl.bx + pl.bz + pl.bd > 0;
}

}  // namespace wave::mps::detail
