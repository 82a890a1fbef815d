// Throughput of the EFIT update (one leap-frog step: velocity kernel + stress kernel) on
// 1000 x 2000 cells, against the memory-bandwidth bound measured by a triad in the same process.
//
// Bytes per cell-update: the five fields (T11, T33, T13, v1, v3) are each read once and written
// once per step, 5 x 2 x 8 = 80 B; the neighbour rows a stencil needs stay in cache (a row is
// 16 kB), and in-place updates cause no write-allocate traffic. Flops per cell-update: 10 for the
// normal stresses, 5 for the shear stress, 5 + 5 for the velocities = 25 (the energy sums are
// off, as in the time loop on most steps).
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
    if (cache[threads] == 0.0) cache[threads] = wave::measure_triad_bandwidth(std::size_t{1} << 25, threads).bytes_per_s;
    return cache[threads];
}

void BM_efit_step(benchmark::State& state) {
    const int threads = static_cast<int>(state.range(0));
    const double triad = triad_bytes_per_s(threads);
    omp_set_num_threads(threads);
    const efit::Layout g{2000, 1000};
    const efit::Stiffness c{125.5e9, 8.0e9, 15.1e9, 6.5e9};
    const double rho = 1600.0, h = 0.05e-3, dt = 2.0e-9;
    std::vector<double> t11(static_cast<std::size_t>(g.normal_size())), t33(t11.size()),
        t13(static_cast<std::size_t>(g.shear_size())), v1(static_cast<std::size_t>(g.v1_size())),
        v3(static_cast<std::size_t>(g.v3_size()));
    // First touch by the threads that will use the pages (rows split as in the kernels).
    auto touch = [](std::vector<double>& f) {
        const auto n = static_cast<std::int64_t>(f.size());
#pragma omp parallel for schedule(static)
        for (std::int64_t i = 0; i < n; ++i) f[static_cast<std::size_t>(i)] = 1e-9 * static_cast<double>(i % 7);
    };
    touch(t11), touch(t33), touch(t13), touch(v1), touch(v3);
    for (auto _ : state) {
        (void)efit::update_velocity(g, dt / (rho * h), t11, t33, t13, efit::TopBoundary{}, v1, v3, false);
        (void)efit::update_stress(g, c, dt / h, v1, v3, t11, t33, t13, false);
        benchmark::ClobberMemory();
    }
    const double cells = static_cast<double>(g.n1 * g.n3);
    const double updates = cells * static_cast<double>(state.iterations());
    state.counters["updates_per_s"] = benchmark::Counter(updates, benchmark::Counter::kIsRate);
    state.counters["bytes_per_update"] = bytes_per_update;
    state.counters["flops_per_update"] = flops_per_update;
    state.counters["triad_bytes_per_s"] = triad;
    state.counters["bound_updates_per_s"] = triad / bytes_per_update;
    state.counters["threads"] = threads;
    // ratio = updates_per_s / bound; Google Benchmark finalises rates after the run, so the
    // ratio is written as a rate over the bound: (updates / bound) per second.
    state.counters["ratio"] =
        benchmark::Counter(updates / (triad / bytes_per_update), benchmark::Counter::kIsRate);
}

}  // namespace

BENCHMARK(BM_efit_step)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

BENCHMARK_MAIN();
