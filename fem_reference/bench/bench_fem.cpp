// DoF-updates/s of one central-difference step of the FEM reference (formulation.md §4), for
// p = 2 and 4 at about 1 M DoFs, 1 and 2 threads: BM_fem_step with the solver's default
// matrix-free kernel (sparse:0; the own cell-batched kernel, fem_solver --fem-kernel own) and an
// assembled sparse stiffness (sparse:1); BM_fem_step_dealii with deal.II's MatrixFree operator
// (--fem-kernel deal.ii), the kernel the own one replaced.
// Counters: updates_per_s (DoF-updates/s), bytes_per_update and flops_per_update (counted as below),
// triad_bytes_per_s (STREAM-like triad in this process, same threads), n_dofs, threads, degree.
// Run with --benchmark_format=json; `./suite bench` turns them into the ratio to the bound.
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <memory>
#include <tuple>

#include "fem/fem_reference.hpp"
#include "wave/bandwidth.hpp"
#include "wave/scene.hpp"

namespace {

double triad_bytes_per_s(int threads) {
    static std::map<int, double> cache;
    auto it = cache.find(threads);
    if (it == cache.end())
        it = cache.emplace(threads, wave::measure_triad_bandwidth(std::size_t{1} << 25, threads).bytes_per_s).first;
    return it->second;
}

// Average stiffness-matrix nonzeros per row of vector FE_Q(p) on a uniform quadrilateral mesh: a
// vertex DoF couples with (2p+1)^2 nodes, an edge DoF with (p+1)(2p+1), an interior DoF with
// (p+1)^2, two components each; a cell owns 1, 2(p-1) and (p-1)^2 such nodes of its p^2.
double nonzeros_per_row(int p) {
    const double v = (2 * p + 1) * (2 * p + 1), e = (p + 1) * (2 * p + 1), c = (p + 1) * (p + 1);
    return 2.0 * (v + 2.0 * (p - 1) * e + (p - 1.0) * (p - 1.0) * c) / (p * p);
}

// What one DoF-update costs, counted for the code as it ran when issue #34 fixed these figures as
// its yardstick (72 B matrix-free; not an optimum). Since round 4 the update also zeroes Ku as it
// reads it (8 B more written back) and no pass zeroes Ku before the kernel (which the 72 B left
// out): the step's own traffic is 80 B, the yardstick stays 72 B:
//  - update (central_difference.hpp): reads u, Ku, mass, 1/mass, u^{n-1}, writes u^{n+1}: 48 B;
//    10 flops (2u - u_prev + dt^2 m^-1 f: 4; the energy sums the blow-up monitor needs: 6);
//  - matrix-free K u: reads u, writes Ku (plus the write-allocate read): 24 B. Flops with the
//    collocation form (Gauss-Lobatto points = nodes) and the 1-D derivatives in their even-odd form
//    (cell_kernel.cpp EvenOdd): a line of n = p + 1 points costs 2m adds (e, o; m = n / 2), for each
//    of the m mirror pairs 4m + 2 (P, Q and the two outputs) + 2 for an odd n's centre column, and
//    2m for an odd n's centre point; 8 lines per point (gradient and integration, 2 components x 2
//    directions), 2 adds per point joining the two integration directions, ~25 for the symmetric
//    gradient, C : eps and JxW; (p+1)^2 points per cell shared by 2 p^2 DoFs (before the even-odd
//    form: 16 (p + 1) per point for the lines);
//  - sparse K u: 12 B (value + column index) and 2 flops per nonzero, plus reading u, writing Ku.
// The minimum for the algorithm (a fused update reading u, u^{n-1}, 1/mass, writing u^{n+1}) would
// be 32 B; the bound is the flops for matrix-free at either degree.
void cost_per_update(int p, bool sparse, double& bytes, double& flops) {
    bytes = 48.0 + 24.0;
    flops = 10.0;
    if (sparse) {
        const double nnz = nonzeros_per_row(p);
        bytes += 12.0 * nnz;
        flops += 2.0 * nnz;
    } else {
        const int n = p + 1, m = n / 2, odd = n % 2;
        const double line = 2.0 * m + m * (4.0 * m + 2.0 + 2.0 * odd) + 2.0 * m * odd;
        const double q = static_cast<double>(n) * n;
        flops += q * (8.0 * line / n + 2.0 + 25.0) / (2.0 * p * p);
    }
}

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

void run_step(benchmark::State& state, wave::fem::StepBenchmark::Stiffness stiffness) {
    const int degree = static_cast<int>(state.range(0));
    const int threads = static_cast<int>(state.range(1));
    const bool sparse = stiffness == wave::fem::StepBenchmark::Stiffness::sparse;
    const wave::Scene scene = bench_scene(degree);
    wave::fem::StepBenchmark bench(scene, stiffness, threads);
    for (auto _ : state) {
        bench.step();
        benchmark::DoNotOptimize(bench.checksum());
    }
    const double n = static_cast<double>(bench.n_dofs());
    double bytes = 0.0, flops = 0.0;
    cost_per_update(degree, sparse, bytes, flops);
    state.counters["updates_per_s"] =
        benchmark::Counter(n * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
    state.counters["bytes_per_update"] = bytes;
    state.counters["flops_per_update"] = flops;
    state.counters["triad_bytes_per_s"] = triad_bytes_per_s(threads);
    state.counters["n_dofs"] = n;
    state.counters["threads"] = threads;
    state.counters["degree"] = degree;
    state.counters["sparse"] = sparse ? 1.0 : 0.0;
    state.SetLabel(sparse ? "sparse" : stiffness == wave::fem::StepBenchmark::Stiffness::matrix_free ? "own" : "deal.ii");
}

void BM_fem_step(benchmark::State& state) {
    run_step(state, state.range(2) == 0 ? wave::fem::StepBenchmark::Stiffness::matrix_free
                                        : wave::fem::StepBenchmark::Stiffness::sparse);
}

void BM_fem_step_dealii(benchmark::State& state) {
    run_step(state, wave::fem::StepBenchmark::Stiffness::dealii_matrix_free);
}

// K u alone, no update: the stiffness kernel's own rate (kernel:0 the own kernel, 1 deal.II's
// MatrixFree). Its counter is dof_applies_per_s, not a solver's update rate: `./suite bench`
// does not list it; run it by hand with --benchmark_filter=BM_fem_apply.
void BM_fem_apply(benchmark::State& state) {
    const int degree = static_cast<int>(state.range(0));
    const int threads = static_cast<int>(state.range(1));
    const auto stiffness = state.range(2) == 0 ? wave::fem::StepBenchmark::Stiffness::matrix_free
                                               : wave::fem::StepBenchmark::Stiffness::dealii_matrix_free;
    wave::fem::StepBenchmark bench(bench_scene(degree), stiffness, threads);
    for (auto _ : state) {
        bench.apply_stiffness();
        benchmark::DoNotOptimize(bench.checksum());
    }
    state.counters["dof_applies_per_s"] = benchmark::Counter(
        static_cast<double>(bench.n_dofs()) * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
    state.SetLabel(state.range(2) == 0 ? "own" : "deal.ii");
}

}  // namespace

BENCHMARK(BM_fem_apply)
    ->ArgNames({"p", "threads", "kernel"})
    ->ArgsProduct({{2, 4}, {1, 2}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(1.0);
BENCHMARK(BM_fem_step)
    ->ArgNames({"p", "threads", "sparse"})
    ->ArgsProduct({{2, 4}, {1, 2}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(2.0);
BENCHMARK(BM_fem_step_dealii)
    ->ArgNames({"p", "threads"})
    ->ArgsProduct({{2, 4}, {1, 2}})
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
