// A stand-in solver for the front-end tests: it goes through wave::solver_main exactly as the
// three solvers do, and "solves" nothing: each receiver records the source time function delayed
// by the P travel time (so a reader can check the values), snapshots are zero fields. It lets the
// bad-input and results-file tests run before, and independently of, the real solvers.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include <CLI/CLI.hpp>

#include "wave/cli.hpp"
#include "wave/results.hpp"
#include "wave/scene.hpp"
#include "wave/stable_dt.hpp"
#include "wave/time_loop.hpp"

namespace {
int fail_at_step = -1;   // throw a std::runtime_error at this step
int blow_up_at = -1;     // report a blow-up at this step
double sleep_per_step = 0.0;

// Through the shared time loop like the three solvers: its state is the time level.
class Probe final : public wave::SteppedSolver {
public:
    explicit Probe(const wave::Scene& s) : s_(s), c_(s.material.c_max()) {}
    wave::StableDt setup() override {
        const double dt_max = 0.5 * s_.fem.cell_size / c_;
        return wave::stable_dt_from_lambda(std::pow(2.0 / dt_max, 2), 1.0, 1);
    }
    void start(const wave::TimePlan& plan) override { dt_ = plan.dt; }
    bool advance(double, wave::StepEnergy& e) override {
        if (n_ == fail_at_step) throw std::runtime_error("probe failure requested");
        e.norm = n_ == blow_up_at ? NAN : 1.0;
        if (sleep_per_step > 0) std::this_thread::sleep_for(std::chrono::duration<double>(sleep_per_step));
        ++n_;
        return true;
    }
    void sample_receivers(std::span<double> u1, std::span<double> u3) override {
        const double t = static_cast<double>(n_) * dt_;
        for (std::size_t k = 0; k < u1.size(); ++k) {
            const double d3 = std::hypot(s_.receivers[k].x1 - s_.source.center, s_.receivers[k].x3);
            u1[k] = 0.0;
            u3[k] = s_.source.time_function.value(t - d3 / c_);
        }
    }
    void sample_snapshot(std::span<double> u1, std::span<double> u3) override {
        std::fill(u1.begin(), u1.end(), 0.0);
        std::fill(u3.begin(), u3.end(), 1.0);
    }
    [[nodiscard]] std::int64_t n_unknowns() const override { return 0; }
    [[nodiscard]] double spacing() const override { return s_.fem.cell_size; }
    void add_attributes(wave::Results&, const wave::LoopTiming&) const override {}

private:
    const wave::Scene& s_;
    double c_;
    double dt_ = 0.0;
    std::int64_t n_ = 0;
};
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
        Probe probe(s);
        return wave::run_time_loop(probe, s, ctx, "probe");
    };
    return wave::solver_main(argc, argv, d);
}
