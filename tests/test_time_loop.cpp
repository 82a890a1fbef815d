// The shared time loop (wave/time_loop.hpp) driven by a toy solver whose state is its step count,
// so that every sample says which time level it was taken at. Tier: kernel identities (the
// loop's bookkeeping is exact: integers and the same floating-point products as the solvers).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <variant>

#include "test_support.hpp"
#include "tiers.hpp"
#include "wave/monitor.hpp"
#include "wave/scene.hpp"
#include "wave/standard_attributes.hpp"
#include "wave/time_loop.hpp"

namespace {

constexpr double kernel_tier = wave::tiers::kernel;

wave::StableDt stable_dt(double dt_max) {
    return wave::stable_dt_from_lambda(std::pow(2.0 / (dt_max / 0.99), 2), 0.99, 5);
}

// --quiet, as the tests run it.
wave::RunContext quiet_context() {
    wave::RunContext ctx;
    ctx.quiet = true;
    return ctx;
}

class CountingSolver final : public wave::SteppedSolver {
public:
    wave::StableDt stable = stable_dt(1e-7);  // dt_max = 1e-7 s: 1 us is 10 steps at courant 1
    int processes = 1;            // sum_over_processes multiplies by this (a stand-in for ranks)
    double grow_after = 1e300;    // energy grows tenfold per step after this time (a blow-up)
    std::int64_t level = 0;       // the time level of the state
    double dt_seen = 0.0;
    int starts = 0;

    wave::StableDt setup() override { return stable; }
    void start(const wave::TimePlan& plan) override {
        level = 0;
        dt_seen = plan.dt;
        ++starts;
    }
    bool advance(double dt, wave::StepEnergy& e) override {
        const double t = static_cast<double>(level) * dt;
        e.kinetic = static_cast<double>(level);
        e.strain = 1.0;
        e.norm = t > grow_after ? std::pow(10.0, static_cast<double>(level)) : 1.0;
        ++level;
        return true;
    }
    void sample_receivers(std::span<double> u1, std::span<double> u3) override {
        for (std::size_t k = 0; k < u1.size(); ++k) u1[k] = static_cast<double>(level), u3[k] = static_cast<double>(k);
    }
    void sample_snapshot(std::span<double> u1, std::span<double> u3) override {
        for (std::size_t j = 0; j < u1.size(); ++j) u1[j] = static_cast<double>(level), u3[j] = -1.0;
    }
    [[nodiscard]] std::int64_t n_unknowns() const override { return 7; }
    [[nodiscard]] double spacing() const override { return 1e-4; }
    void add_attributes(wave::Results& r, const wave::LoopTiming& timing) const override {
        r.set("toy_steps", timing.n_steps);
    }
    void sum_over_processes(std::span<double> values) const override {
        for (double& v : values) v *= processes;
    }
};

wave::Scene base_scene() {
    wave::Scene s = wave::parse_scene_file(wave::testing_support::scene_path("steel_plate_ci.toml").string());
    s.time.end = 1e-6;
    s.time.courant = 1.0;
    s.snapshots.times.clear();
    s.output.receiver_interval = 3;
    s.output.energy = true;
    s.output.energy_interval = 4;
    return s;
}

const wave::AttributeValue* find(const wave::Results& r, std::string_view key) {
    for (const auto& [k, v] : r.attributes)
        if (k == key) return &v;
    return nullptr;
}

}  // namespace

// Receivers every receiver_interval steps and always at the last step, whatever the interval: 10
// steps at interval 3 sample levels 0, 3, 6, 9 and 10 (the last one used to be lost by the FEM).
TEST(TimeLoop, SamplesTheLastStepAtAnAwkwardInterval) {
    wave::Scene s = base_scene();
    CountingSolver solver;
    const wave::RunContext ctx = quiet_context();
    const wave::Results r = wave::run_time_loop(solver, s, ctx, "toy");
    ASSERT_EQ(std::get<std::int64_t>(*find(r, "n_steps")), 10);
    ASSERT_EQ(r.receivers.size(), s.receivers.size());
    for (const auto& tr : r.receivers) {
        ASSERT_EQ(tr.t.size(), 5u) << tr.name;
        const double levels[] = {0, 3, 6, 9, 10};
        for (std::size_t i = 0; i < 5; ++i) {
            EXPECT_EQ(tr.u1[i], levels[i]) << tr.name << " sample " << i;
            EXPECT_EQ(tr.t[i], levels[i] * solver.dt_seen) << tr.name << " sample " << i;
        }
        EXPECT_NEAR(tr.t.back(), s.time.end, kernel_tier * s.time.end);
    }
    // Energy every energy_interval steps, of levels 0, 4, 8 (the step's kinetic part is n).
    ASSERT_EQ(r.energy.t.size(), 3u);
    EXPECT_EQ(r.energy.kinetic[0], 0.0);
    EXPECT_EQ(r.energy.kinetic[1], 4.0);
    EXPECT_EQ(r.energy.kinetic[2], 8.0);
}

// Snapshots on their planned steps, each sampled exactly once, at its own level.
TEST(TimeLoop, SnapshotsOnTheirSteps) {
    wave::Scene s = base_scene();
    s.snapshots.times = {0.3e-6, 0.5e-6, 1e-6};
    CountingSolver solver;
    wave::RunContext ctx = quiet_context();
    const wave::Results r = wave::run_time_loop(solver, s, ctx, "toy");
    ASSERT_EQ(r.snapshots.size(), 3u);
    const double levels[] = {3, 5, 10};
    for (std::size_t k = 0; k < 3; ++k) {
        ASSERT_FALSE(r.snapshots[k].u1.empty());
        EXPECT_EQ(r.snapshots[k].u1.front(), levels[k]);
        EXPECT_EQ(r.snapshots[k].u1.size(), r.snapshot_x1.size() * r.snapshot_x3.size());
        EXPECT_NEAR(r.snapshots[k].t, s.snapshots.times[k], kernel_tier * s.time.end);
    }
}

// Every standard attribute the loop or the solver sets (common/standard_attributes.tsv) is set,
// with its declared type; the times add up: wall = set-up + stepping + gathering.
TEST(TimeLoop, SetsTheStandardAttributes) {
    wave::Scene s = base_scene();
    CountingSolver solver;
    wave::RunContext ctx = quiet_context();
    ctx.threads = 2;
    const wave::Results r = wave::run_time_loop(solver, s, ctx, "toy");
    int checked = 0;
    for (const wave::StandardAttribute& a : wave::standard_attributes) {
        if (a.set_by == "writer" || a.set_by == "front end") continue;
        const wave::AttributeValue* v = find(r, a.name);
        ASSERT_NE(v, nullptr) << a.name;
        if (a.type == "float") {
            EXPECT_TRUE(std::holds_alternative<double>(*v)) << a.name;
        }
        if (a.type == "int") {
            EXPECT_TRUE(std::holds_alternative<std::int64_t>(*v)) << a.name;
        }
        if (a.type == "str") {
            EXPECT_TRUE(std::holds_alternative<std::string>(*v)) << a.name;
        }
        ++checked;
    }
    EXPECT_GE(checked, 15);
    const auto num = [&](const char* k) { return std::get<double>(*find(r, k)); };
    EXPECT_LE(num("setup_time_s") + num("stepping_time_s"), num("wall_time_s"));
    EXPECT_EQ(num("stable_dt"), solver.stable.dt_max);
    EXPECT_EQ(num("stable_dt_limit"), solver.stable.dt_limit);
    EXPECT_EQ(std::get<std::int64_t>(*find(r, "n_unknowns")), 7);
    EXPECT_EQ(std::get<std::int64_t>(*find(r, "threads")), 2);
    EXPECT_EQ(std::get<std::int64_t>(*find(r, "toy_steps")), 10);  // the solver's own, after the loop's
    EXPECT_EQ(std::get<std::string>(*find(r, "stable_dt_method")), "power_iteration");
}

// A distributed run's samples are summed over the processes once, at the end; the energy and
// the interrupt flag once per step.
TEST(TimeLoop, SumsOverProcesses) {
    wave::Scene s = base_scene();
    CountingSolver solver;
    solver.processes = 2;
    const wave::RunContext ctx = quiet_context();
    const wave::Results r = wave::run_time_loop(solver, s, ctx, "toy");
    EXPECT_EQ(r.receivers[0].u1.back(), 20.0);
    EXPECT_EQ(r.receivers[1].u3.back(), 2.0);
    EXPECT_EQ(r.energy.kinetic[1], 8.0);
}

// The one stability guard: a step above stable_dt is refused without --force, naming the key.
TEST(TimeLoop, RefusesAStepAboveTheLimitWithoutForce) {
    wave::Scene s = base_scene();
    CountingSolver solver;
    wave::RunContext ctx = quiet_context();
    wave::TimeLoopOptions o;
    o.dt_override = 1.5e-7;
    try {
        (void)wave::run_time_loop(solver, s, ctx, "toy", o);
        FAIL() << "no BadInput";
    } catch (const wave::BadInput& e) {
        EXPECT_NE(std::string(e.what()).find("stable_dt"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("--force"), std::string::npos) << e.what();
    }
    ctx.force = true;
    const wave::Results r = wave::run_time_loop(solver, s, ctx, "toy", o);
    EXPECT_EQ(std::get<std::int64_t>(*find(r, "n_steps")), 7);  // ceil(1 us / 0.15 us)
    EXPECT_NEAR(std::get<double>(*find(r, "courant")), (1e-6 / 7) / solver.stable.dt_max, kernel_tier);
}

// The blow-up monitor sees every step's energy norm: growth past 10x the source's peak stops the
// run naming the step.
TEST(TimeLoop, StopsABlowUp) {
    wave::Scene s = base_scene();
    s.time.end = 5e-6;
    CountingSolver solver;
    solver.grow_after = s.source.time_function.support_end();
    const wave::RunContext ctx = quiet_context();
    EXPECT_THROW((void)wave::run_time_loop(solver, s, ctx, "toy"), wave::BlowUp);
}
