// fem_solver: the deal.II FEM reference behind the shared front end (scenes_and_contract.md §3).
// Under mpirun every rank runs the same front end (so all reach the same exit code); rank 0
// writes the results file, the others write theirs to a private temporary file that is removed.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <omp.h>

#include "fem/fem_reference.hpp"
#include "wave/cli.hpp"
#include "wave/progress.hpp"
#include "wave/scene.hpp"

namespace {

int degree_option = 0;
bool mirror_option = false;

// Replaces the value of -o/--output in argv (all four CLI11 spellings) with `path`.
std::vector<std::string> redirect_output(int argc, char** argv, const std::string& path) {
    std::vector<std::string> args(argv, argv + argc);
    for (std::size_t i = 1; i < args.size(); ++i) {
        const std::string& a = args[i];
        if ((a == "-o" || a == "--output") && i + 1 < args.size()) {
            args[i + 1] = path;
            ++i;
        } else if (a.rfind("--output=", 0) == 0) {
            args[i] = "--output=" + path;
        } else if (a.size() > 2 && a.rfind("-o", 0) == 0 && a[2] != '-') {
            args[i] = "-o" + path;
        }
    }
    return args;
}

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
    wave::fem::MpiSession mpi(argc, argv);
    const int rank = wave::fem::MpiSession::rank();
    const int size = wave::fem::MpiSession::size();

    // Ranks share the machine's cores unless --threads (or OMP_NUM_THREADS) says otherwise.
    if (size > 1 && !has_threads_option(argc, argv) && std::getenv("OMP_NUM_THREADS") == nullptr) {
        const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
        omp_set_num_threads(std::max(1, cores / size));
    }

    std::vector<std::string> args(argv, argv + argc);
    std::string scratch;
    if (rank != 0) {
        // Every rank reaches the same decisions, so rank 0's messages stand for all of them.
        if (!std::freopen("/dev/null", "w", stderr)) return 1;
        scratch = (std::filesystem::temp_directory_path() /
                   ("fem_solver_rank" + std::to_string(rank) + "_" + std::to_string(::getpid()) + ".h5"))
                      .string();
        args = redirect_output(argc, argv, scratch);
    }
    std::vector<char*> cargs;
    for (std::string& a : args) cargs.push_back(a.data());
    cargs.push_back(nullptr);

    wave::SolverDescription d;
    d.method = "fem";
    d.numerics_version = wave::fem::numerics_version;
    d.summary = "Explicit FEM reference (deal.II, FE_Q(p) on Gauss-Lobatto points, matrix-free)";
    d.add_options = [](CLI::App& app) {
        app.add_option("--degree", degree_option, "Polynomial degree p (1..6; default fem.degree)");
        app.add_flag("--mirror-x1", mirror_option,
                     "Compute the half x1 >= W/2 with a mirror plane at W/2 (source centred): "
                     "u1 = 0 there; the same histories at half the DoFs");
    };
    d.apply_options = [](wave::Scene& s) {
        if (degree_option != 0) s.fem.degree = degree_option;
        if (s.fem.degree >= 1 && s.fem.degree <= 6) (void)wave::fem::check_mesh(s, mirror_option);
    };
    d.estimate_memory_bytes = [](const wave::Scene& s) { return wave::fem::estimate_memory_bytes(s, mirror_option); };
    d.run = [](const wave::Scene& s, const wave::RunContext& ctx) {
        wave::fem::RunOptions o;
        o.mirror_x1 = mirror_option;
        return wave::fem::run(s, ctx, o);
    };
    const int code = wave::solver_main(static_cast<int>(args.size()), cargs.data(), d);
    if (!scratch.empty()) {
        std::error_code ec;
        std::filesystem::remove(scratch, ec);
        std::filesystem::remove(std::filesystem::path(scratch).replace_extension(".xdmf"), ec);
    }
    return code;
}
