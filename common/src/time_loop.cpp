#include "wave/time_loop.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

#include "wave/monitor.hpp"
#include "wave/progress.hpp"
#include "wave/sampling.hpp"
#include "wave/scene.hpp"

namespace wave {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_between(Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
}

std::string fmt(double x) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.6g", x);
    return buf;
}

// A given step: the count rounded up so that the end time falls on a step, dt shrunk to land
// on it; snapshots take the nearest step.
TimePlan plan_with_step(double dt, double end, const std::vector<double>& snapshot_times) {
    TimePlan plan;
    plan.n_steps = static_cast<std::int64_t>(std::ceil(end / dt - 1e-9));
    plan.dt = end / static_cast<double>(plan.n_steps);
    for (double t : snapshot_times)
        plan.snapshot_steps.push_back(static_cast<std::int64_t>(std::llround(t / plan.dt)));
    return plan;
}

// Throws Interrupted on every process if a signal reached any of them (one collective call).
void check_interrupt_everywhere(const SteppedSolver& solver) {
    double flag = interrupt_requested() ? 1.0 : 0.0;
    solver.sum_over_processes(std::span(&flag, 1));
    if (flag > 0.0) throw Interrupted();
}

}  // namespace

Results run_time_loop(SteppedSolver& solver, const Scene& scene, const RunContext& ctx,
                      const std::string& method, const TimeLoopOptions& options) {
    const auto t0 = Clock::now();
    const StableDt sdt = solver.setup();
    const bool given_step = options.dt_override > 0.0;
    const TimePlan plan =
        given_step ? plan_with_step(options.dt_override, scene.time.end, scene.snapshots.times)
                   : plan_time_steps(sdt.dt_max, scene.time.courant, scene.time.end, scene.snapshots.times);
    // The one stability guard: no step above stable_dt without --force (the plan only rounds
    // courant x stable_dt down, so this refuses courant > 1 and a given step above the limit).
    if (plan.dt > sdt.dt_max * (1.0 + 1e-12) && !ctx.force)
        throw BadInput(std::string(given_step ? "the given time step" : "time.courant / --courant") + ": dt = " +
                       fmt(plan.dt) + " s is above stable_dt = " + fmt(sdt.dt_max) + " s (" +
                       fmt(sdt.safety) + " x the predicted limit " + fmt(sdt.dt_limit) +
                       " s); add --force to run it");
    const double dt = plan.dt;
    const std::int64_t n_steps = plan.n_steps;
    const std::int64_t rint = std::max(1, scene.output.receiver_interval);
    const std::int64_t eint = std::max(1, scene.output.energy_interval);

    Results results;
    results.method = method;
    const std::size_t n_rec = scene.receivers.size();
    const auto n_samples = static_cast<std::size_t>(n_steps / rint + 2);
    for (const auto& r : scene.receivers) {
        ReceiverTrace tr{r.name, {}, {}, {}};
        tr.t.reserve(n_samples), tr.u1.reserve(n_samples), tr.u3.reserve(n_samples);
        results.receivers.push_back(std::move(tr));
    }
    const SnapshotGrid grid = make_snapshot_grid(scene);
    results.snapshot_x1 = grid.x1;
    results.snapshot_x3 = grid.x3;
    const std::size_t n_points = grid.x1.size() * grid.x3.size();
    for (std::int64_t step : plan.snapshot_steps)
        results.snapshots.push_back(
            {static_cast<double>(step) * dt, std::vector<double>(n_points, 0.0), std::vector<double>(n_points, 0.0)});
    if (scene.output.energy) {
        const auto ne = static_cast<std::size_t>(n_steps / eint + 1);
        results.energy.t.reserve(ne), results.energy.kinetic.reserve(ne), results.energy.strain.reserve(ne);
    }
    std::vector<double> u1(n_rec), u3(n_rec);
    solver.start(plan);
    const auto t_loop = Clock::now();

    Progress progress(method, n_steps, scene.time.end, ctx.quiet);
    BlowUpMonitor monitor(scene.source.time_function.support_end());
    for (std::int64_t n = 0;; ++n) {
        const double t = static_cast<double>(n) * dt;
        if (n % rint == 0 || n == n_steps) {
            solver.sample_receivers(u1, u3);
            for (std::size_t k = 0; k < n_rec; ++k) {
                results.receivers[k].t.push_back(t);
                results.receivers[k].u1.push_back(u1[k]);
                results.receivers[k].u3.push_back(u3[k]);
            }
        }
        for (std::size_t k = 0; k < plan.snapshot_steps.size(); ++k)
            if (plan.snapshot_steps[k] == n) solver.sample_snapshot(results.snapshots[k].u1, results.snapshots[k].u3);
        if (n == n_steps) {
            check_interrupt_everywhere(solver);
            break;
        }
        StepEnergy e;
        const bool have = solver.advance(dt, e);
        // One collective call per step: the energy (for the history and the monitor) and the
        // interrupt flag, so that every process stops at the same step with the same exit code.
        double sums[4] = {e.kinetic, e.strain, e.norm, interrupt_requested() ? 1.0 : 0.0};
        solver.sum_over_processes(sums);
        if (sums[3] > 0.0) throw Interrupted();
        if (have) {
            if (scene.output.energy && n % eint == 0) {
                results.energy.t.push_back(t);
                results.energy.kinetic.push_back(sums[0]);
                results.energy.strain.push_back(sums[1]);
            }
            monitor.check(n, t, sums[2]);
        }
        progress.update(n + 1, t + dt);
    }
    progress.finish();
    const auto t_end = Clock::now();

    // Gather each process's part of the samples (nothing to do on one process).
    for (ReceiverTrace& tr : results.receivers) {
        solver.sum_over_processes(tr.u1);
        solver.sum_over_processes(tr.u3);
    }
    for (Snapshot& s : results.snapshots) {
        solver.sum_over_processes(s.u1);
        solver.sum_over_processes(s.u3);
    }
    LoopTiming timing;
    timing.setup_s = seconds_between(t0, t_loop);
    timing.stepping_s = seconds_between(t_loop, t_end);
    timing.wall_s = seconds_between(t0, Clock::now());
    timing.n_steps = n_steps;

    // The standard attributes (common/standard_attributes.tsv) the loop owns, then the solver's.
    Results& r = results;
    r.set("spacing", solver.spacing());
    r.set("n_unknowns", solver.n_unknowns());
    r.set("threads", static_cast<std::int64_t>(ctx.threads));
    r.set("dt", dt);
    r.set("n_steps", n_steps);
    r.set("courant", given_step ? dt / sdt.dt_max : scene.time.courant);
    r.set("stable_dt", sdt.dt_max);
    r.set("stable_dt_limit", sdt.dt_limit);
    r.set("stable_dt_safety", sdt.safety);
    r.set("stable_dt_lambda_max", sdt.lambda_max);
    r.set("stable_dt_method", sdt.method);
    r.set("stable_dt_iterations", static_cast<std::int64_t>(sdt.iterations));
    r.set("stable_dt_rel_change", sdt.rel_change);
    r.set("wall_time_s", timing.wall_s);
    r.set("setup_time_s", timing.setup_s);
    r.set("stepping_time_s", timing.stepping_s);
    r.set("unknown_steps_per_s", timing.stepping_s > 0.0 ? static_cast<double>(solver.n_unknowns()) *
                                                               static_cast<double>(n_steps) / timing.stepping_s
                                                         : 0.0);
    solver.add_attributes(r, timing);
    return results;
}

}  // namespace wave
