// fem_solver: the deal.II FEM reference behind the shared front end (scenes_and_contract.md §3).
// Under mpirun every rank runs the same front end (so all reach the same exit code); rank 0
// writes the results file (SolverDescription::writes_results).
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <thread>

#include <CLI/CLI.hpp>
#include <omp.h>

#include "fem/fem_reference.hpp"
#include "wave/cli.hpp"
#include "wave/progress.hpp"
#include "wave/scene.hpp"

namespace {

int degree_option = 0;
bool mirror_option = false;
int edge_layers_option = 0;
double edge_growth_option = wave::fem::kEdgeGrowth;
std::string kernel_option = "own";  // kFemKernels[0]

bool has_threads_option(int argc, char** argv) {
    for (int i = 1; i < argc; ++i)
        if (std::string(argv[i]).rfind("--threads", 0) == 0) return true;
    return false;
}

}  // namespace

int main(int argc, char** argv) {
    // Before MPI_Init: a SIGINT during the (singleton) MPI start-up must not kill the process
    // unhandled; the flag is honoured at the first step (exit 130, no file).
    wave::install_interrupt_handler();
    // MPI starts when the run does, once the front end has checked the arguments and the scene:
    // --help, --describe and a refused input cost no MPI start-up. Until then the launcher's
    // environment says which rank this is (every rank checks the same input, so they agree).
    std::optional<wave::fem::MpiSession> mpi;
    const int rank = wave::fem::MpiSession::launched_rank();
    const int size = wave::fem::MpiSession::launched_size();

    // Ranks share the machine's cores unless --threads (or OMP_NUM_THREADS) says otherwise.
    if (size > 1 && !has_threads_option(argc, argv) && std::getenv("OMP_NUM_THREADS") == nullptr) {
        const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
        omp_set_num_threads(std::max(1, cores / size));
    }

    // Every rank reaches the same decisions, so rank 0's messages stand for all of them.
    if (rank != 0 && !std::freopen("/dev/null", "w", stderr)) return 1;

    wave::SolverDescription d;
    d.method = "fem";
    d.numerics_version = wave::fem::numerics_version;
    d.summary = "Explicit FEM reference (deal.II, FE_Q(p) on Gauss-Lobatto points, matrix-free)";
    d.add_options = [](CLI::App& app) {
        app.add_option("--degree", degree_option, "Polynomial degree p (1..6; default fem.degree)");
        app.add_flag("--mirror-x1", mirror_option,
                     "Compute the half x1 >= W/2 with a mirror plane at W/2 (source centred): "
                     "u1 = 0 there; the same histories at half the DoFs");
        app.add_option("--edge-layers", edge_layers_option,
                       "Grade the mesh towards the two patch edges (the singular points of the face "
                       "condition), as a tensor product of graded columns and rows: K cells beside each "
                       "edge and below the face, growing by --edge-growth from the edge and filling whole "
                       "cells of fem.cell_size (default 0: uniform)")
            ->check(CLI::Range(0, 20));
        app.add_option("--edge-growth", edge_growth_option,
                       "The graded cells' growth factor from the patch edge outwards (default 1.5)")
            ->check(CLI::Range(1.0001, 4.0));
        app.add_option("--fem-kernel", kernel_option,
                       "Stiffness kernel: " + wave::join_choices(wave::fem::kFemKernels) +
                           " (default own: the project's cell-batched sum-factorisation kernel, "
                           "cells in the SIMD lanes, picked for the CPU at run time; deal.ii: "
                           "deal.II's MatrixFree/FEEvaluation, the oracle; the same operator to "
                           "round-off)")
            ->check(CLI::IsMember(wave::fem::kFemKernels));
    };
    d.apply_options = [](wave::Scene& s) {
        if (degree_option != 0) s.fem.degree = degree_option;
        if (s.fem.degree >= 1 && s.fem.degree <= 6) (void)wave::fem::check_mesh(s, mirror_option, edge_layers_option, edge_growth_option);
    };
    d.estimate_memory_bytes = [](const wave::Scene& s) {
        return wave::fem::estimate_memory_bytes(s, mirror_option, edge_layers_option, edge_growth_option);
    };
    d.run = [&](const wave::Scene& s, const wave::RunContext& ctx) {
        if (!mpi) mpi.emplace(argc, argv);
        wave::fem::RunOptions o;
        o.mirror_x1 = mirror_option;
        o.kernel = kernel_option;
        o.edge_layers = edge_layers_option;
        o.edge_growth = edge_growth_option;
        return wave::fem::run(s, ctx, o);
    };
    // Rank 0 writes the results file; every rank runs the same checks and the run.
    d.writes_results = rank == 0;
    // ... and when it cannot (a full disk: exit 4), every rank exits with its code (MPI has
    // started by then: the front end agrees only after a run).
    d.agree_on_exit_code = [&](int code) { return mpi ? wave::fem::MpiSession::max_over_ranks(code) : code; };
    return wave::solver_main(argc, argv, d);
}
