// One full MPS step (three neighbour passes + the symplectic Euler update) on 1000 x 500
// particles -- the steel scene at l0 = 0.1 mm -- for both neighbour paths and 1 and 2 threads,
// with a STREAM-like triad measured in the same run for the bandwidth bound.
//
// What is counted (per particle-step, polar rotation, re = 2.1 l0: 12 neighbours):
//  bytes: each array streamed once per pass that touches it, neighbours' values from cache
//    pass 1 (rotation)      read u1 u3 (+ A^-1: 3)             write cm1 sn     ->  56 B
//    pass 2 (strain/stress) read u1 u3 cm1 sn                  write P1 P3      ->  48 B
//    pass 3 (acceleration)  read u1 u3 cm1 sn P1 P3            write a1 a3      ->  64 B
//    update                 read a1 a3 v1 v3 u1 u3             write v1 v3 u1 u3 -> 80 B
//    = 248 B (+ the list path's CSR: 3 passes x 12 x (4 B index + 4 x 8 B constants)).
//  flops executed (add, sub, mul each 1, FMA 2), stencil path, per particle-step:
//    rotation      8 axis pairs x 6 (their zero component's terms skipped) + 4 x 10 =  88
//    stress         8 axis pairs x 7 (one component) + 4 diagonal pairs x 18       = 128
//    acceleration   8 axis pairs x 17 + 4 diagonal pairs x 24                      = 232
//    finalisations (polar arguments, sqrt, 3 divisions, scaling, update + sums)     ~  47
//    = 495 (the list path executes the general pair formula on all 12: ~647).
//
// The variational variants (stencil path; kernels.hpp V1-V5, L1-L2), counted the same way:
//  corrected (12 offsets, two passes, each particle's pairs summed in registers like the seed's):
//    bytes  pass 1 read u1 u3 B (3) write Y (4) 72 + pass 2 read u1 u3 Y (4) write a1 a3 64
//           + update 80                                                               = 216 B
//    flops  pass 1 8 axis pairs x 6 (zero component skipped) + 4 diagonal x 10 = 88;
//           finalisation (G = M B 12, Green-Lagrange 16, S 8, P 16, Y 24) 76;
//           pass 2 8 axis pairs x 12 + 4 diagonal x 18 = 168; update 16                 = 348
//  drp (8 axis offsets, 4 of them banded by the class array):
//    bytes  216 + the class array in both passes 16                                   = 232 B
//    flops  pass 1 4 x 6 + 4 banded x 8 (cls_i du) = 56; finalisation 76; pass 2 4 x 12
//           + 4 banded x 16 (cls_j Y_j, cls_i + cls_j) + 4 (cls_i Y_i once) = 116; update 16 = 264
//  lsmps (12 offsets, second-order fit, 10 Y arrays):
//    bytes  pass 1 read u1 u3 type (4 B) write Y (10) 100 + pass 2 read u1 u3 Y (10) write a1 a3
//           112 + update 80                                                           = 292 B
//    flops  pass 1 (du once per pair, then axis pairs 2 basis terms, diagonal 5, x 2 components
//           x FMA) 8 x 10 + 4 x 22 = 168; finalisation (C = rhs M^-1 100, strain/stress 40, Y 60)
//           200; pass 2 8 axis pairs x 20 (2 basis terms) + 4 diagonal x 38 = 312; update 16 = 696
//
// fused:1 (kernels.hpp "Fused passes", what the solver runs): Operator::step, the passes in tiles of
// T = kDefaultTileRows rows whose intermediates stay in a per-thread buffer (each thread's tiles
// consecutive, the halo rows shared with the previous tile slid to the buffer's front, not computed
// again), the update fused into the force (u^{n+1} into a second array, swapped each step). Counted
// the same way: each array from memory once per step; u's halo rows, cls and the buffers from cache
// (a tile's window, ~(T + 4R) rows x 1000 x (16 B u + 32 B Y + ...), fits L2 / L3):
//  seed       read u1 u3 A^-1 (3) v1 v3, write v1 v3 un1 un3 (rotation, stress in the tile) =  88 B
//  corrected  read u1 u3 B (3) v1 v3, write v1 v3 un1 un3                              =  88 B
//  drp        the same + the class array                                                =  96 B
//  lsmps      read u1 u3 type (4 B) v1 v3, write v1 v3 un1 un3                          =  68 B
//  flops      as unfused (no pass is computed twice); the slide moves 2R (seed: 4R and 2R) rows of
//             the buffer per tile, in cache (no flops).
// composite:1 (ModelSettings::composite, the solver's default for corrected and drp: kernels.hpp
// CompositeStencil): the fused step with the interior's a from one composite stencil over u (no Y),
// the band of 2R next to the faces by the passes. Counted the same way on the interior:
//  bytes  read u1 u3 v1 v3, write v1 v3 un1 un3                                        =  64 B
//  flops  drp (33 points: the centre, 8 axis pairs, 4 odd off-axis orbits of 4 points)
//         2 + 8 x (2 adds + 2 FMA) + 4 x (6 adds + 2 FMA) = 90; update 16              = 106
//         corrected (41 points: 8 axis pairs, 6 off-axis orbits with even and odd parts)
//         2 + 8 x 6 + 6 x (8 adds + 4 FMA) = 146; update 16                            = 162
// The ratio to the bandwidth bound is taken against the fused passes' traffic (96 and 88 B, issue
// #34: a kernel that moves less can pass 1); bytes_per_particle_step states the composite's own.
// Not in these counts (nor in the unfused ones): the write-allocate reads of arrays written without
// being read first (unfused: Y 4 + a 2 = +48 B, the seed's cm1 sn P1 P3 a1 a3 +48 B, lsmps's Y 10 + a 2
// = +96 B; fused: un 2 = +16 B), and the band of particles within R + 1 of a face that the fused step
// updates in a second, indexed loop (~1.8 % of
// 1000 x 500). The counter bytes_with_write_allocate adds the former.
#include <benchmark/benchmark.h>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "mps/model.hpp"
#include "wave/bandwidth.hpp"

namespace {

using namespace wave::mps;

constexpr double bytes_stencil = 248.0;
constexpr double flops_stencil = 495.0;
constexpr double flops_list = 647.0;
// Assumed peak per core at the 2.1 GHz nominal clock, by the instruction set the seed's stencil
// kernels run on this CPU (they are compiled for three and picked at run time, mps/src/stencil_plan.hpp):
// AVX-512 with two FMA units 32 double flop/cycle, AVX2 + FMA 16, the SSE2 baseline 8 (2 lanes x
// (2 multiply + 2 add pipes)). The variants' stencil passes are compiled the same way; the list
// path's kernels are baseline code; the harness (verification/bench.py) states both peaks.
const double peak_flops_per_core = [] {
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx512f")) return 2.1e9 * 32.0;
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return 2.1e9 * 16.0;
    return 2.1e9 * 8.0;
}();

struct VariantCounts {
    Variant v;
    double bytes, flops;              // unfused
    double write_allocate;            // unfused: the arrays written without being read first
    double fused_bytes, fused_flops;  // fused (0: the variant has no fused step)
    double fused_write_allocate;
    double composite_bytes, composite_flops;  // 0: no composite stencil
};
constexpr VariantCounts kVariantCounts[] = {
    {Variant::seed, bytes_stencil, flops_stencil, 48.0, 88.0, flops_stencil, 16.0, 0.0, 0.0},
    {Variant::corrected, 216.0, 348.0, 48.0, 88.0, 348.0, 16.0, 64.0, 162.0},
    {Variant::drp, 232.0, 264.0, 48.0, 96.0, 264.0, 16.0, 64.0, 106.0},
    {Variant::lsmps, 292.0, 696.0, 96.0, 68.0, 696.0, 16.0, 0.0, 0.0}};

ModelSettings steel(NeighbourPath path, Variant v = Variant::seed, bool fused = false, bool composite = false) {
    ModelSettings s;
    s.n1 = 1000, s.n3 = 500, s.l0 = 1e-4, s.re_over_l0 = 2.1, s.path = path, s.variant = v, s.fused = fused;
    s.composite = composite;
    // The fused passes' tile height (default kDefaultTileRows): BENCH_MPS_TILE_ROWS to try others.
    if (const char* e = std::getenv("BENCH_MPS_TILE_ROWS")) s.tile_rows = std::atoll(e);
    s.material = wave::Material{7850.0, 282.7e9, 121.1e9, 282.7e9, 80.8e9};
    return s;
}

double triad_bandwidth(int threads) {
    static double bw[3] = {0.0, 0.0, 0.0};
    if (bw[threads] == 0.0) bw[threads] = wave::measure_triad_bandwidth(std::size_t{1} << 25, threads).bytes_per_s;
    return bw[threads];
}

void bm_step(benchmark::State& state) {
    const auto path = state.range(0) == 0 ? NeighbourPath::stencil : NeighbourPath::list;
    const int threads = static_cast<int>(state.range(1));
    const VariantCounts vc = kVariantCounts[state.range(2)];
    const bool fused = state.range(3) != 0;
    const bool composite = state.range(4) != 0;
    if (vc.v != Variant::seed && path == NeighbourPath::list) {
        state.SkipWithError("the variants run on the stencil path only");
        return;
    }
    if (fused && (vc.fused_bytes == 0.0 || path == NeighbourPath::list)) {
        state.SkipWithError("no fused step for this variant and path");
        return;
    }
    if (composite && (vc.composite_bytes == 0.0 || !fused)) {
        state.SkipWithError("no composite stencil for this variant (or unfused)");
        return;
    }
    omp_set_num_threads(threads);
    Operator op(steel(path, vc.v, fused, composite));
    if (composite != (op.variational_composite() != nullptr)) {
        state.SkipWithError("the operator did not build the composite stencil it was asked for");
        return;
    }
    const auto n = static_cast<std::size_t>(op.size());
    std::vector<double> u1(n), u3(n), v1(n, 0.0), v3(n, 0.0), a1(n), a3(n), un1(n), un3(n);
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> d(-1e-10, 1e-10);
    for (std::size_t p = 0; p < n; ++p) u1[p] = d(rng), u3[p] = d(rng);
    const double dt = 1e-12;  // tiny: the state stays a small perturbation over all iterations
    const auto t0 = std::chrono::steady_clock::now();
    for (auto _ : state) {
        if (fused) {  // the solver's step: passes and update fused, u^{n+1} into the other array
            auto s = op.step(dt, u1, u3, v1, v3, un1, un3, a1, a3);
            u1.swap(un1), u3.swap(un3);
            benchmark::DoNotOptimize(s);
        } else {  // the unfused passes, then the update over the arrays
            op.acceleration(u1, u3, a1, a3);
            auto s = symplectic_euler(dt, a1, a3, v1, v3, u1, u3);
            benchmark::DoNotOptimize(s);
        }
    }
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double bw = triad_bandwidth(threads);
    const double pairs = static_cast<double>(op.n_pairs()) / static_cast<double>(n);
    // The bound's traffic: the fused passes' even for the composite stencil (above).
    const double bytes = (fused ? vc.fused_bytes : vc.bytes) + (path == NeighbourPath::list ? 3.0 * pairs * 36.0 : 0.0);
    const double own_bytes = composite ? vc.composite_bytes : bytes;
    state.counters["bytes_with_write_allocate"] = own_bytes + (fused ? vc.fused_write_allocate : vc.write_allocate);
    const double steps = static_cast<double>(state.iterations()) * static_cast<double>(n);
    state.counters["particle_steps_per_s"] = benchmark::Counter(steps, benchmark::Counter::kIsRate);
    state.counters["bytes_per_particle_step"] = own_bytes;
    state.counters["bound_bytes_per_particle_step"] = bytes;
    const double flops = path == NeighbourPath::list ? flops_list
                         : composite                  ? vc.composite_flops
                         : fused                      ? vc.fused_flops
                                                      : vc.flops;
    state.counters["flops_per_particle_step"] = flops;
    // The suite's common counter names (verification/bench.py).
    state.counters["updates_per_s"] = benchmark::Counter(steps, benchmark::Counter::kIsRate);
    state.counters["bytes_per_update"] = bytes;  // the bound's (the harness's ratio): fixed, as above
    state.counters["flops_per_update"] = flops;
    state.counters["triad_bytes_per_s"] = bw;
    state.counters["triad_GBps"] = bw / 1e9;
    state.counters["bound_bw_particle_steps_per_s"] = bw / bytes;
    state.counters["bound_flops_particle_steps_per_s"] = threads * peak_flops_per_core / flops;
    state.counters["peak_gflops_assumed"] = threads * peak_flops_per_core / 1e9;
    state.counters["threads"] = threads;
    const double bound = std::min(bw / bytes, threads * peak_flops_per_core / flops);
    state.counters["ratio_to_bound"] = steps / secs / bound;
    state.SetLabel(std::string(path == NeighbourPath::stencil ? "stencil" : "list") + " " + to_string(vc.v) +
                   (fused ? " fused" : "") + (composite ? " composite" : ""));
}

}  // namespace

// variant: 0 seed, 1 corrected, 2 drp, 3 lsmps (kVariantCounts); the variants on the stencil path;
// fused: 0 the unfused passes + update, 1 Operator::step with the fused passes; composite: 1 the
// fused step with the interior's composite stencil (corrected, drp: what the solver runs), 0 without.
BENCHMARK(bm_step)->ArgsProduct({{0, 1}, {1, 2}, {0}, {0}, {0}})
    ->ArgNames({"list", "threads", "variant", "fused", "composite"})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(bm_step)->ArgsProduct({{0}, {1, 2}, {1, 2, 3}, {0}, {0}})
    ->ArgNames({"list", "threads", "variant", "fused", "composite"})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(bm_step)->ArgsProduct({{0}, {1, 2}, {0, 1, 2, 3}, {1}, {0}})
    ->ArgNames({"list", "threads", "variant", "fused", "composite"})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(bm_step)->ArgsProduct({{0}, {1, 2}, {1, 2}, {1}, {1}})
    ->ArgNames({"list", "threads", "variant", "fused", "composite"})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

BENCHMARK_MAIN();
