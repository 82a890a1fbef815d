// The one time loop of the three solvers. It owns what every explicit run of a scene does the
// same way: the plan (dt = courant x stable_dt, rounded down onto the end and snapshot times), the
// stability guard, receiver sampling (every output.receiver_interval steps and always the last
// step), snapshots on their steps, the energy history, the blow-up monitor, the interrupt check,
// progress, timing and the standard attributes (common/standard_attributes.tsv). A solver
// supplies its set-up, one step, its sampling and energy, and its own extra attributes.
//
// Time levels: the state after n calls of advance() is that of t_n = n dt. At level n the loop
// samples (receivers, snapshots), then advances to n + 1; the energy a step reports is that of
// level n (the leap-frog invariant straddles the step).
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "wave/checkpoint.hpp"
#include "wave/cli.hpp"
#include "wave/results.hpp"
#include "wave/stable_dt.hpp"

namespace wave {

struct Scene;

// The energy of time level n, reported by the step n -> n + 1.
struct StepEnergy {
    double kinetic = 0.0;
    double strain = 0.0;
    // A positive norm of the state for the blow-up monitor (e.g. kinetic + |strain|).
    double norm = 0.0;
};

// What the loop measured, for the solver's own rate attributes.
struct LoopTiming {
    double setup_s = 0.0;     // from the start of setup() to the end of start()
    double stepping_s = 0.0;  // the time loop
    double wall_s = 0.0;      // the whole run: set-up, stepping, gather (not the file writing)
    std::int64_t n_steps = 0;
};

class SteppedSolver {
public:
    virtual ~SteppedSolver() = default;

    // Builds the model and estimates its stability limit (timed as set-up).
    [[nodiscard]] virtual StableDt setup() = 0;
    // The plan is fixed: allocate what the run needs and set the state of t_0.
    virtual void start(const TimePlan& plan) = 0;
    // One step from t_n to t_{n+1} = t_n + dt. Returns true if it computed the energy of level n
    // (into `energy`); a solver may compute it only every output.energy_interval steps.
    virtual bool advance(double dt, StepEnergy& energy) = 0;
    // Temporal blocking: the most steps advance_block() takes in one call (1: the solver has no
    // block of its own).
    [[nodiscard]] virtual std::int64_t block_steps() const { return 1; }
    // m steps from t_n to t_{n+m} (1 <= m <= block_steps()), exactly what m calls of advance()
    // would do, bit for bit: step i's energy into energy[i] and whether it computed it into
    // have[i], and for the levels inside the block, n + 1 + i with i < m - 1, the receivers'
    // displacement (as sample_receivers() would give it there) into u1[i * n_rec + r] and
    // u3[i * n_rec + r], r the receiver. The default calls advance() m times.
    virtual void advance_block(double dt, std::int64_t m, std::span<StepEnergy> energy,
                               std::span<std::uint8_t> have, std::span<double> u1, std::span<double> u3);
    // The displacement at each of the scene's receivers at the current level (this process's
    // part of it: the loop sums over processes at the end).
    virtual void sample_receivers(std::span<double> u1, std::span<double> u3) = 0;
    // The displacement on the common snapshot grid (x1 fastest), this process's part.
    virtual void sample_snapshot(std::span<double> u1, std::span<double> u3) = 0;
    // The number of unknowns one step advances (all processes).
    [[nodiscard]] virtual std::int64_t n_unknowns() const = 0;
    // The method's spacing (m): mps.spacing, efit.spacing or fem.cell_size.
    [[nodiscard]] virtual double spacing() const = 0;
    // The solver's own attributes beyond the standard ones.
    virtual void add_attributes(Results& results, const LoopTiming& timing) const = 0;
    // Sums `values` over the processes of a distributed run, in place, on every process (a
    // collective call: every process makes the same calls in the same order). One process: none.
    virtual void sum_over_processes(std::span<double> values) const { (void)values; }

    // Checkpoint and restart (wave/checkpoint.hpp): the solver's state at the current level, all
    // of it that the steps from here read (fields, running integrals, counters), this process's
    // part. A solver that cannot leaves can_checkpoint() false: --checkpoint and --restart are
    // then refused (exit 2).
    [[nodiscard]] virtual bool can_checkpoint() const { return false; }
    virtual void save_state(StateWriter& w) const { (void)w; }
    virtual void load_state(const StateReader& r) { (void)r; }
    // Called on every process once all have loaded their state (collective: e.g. a ghost update).
    virtual void after_restart() {}
    // This process's rank and the number of processes of a distributed run.
    [[nodiscard]] virtual int process_rank() const { return 0; }
    [[nodiscard]] virtual int process_count() const { return 1; }
};

struct TimeLoopOptions {
    // > 0: this time step instead of courant x stable_dt (the step count rounded up so that it
    // lands on the end time); for studies that hold the time error fixed across meshes.
    double dt_override = 0.0;
};

// Runs `solver` through `scene` (collectively, in a distributed run: every process calls it).
// Throws BadInput (a step above the stability limit without --force), BlowUp or Interrupted.
[[nodiscard]] Results run_time_loop(SteppedSolver& solver, const Scene& scene, const RunContext& ctx,
                                    const std::string& method, const TimeLoopOptions& options = {});

}  // namespace wave
