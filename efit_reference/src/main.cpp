// efit_solver: the EFIT reference (formulation.md §3) behind the shared front end.
#include <CLI/CLI.hpp>

#include "efit/kernels.hpp"
#include "efit/solver.hpp"
#include "wave/cli.hpp"

namespace {
efit::EfitOptions opt;
}  // namespace

int main(int argc, char** argv) {
    wave::SolverDescription d;
    d.method = "efit";
    d.numerics_version = efit::numerics_version;
    d.summary = "EFIT reference: staggered-grid velocity-stress finite integration (2-D orthotropic)";
    d.add_options = [](CLI::App& app) {
        app.add_flag("--mirror-x1", opt.mirror_x1,
                     "Compute the half x1 >= W/2 with a mirror plane at W/2 (source centred): "
                     "half the cells, the same histories");
        app.add_option("--time-block", opt.time_block,
                       "Steps per temporal block (the fields streamed once per block; results bit for bit "
                       "the same): 0 chooses from the grid's row size, 1 steps one by one")
            ->check(CLI::Range(std::int64_t{0}, efit::max_block_steps));
    };
    d.estimate_memory_bytes = [](const wave::Scene& s) { return efit::estimate_memory_bytes(s, opt.mirror_x1); };
    d.run = [](const wave::Scene& s, const wave::RunContext& ctx) { return efit::run_efit(s, ctx, opt); };
    return wave::solver_main(argc, argv, d);
}
