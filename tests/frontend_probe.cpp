// A stand-in solver for the front-end tests: it goes through wave::solver_main exactly as the
// three solvers do, and "solves" nothing: each receiver records the source time function delayed
// by the P travel time (so a reader can check the values), snapshots are zero fields. It lets the
// bad-input and results-file tests run before, and independently of, the real solvers.
#include <chrono>
#include <cmath>
#include <thread>

#include <CLI/CLI.hpp>

#include "wave/cli.hpp"
#include "wave/monitor.hpp"
#include "wave/progress.hpp"
#include "wave/results.hpp"
#include "wave/sampling.hpp"
#include "wave/scene.hpp"
#include "wave/stable_dt.hpp"

namespace {
int fail_at_step = -1;   // throw a std::runtime_error at this step
int blow_up_at = -1;     // report a blow-up at this step
double sleep_per_step = 0.0;
}  // namespace

int main(int argc, char** argv) {
    wave::SolverDescription d;
    d.method = "probe";
    d.numerics_version = 1;
    d.summary = "front-end probe (test fixture)";
    d.add_options = [](CLI::App& app) {
        app.add_option("--fail-at-step", fail_at_step, "throw at this step");
        app.add_option("--blow-up-at", blow_up_at, "report a blow-up at this step");
        app.add_option("--sleep-per-step", sleep_per_step, "seconds per step");
    };
    d.estimate_memory_bytes = [](const wave::Scene& s) {
        return 8.0 * 10 * (s.width / s.fem.cell_size) * (s.height / s.fem.cell_size);
    };
    d.run = [](const wave::Scene& s, const wave::RunContext& ctx) {
        const double c = s.material.c_max();
        const double dt_max = 0.5 * s.fem.cell_size / c;
        const wave::TimePlan plan = wave::plan_time_steps(dt_max, s.time.courant, s.time.end,
                                                          s.snapshots.times);
        wave::Results r;
        r.method = "probe";
        for (const auto& rc : s.receivers) r.receivers.push_back({rc.name, {}, {}, {}});
        wave::Progress progress("probe", plan.n_steps, s.time.end, ctx.quiet);
        wave::BlowUpMonitor monitor(s.source.time_function.support_end());
        for (std::int64_t n = 0; n <= plan.n_steps; ++n) {
            const double t = n * plan.dt;
            wave::check_interrupt();
            if (n == fail_at_step) throw std::runtime_error("probe failure requested");
            monitor.check(n, t, n == blow_up_at ? NAN : 1.0);
            for (std::size_t k = 0; k < s.receivers.size(); ++k) {
                const double d3 = std::hypot(s.receivers[k].x1 - s.source.center, s.receivers[k].x3);
                r.receivers[k].t.push_back(t);
                r.receivers[k].u1.push_back(0.0);
                r.receivers[k].u3.push_back(s.source.time_function.value(t - d3 / c));
            }
            if (sleep_per_step > 0)
                std::this_thread::sleep_for(std::chrono::duration<double>(sleep_per_step));
            progress.update(n, t);
        }
        progress.finish();
        const wave::SnapshotGrid g = wave::make_snapshot_grid(s);
        r.snapshot_x1 = g.x1;
        r.snapshot_x3 = g.x3;
        for (std::size_t k = 0; k < s.snapshots.times.size(); ++k)
            r.snapshots.push_back(wave::Snapshot{static_cast<double>(plan.snapshot_steps[k]) * plan.dt,
                                   std::vector<double>(g.x1.size() * g.x3.size(), 0.0),
                                   std::vector<double>(g.x1.size() * g.x3.size(), 1.0)});
        r.set("spacing", s.fem.cell_size);
        r.set("dt", plan.dt);
        r.set("n_steps", plan.n_steps);
        r.set("stable_dt", dt_max);
        r.set("courant", s.time.courant);
        r.set("wall_time_s", 0.0);
        r.set("setup_time_s", 0.0);
        r.set("threads", static_cast<std::int64_t>(ctx.threads));
        r.set("n_unknowns", static_cast<std::int64_t>(0));
        return r;
    };
    return wave::solver_main(argc, argv, d);
}
