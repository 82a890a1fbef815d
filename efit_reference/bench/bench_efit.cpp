// Throughput of the EFIT update (one leap-frog step: velocity kernel + stress kernel) on
// 1000 x 2000 cells, against the memory-bandwidth bound measured by a triad in the same process.
//
// Bytes per cell-update actually needed: the five fields (T11, T33, T13, v1, v3) each read once
// and written once per step, 5 x 2 x 8 = 80 B; the neighbour rows a stencil needs stay in cache
// (a row is 16 kB), and in-place updates cause no write-allocate traffic. The fused sweep
// (efit::leapfrog_step, what the solver runs) streams exactly that; the two separate kernels
// (BM_efit_two_kernels, for comparison) move 120 B: the velocity half also reads the three
// stresses and the stress half the two velocities. Flops per cell-update: 10 for the normal
// stresses, 5 for the shear stress, 5 + 5 for the velocities = 25 (the energy sums are off, as in
// the time loop on most steps). The bound is the tighter of bandwidth / 80 B and peak flops / 25;
// at 25 flops per 80 B the bandwidth bound is the tighter one on any current CPU.
//
// BM_efit_block is what the solver runs: blocks of 16 steps (efit::leapfrog_block, temporal
// blocking: two wave fronts moving away from the middle row, one per thread), which stream the
// fields from memory about once per block; its ratio to the same 80 B bound can exceed 1.
#include <benchmark/benchmark.h>
#include <omp.h>

#include <vector>

#include "efit/kernels.hpp"
#include "wave/bandwidth.hpp"

namespace {

constexpr double bytes_per_update = 80.0;
constexpr double flops_per_update = 25.0;

double triad_bytes_per_s(int threads) {
    // Measured once per thread count, in this process, before the kernel runs.
    static double cache[3] = {0.0, 0.0, 0.0};
    if (cache[threads] == 0.0)
        cache[threads] = wave::measure_triad_bandwidth(std::size_t{1} << 25, threads).bytes_per_s;
    return cache[threads];
}

struct Grid {
    efit::Layout g{2000, 1000};
    std::vector<double> t11, t33, t13, v1, v3;
    Grid()
        : t11(static_cast<std::size_t>(g.normal_size())), t33(t11.size()),
          t13(static_cast<std::size_t>(g.shear_size())), v1(static_cast<std::size_t>(g.v1_size())),
          v3(static_cast<std::size_t>(g.v3_size())) {
        // First touch by the threads that will use the pages.
        for (auto* f : {&t11, &t33, &t13, &v1, &v3}) {
            const auto n = static_cast<std::int64_t>(f->size());
            double* p = f->data();
#pragma omp parallel for schedule(static)
            for (std::int64_t i = 0; i < n; ++i) p[i] = 1e-9 * static_cast<double>(i % 7);
        }
    }
};

const efit::Stiffness cfrp{125.5e9, 8.0e9, 15.1e9, 6.5e9};
constexpr double rho = 1600.0, h = 0.05e-3, dt = 2.0e-9;

void set_counters(benchmark::State& state, const efit::Layout& g, double triad, int threads) {
    const double updates = static_cast<double>(g.n1 * g.n3) * static_cast<double>(state.iterations());
    const double bound = triad / bytes_per_update;
    state.counters["updates_per_s"] = benchmark::Counter(updates, benchmark::Counter::kIsRate);
    state.counters["bytes_per_update"] = bytes_per_update;
    state.counters["flops_per_update"] = flops_per_update;
    state.counters["triad_bytes_per_s"] = triad;
    state.counters["bound_updates_per_s"] = bound;
    state.counters["threads"] = threads;
    // ratio = updates_per_s / bound_updates_per_s, written as a rate (updates / bound per second)
    // because Google Benchmark divides rates by the elapsed time only when it finalises them.
    state.counters["ratio"] = benchmark::Counter(updates / bound, benchmark::Counter::kIsRate);
}

// The solver's time step: the fused sweep.
void BM_efit_step(benchmark::State& state) {
    const int threads = static_cast<int>(state.range(0));
    const double triad = triad_bytes_per_s(threads);
    omp_set_num_threads(threads);
    Grid f;
    for (auto _ : state) {
        (void)efit::leapfrog_step(f.g, cfrp, dt / h, dt / (rho * h), efit::TopBoundary{}, f.t11, f.t33,
                                  f.t13, f.v1, f.v3, false, false);
        benchmark::ClobberMemory();
    }
    set_counters(state, f.g, triad, threads);
}

// Blocks of `steps` steps, temporal blocking (what the solver runs, efit_solver --time-block).
void BM_efit_block(benchmark::State& state) {
    const auto steps = static_cast<std::size_t>(state.range(0));
    const int threads = static_cast<int>(state.range(1));
    const double triad = triad_bytes_per_s(threads);
    omp_set_num_threads(threads);
    Grid f;
    const std::vector<efit::BlockStep> block(steps);
    std::vector<efit::StepSums> sums(steps);
    std::vector<double> row_sums(steps * static_cast<std::size_t>(efit::row_sums_size(f.g)));
    for (auto _ : state) {
        efit::leapfrog_block(f.g, cfrp, dt / h, dt / (rho * h), block, f.t11, f.t33, f.t13, f.v1, f.v3,
                             efit::RowHook{}, row_sums, sums, f.g.n3 / 2);
        benchmark::ClobberMemory();
    }
    set_counters(state, f.g, triad, threads);
    // One iteration is `steps` steps.
    const double updates = static_cast<double>(f.g.n1 * f.g.n3) * static_cast<double>(state.iterations()) *
                           static_cast<double>(steps);
    state.counters["updates_per_s"] = benchmark::Counter(updates, benchmark::Counter::kIsRate);
    state.counters["ratio"] = benchmark::Counter(updates / (triad / bytes_per_update), benchmark::Counter::kIsRate);
}

// The same step as two separate kernels (velocity, then stress), for comparison.
void BM_efit_two_kernels(benchmark::State& state) {
    const int threads = static_cast<int>(state.range(0));
    const double triad = triad_bytes_per_s(threads);
    omp_set_num_threads(threads);
    Grid f;
    for (auto _ : state) {
        (void)efit::update_velocity(f.g, dt / (rho * h), f.t11, f.t33, f.t13, efit::TopBoundary{}, f.v1,
                                    f.v3, false);
        (void)efit::update_stress(f.g, cfrp, dt / h, f.v1, f.v3, f.t11, f.t33, f.t13, false);
        benchmark::ClobberMemory();
    }
    set_counters(state, f.g, triad, threads);
}

}  // namespace

BENCHMARK(BM_efit_step)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_efit_block)
    ->ArgNames({"steps", ""})
    ->Args({16, 1})
    ->Args({16, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(2.0);
BENCHMARK(BM_efit_two_kernels)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

BENCHMARK_MAIN();
