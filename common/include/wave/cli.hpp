// The command-line front end shared by the three solvers (scenes_and_contract.md §3):
//   <solver> SCENE.toml -o RESULT.h5 [--spacing L] [--courant C] [--end T] [--threads N]
//            [--quiet] [--force] + the solver's own options.
//   <solver> --describe   prints {"method", "numerics_version", "version", "spacing_key",
//                         "default_spacing", "choices": {"mps.variant": [...], ...}} (JSON)
//            [--checkpoint FILE [--checkpoint-every S]] [--restart FILE]   (wave/checkpoint.hpp)
// Exit codes: 0 done, 2 bad input, 3 blew up, 4 the results could not be written (disk full,
// quota, file-size limit, I/O error: one line naming the file and the cause), 75 stopped by
// SIGTERM with a checkpoint written (continue with --restart), 130 interrupted (SIGINT, or SIGTERM
// without --checkpoint). A run that does not finish leaves no results file (nor a temporary).
#pragma once

#include <functional>
#include <stdexcept>
#include <string>

#include "wave/checkpoint.hpp"

namespace CLI {
class App;
}

namespace wave {

struct Scene;
struct Results;

enum ExitCode : int {
    exit_ok = 0,
    exit_bad_input = 2,
    exit_blew_up = 3,
    exit_cannot_write = 4,
    exit_preempted = 75,  // EX_TEMPFAIL: stopped with a checkpoint, to be continued
    exit_interrupted = 130
};

// Thrown by a solver for input that passed the scene checks but that it cannot run
// (e.g. a resolution whose memory estimate exceeds the machine). The front end exits 2.
class BadInput : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

struct RunContext {
    int threads = 1;     // OpenMP threads in use
    bool quiet = false;
    bool force = false;  // run above the stability limit / courant > 1
    CheckpointSettings checkpoint;
};

struct SolverDescription {
    std::string method;  // "mps" | "efit" | "fem"
    std::string summary; // one line for --help
    // The solver's numerics version (a constant beside its kernels, >= 1): raised only by a change
    // that moves its results beyond the regression tier (1e-10 against the stored baselines; a
    // refactor or a comment keeps it, and the regression check in CI shows that it moved nothing).
    // Written into every results file as the attribute numerics_version, printed by --describe;
    // the harness decides by it whether a stored reference (verification/references/) or a
    // cached reference level is current.
    int numerics_version = 0;
    // Add the solver's own options to the app (they write into storage the solver owns).
    std::function<void(CLI::App&)> add_options;
    // Apply those options to the scene after it is read (before validation).
    std::function<void(Scene&)> apply_options;
    // Memory a run of this scene would need (bytes), checked against the machine before setup.
    std::function<double(const Scene&)> estimate_memory_bytes;
    // Run the scene; throws BlowUp, Interrupted, BadInput or std::exception.
    std::function<Results(const Scene&, const RunContext&)> run;
    // False on the processes of a distributed run that compute but do not write (the FEM's
    // ranks other than 0): they make every check and the run, then exit with the same code.
    bool writes_results = true;
    // A distributed run: every process's exit code once the results are written (or not), the
    // largest over the processes (collective: every process calls it once, after the run). So
    // when rank 0 cannot write, every rank exits with its code. Unset: one process.
    std::function<int(int)> agree_on_exit_code;
};

// Parses the command line, reads and validates the scene, checks the output path and the memory
// estimate, runs, writes the results file. Returns the process exit code; prints one line on
// failure.
[[nodiscard]] int solver_main(int argc, char** argv, const SolverDescription& solver);

}  // namespace wave
