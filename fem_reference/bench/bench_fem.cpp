// DoF-updates/s of one central-difference step of the FEM reference (formulation.md §4), for
// p = 2 and 4 at about 1 M DoFs, 1 and 2 threads, matrix-free and assembled sparse stiffness.
// Counters: dof_updates_per_s (rate), n_dofs, threads, degree. Run with --benchmark_format=json.
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <memory>
#include <tuple>

#include "fem/fem_reference.hpp"
#include "wave/scene.hpp"

namespace {

// The steel plate's material and geometry, with the cell size chosen for ~1 M DoFs at degree p:
// 2 (n1 p + 1)(n3 p + 1) with n1 = 2 n3 on a 100 x 50 mm plate.
wave::Scene bench_scene(int degree) {
    wave::Scene s = wave::parse_scene_file(std::string(WAVE_SOURCE_DIR) + "/scenes/steel_plate.toml");
    const double cells_x3 = std::sqrt(1.0e6 / (4.0 * degree * degree));  // n3 for 1 M DoFs
    // A cell size that tiles the plate and the patch (edges at 47.5 and 52.5 mm): 2.5 mm / k.
    const int k = static_cast<int>(std::lround(cells_x3 / 20.0));
    s.fem.degree = degree;
    s.fem.cell_size = 2.5e-3 / k;
    return s;
}

void BM_fem_step(benchmark::State& state) {
    const int degree = static_cast<int>(state.range(0));
    const int threads = static_cast<int>(state.range(1));
    const auto stiffness = state.range(2) == 0 ? wave::fem::StepBenchmark::Stiffness::matrix_free
                                               : wave::fem::StepBenchmark::Stiffness::sparse;
    const wave::Scene scene = bench_scene(degree);
    wave::fem::StepBenchmark bench(scene, stiffness, threads);
    for (auto _ : state) {
        bench.step();
        benchmark::DoNotOptimize(bench.checksum());
    }
    const double n = static_cast<double>(bench.n_dofs());
    state.counters["dof_updates_per_s"] =
        benchmark::Counter(n * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
    state.counters["n_dofs"] = n;
    state.counters["threads"] = threads;
    state.counters["degree"] = degree;
    state.counters["sparse"] = static_cast<double>(state.range(2));
}

}  // namespace

BENCHMARK(BM_fem_step)
    ->ArgNames({"p", "threads", "sparse"})
    ->ArgsProduct({{2, 4}, {1, 2}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(2.0);

int main(int argc, char** argv) {
    wave::fem::MpiSession mpi(argc, argv);
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
