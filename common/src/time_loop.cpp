#include "wave/time_loop.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <map>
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

std::string exact(double x) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", x);
    return buf;
}

// The identity a checkpoint carries and a restart must match: the front end's (method, numerics
// version, scene text, options, threads) and the plan's.
std::map<std::string, std::string> run_identity(const SteppedSolver& solver, const RunContext& ctx, double dt,
                                                std::int64_t n_steps) {
    auto id = ctx.checkpoint.identity;
    id["spacing"] = exact(solver.spacing());
    id["dt"] = exact(dt);
    id["n_steps"] = std::to_string(n_steps);
    id["processes"] = std::to_string(solver.process_count());
    return id;
}

// Throws CheckpointError on every process if `ok` is false on any (one collective call).
void agree_or_throw(const SteppedSolver& solver, bool ok, const std::string& why) {
    double bad = ok ? 0.0 : 1.0;
    solver.sum_over_processes(std::span(&bad, 1));
    if (bad > 0.0) throw CheckpointError(ok ? "--restart: another process refused its part of the checkpoint" : why);
}

// The loop's own state and the solver's at level `step`, one file per process, committed only when
// every process has written its temporary (so the previous checkpoint stays whole otherwise).
void write_checkpoint(SteppedSolver& solver, const std::map<std::string, std::string>& identity, std::int64_t step,
                      const Results& results, const BlowUpMonitor& monitor, const std::string& path) {
    StateWriter w;
    for (const auto& [k, v] : identity) w.text("id." + k, v);
    w.i64("loop.step", step);
    for (std::size_t k = 0; k < results.receivers.size(); ++k) {
        const ReceiverTrace& tr = results.receivers[k];
        const std::string base = "loop.receiver." + std::to_string(k) + ".";
        w.f64(base + "t", tr.t);
        w.f64(base + "u1", tr.u1);
        w.f64(base + "u3", tr.u3);
    }
    for (std::size_t k = 0; k < results.snapshots.size(); ++k) {
        const std::string base = "loop.snapshot." + std::to_string(k) + ".";
        w.f64(base + "u1", results.snapshots[k].u1);
        w.f64(base + "u3", results.snapshots[k].u3);
    }
    w.f64("loop.energy.t", results.energy.t);
    w.f64("loop.energy.kinetic", results.energy.kinetic);
    w.f64("loop.energy.strain", results.energy.strain);
    w.f64("loop.monitor.peak", monitor.peak());
    w.i64("loop.monitor.complete", monitor.reference_complete() ? 1 : 0);
    solver.save_state(w);
    const std::string part = checkpoint_part_path(path, solver.process_rank());
    std::string tmp, why;
    try {
        tmp = write_checkpoint_temporary(part, w.bytes());
    } catch (const std::exception& e) {
        why = e.what();
    }
    double failed = why.empty() ? 0.0 : 1.0;
    solver.sum_over_processes(std::span(&failed, 1));
    if (failed > 0.0) {
        if (!tmp.empty()) ::unlink(tmp.c_str());
        throw ResultsWriteError(part, why.empty() ? "another process could not write its part of the checkpoint"
                                                  : why + " (the previous checkpoint is kept)");
    }
    try {
        commit_checkpoint(tmp, part);
    } catch (const std::exception& e) {
        throw ResultsWriteError(part, e.what());
    }
}

// Reads this process's part of the checkpoint into the loop's state and the solver's; returns the
// step it continues from. Refuses (CheckpointError, on every process) another run's checkpoint.
std::int64_t read_checkpoint(SteppedSolver& solver, const std::map<std::string, std::string>& identity,
                             const std::string& path, Results& results, BlowUpMonitor& monitor) {
    std::int64_t step = 0;
    std::string why;
    try {
        const StateReader r(checkpoint_part_path(path, solver.process_rank()));
        // The most telling difference first: another solver, version, scene, options, spacing, ...
        std::vector<std::string> order = {"method", "numerics_version", "scene", "options", "spacing", "dt",
                                          "n_steps", "processes", "threads"};
        for (const auto& kv : identity)
            if (std::find(order.begin(), order.end(), kv.first) == order.end()) order.push_back(kv.first);
        for (const std::string& k : order) {
            if (!identity.count(k)) continue;
            const std::string& v = identity.at(k);
            const std::string theirs = r.has("id." + k) ? r.text("id." + k) : std::string("(none)");
            if (theirs == v) continue;
            if (k == "scene")
                throw CheckpointError("--restart: " + r.path() + " is a checkpoint of another scene (its scene text differs)");
            throw CheckpointError("--restart: " + r.path() + " is a checkpoint of another run: its " + k + " is " +
                                  theirs + ", this run's " + v);
        }
        step = r.i64_scalar("loop.step");
        for (std::size_t k = 0; k < results.receivers.size(); ++k) {
            ReceiverTrace& tr = results.receivers[k];
            const std::string base = "loop.receiver." + std::to_string(k) + ".";
            const auto t = r.f64(base + "t"), u1 = r.f64(base + "u1"), u3 = r.f64(base + "u3");
            tr.t.assign(t.begin(), t.end());
            tr.u1.assign(u1.begin(), u1.end());
            tr.u3.assign(u3.begin(), u3.end());
        }
        for (std::size_t k = 0; k < results.snapshots.size(); ++k) {
            const std::string base = "loop.snapshot." + std::to_string(k) + ".";
            r.f64_into(base + "u1", results.snapshots[k].u1);
            r.f64_into(base + "u3", results.snapshots[k].u3);
        }
        const auto et = r.f64("loop.energy.t"), ek = r.f64("loop.energy.kinetic"), es = r.f64("loop.energy.strain");
        results.energy.t.assign(et.begin(), et.end());
        results.energy.kinetic.assign(ek.begin(), ek.end());
        results.energy.strain.assign(es.begin(), es.end());
        monitor.restore(r.f64_scalar("loop.monitor.peak"), r.i64_scalar("loop.monitor.complete") != 0);
        solver.load_state(r);
    } catch (const CheckpointError& e) {
        why = e.what();
    }
    agree_or_throw(solver, why.empty(), why);
    solver.after_restart();
    return step;
}

}  // namespace

void SteppedSolver::advance_block(double dt, std::int64_t m, std::span<StepEnergy> energy,
                                  std::span<std::uint8_t> have, std::span<double> u1, std::span<double> u3) {
    const std::size_t n_rec = m > 1 ? u1.size() / static_cast<std::size_t>(m - 1) : 0;
    for (std::int64_t i = 0; i < m; ++i) {
        const auto k = static_cast<std::size_t>(i);
        have[k] = advance(dt, energy[k]) ? 1 : 0;
        if (i < m - 1) sample_receivers(u1.subspan(k * n_rec, n_rec), u3.subspan(k * n_rec, n_rec));
    }
}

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

    const CheckpointSettings& ck = ctx.checkpoint;
    const bool checkpointing = !ck.path.empty();
    if ((checkpointing || !ck.restart.empty()) && !solver.can_checkpoint())
        throw BadInput("--checkpoint / --restart: the " + method + " solver cannot checkpoint its state");
    const auto identity = run_identity(solver, ctx, dt, n_steps);
    BlowUpMonitor monitor(scene.source.time_function.support_end());
    std::int64_t first = 0;
    if (!ck.restart.empty()) {
        first = read_checkpoint(solver, identity, ck.restart, results, monitor);
        if (first < 0 || first > n_steps)
            throw CheckpointError("--restart: " + ck.restart + ": step " + std::to_string(first) + " is not in 0.." +
                                  std::to_string(n_steps));
    }
    const auto t_loop = Clock::now();
    auto last_checkpoint = t_loop;

    Progress progress(method, n_steps, scene.time.end, ctx.quiet);
    const std::int64_t block = std::max<std::int64_t>(1, solver.block_steps());
    const auto nb = static_cast<std::size_t>(block);
    std::vector<StepEnergy> energies(nb);
    std::vector<std::uint8_t> have(nb);
    std::vector<double> block_u1((nb - 1) * n_rec), block_u3((nb - 1) * n_rec), collective(3 * nb + 3);
    for (std::int64_t n = first;; ++n) {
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
        // Up to block_steps() steps at once (the solver's temporal blocking), never past a
        // snapshot, the end or --stop-at-step: the levels in between only sample receivers.
        std::int64_t m = std::min(block, n_steps - n);
        for (std::int64_t s : plan.snapshot_steps)
            if (s > n) m = std::min(m, s - n);
        if (ck.stop_at_step > n) m = std::min(m, ck.stop_at_step - n);
        const auto mm = static_cast<std::size_t>(m);
        std::fill(energies.begin(), energies.begin() + m, StepEnergy{});
        solver.advance_block(dt, m, std::span(energies).first(mm), std::span(have).first(mm),
                             std::span(block_u1).first((mm - 1) * n_rec), std::span(block_u3).first((mm - 1) * n_rec));
        // One collective call per step or block: the energies (for the history and the monitor),
        // the signals and whether a checkpoint is due, so that every process stops or writes at
        // the same step.
        const int sig = received_signal();
        const bool due = checkpointing && ck.every_s > 0.0 &&
                         seconds_between(last_checkpoint, Clock::now()) >= ck.every_s;
        double* sums = collective.data();
        for (std::size_t i = 0; i < mm; ++i) {
            sums[3 * i] = energies[i].kinetic;
            sums[3 * i + 1] = energies[i].strain;
            sums[3 * i + 2] = energies[i].norm;
        }
        double* flags = sums + 3 * mm;
        flags[0] = sig != 0 && sig != SIGTERM ? 1.0 : 0.0;
        flags[1] = sig == SIGTERM ? 1.0 : 0.0;
        flags[2] = due ? 1.0 : 0.0;
        solver.sum_over_processes(std::span(collective).first(3 * mm + 3));
        if (flags[0] > 0.0 || (flags[1] > 0.0 && !checkpointing)) throw Interrupted();
        for (std::size_t i = 0; i < mm; ++i) {
            const std::int64_t step = n + static_cast<std::int64_t>(i);
            const double ts = static_cast<double>(step) * dt;
            if (i > 0 && step % rint == 0) {
                // Level `step` inside the block (its first level n was sampled above).
                for (std::size_t k = 0; k < n_rec; ++k) {
                    results.receivers[k].t.push_back(ts);
                    results.receivers[k].u1.push_back(block_u1[(i - 1) * n_rec + k]);
                    results.receivers[k].u3.push_back(block_u3[(i - 1) * n_rec + k]);
                }
            }
            if (have[i]) {
                if (scene.output.energy && step % eint == 0) {
                    results.energy.t.push_back(ts);
                    results.energy.kinetic.push_back(sums[3 * i]);
                    results.energy.strain.push_back(sums[3 * i + 1]);
                }
                monitor.check(step, ts, sums[3 * i + 2]);
            }
        }
        n += m - 1;  // the state is that of level n + 1 now (the loop's ++n follows)
        // Before its samples: a restart begins there.
        if (flags[1] > 0.0 || n + 1 == ck.stop_at_step) {
            write_checkpoint(solver, identity, n + 1, results, monitor, ck.path);
            throw Preempted(n + 1, n_steps, ck.path);
        }
        if (flags[2] > 0.0 && n + 1 < n_steps) {
            write_checkpoint(solver, identity, n + 1, results, monitor, ck.path);
            last_checkpoint = Clock::now();
        }
        progress.update(n + 1, static_cast<double>(n + 1) * dt);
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
