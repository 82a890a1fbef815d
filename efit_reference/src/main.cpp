// efit_solver: the EFIT reference (formulation.md §3) behind the shared front end.
#include "efit/solver.hpp"
#include "wave/cli.hpp"

int main(int argc, char** argv) {
    wave::SolverDescription d;
    d.method = "efit";
    d.summary = "EFIT reference: staggered-grid velocity-stress finite integration (2-D orthotropic)";
    d.estimate_memory_bytes = [](const wave::Scene& s) { return efit::estimate_memory_bytes(s); };
    d.run = [](const wave::Scene& s, const wave::RunContext& ctx) { return efit::run_efit(s, ctx); };
    return wave::solver_main(argc, argv, d);
}
