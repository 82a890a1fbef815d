// The MPS solver of a scene behind the shared time loop (wave/time_loop.hpp): setup() builds the
// model once, advance(dt) takes one symplectic Euler step (S13-S14) with the source imposed,
// sample_receivers() interpolates the particle displacements.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "mps/model.hpp"
#include "mps/patch_edge.hpp"
#include "wave/cli.hpp"
#include "wave/results.hpp"
#include "wave/scene.hpp"
#include "wave/stable_dt.hpp"
#include "wave/time_loop.hpp"

namespace wave::mps {

// The model settings a scene asks for (lattice from mps.spacing, path from mps.neighbours).
[[nodiscard]] ModelSettings settings_from_scene(const Scene& scene);

// Power iteration (wave::estimate_stable_dt) on the linearised step: y = -a(eps x)/eps = M^-1 K x.
// The lattice is capped at `cap` particles per side (same l0, re, faces and corners): the spectral
// radius is that of the grid-scale modes and does not depend on the plate's size once it spans a
// few stencils (measured: the limit on a 64 x 64 lattice is 0.45 % below that of 192 x 100, so a
// capped lattice errs on the safe side); `cap` <= 0 uses the full lattice.
struct StableDtResult {
    StableDt dt;
    std::int64_t n1 = 0, n3 = 0;  // the lattice it was computed on
};
// edge_spring_over_c33 > 0: the patch-edge spring (mps/patch_edge.hpp) of that stiffness on the top
// row's middle particle too (a local stiffening; the free neighbours it has there, where the scene's
// edge has prescribed ones, can only raise the spectrum: the estimate stays on the safe side).
[[nodiscard]] StableDtResult stable_dt(const ModelSettings& s, std::int64_t cap = 96, double edge_spring_over_c33 = 0.0);

// Options of the executable that are not scene keys.
struct SolverOptions {
    // Variants only: impose the displacement source at the face x3 = 0 (rows 0 and 1 extrapolated
    // linearly, 3/2 u_0 - 1/2 u_1 = s) instead of on the particle row at x3 = l0/2. Off by default:
    // the slaving u_0 = (s + u_1/2) / (3/2) makes the step non-symmetric (measured: energy growth
    // on scenes/hard/zinc, a 0.65 x lower observed limit on near_fluid for corrected).
    bool source_at_face = false;
};

class Solver final : public SteppedSolver, private StepHook {
public:
    Solver(const Scene& scene, const RunContext& ctx, SolverOptions opt = {});

    // The whole scene through the shared time loop (wave/time_loop.hpp).
    [[nodiscard]] Results run();

    // SteppedSolver: the model and its stable-dt estimate; the source particles and samplers.
    [[nodiscard]] StableDt setup() override;
    void start(const TimePlan& plan) override;
    // One step from t_n to t_{n+1}: a(u^n), v^{n+1} = v^n + dt a, u^{n+1} = u^n + dt v^{n+1},
    // then the source particles' r3 and v3 set to the source at t_{n+1}.
    bool advance(double dt, StepEnergy& energy) override;
    void sample_receivers(std::span<double> u1, std::span<double> u3) override;
    void sample_snapshot(std::span<double> u1, std::span<double> u3) override;
    [[nodiscard]] std::int64_t n_unknowns() const override { return 2 * op_->size(); }
    [[nodiscard]] double spacing() const override { return ms_.l0; }
    void add_attributes(Results& r, const LoopTiming& timing) const override;
    // Checkpoint: displacements, velocities and the step (the accelerations are recomputed from u).
    [[nodiscard]] bool can_checkpoint() const override { return true; }
    void save_state(StateWriter& w) const override;
    void load_state(const StateReader& r) override;

    [[nodiscard]] Operator& model() { return *op_; }

private:
    void impose_source(double t);
    // StepHook: the traction source on a(u^n) and the face lattice's u.a and v^n bookkeeping,
    // between the operator's force and the update (Operator::step).
    void before_update(std::span<double> a1, std::span<double> a3) override;

    const Scene& scene_;
    RunContext ctx_;
    SolverOptions opt_;
    ModelSettings ms_;
    std::unique_ptr<Operator> op_;
    std::vector<double> u1_, u3_, v1_, v3_, a1_, a3_;
    std::vector<double> un1_, un3_;  // u^{n+1} of a step, then swapped with u1_, u3_
    double step_t_ = 0.0, d_ua_ = 0.0;
    std::vector<std::int64_t> source_index_;
    std::vector<double> source_profile_;
    // Patch-edge springs (mps/patch_edge.hpp, a uniform patch): particle, k / (rho v l0^2); the
    // largest k / C33; how much wider (in l0) the patch would be with the sprung particles
    // prescribed; the calibration.
    std::vector<std::int64_t> spring_index_;
    std::vector<double> spring_rate_;
    std::string patch_edge_ = "prescribed";
    double edge_spring_max_ = 0.0, edge_width_l0_ = 0.0;
    PatchEdgeCalibration edge_calibration_;
    std::vector<double> traction_weight_;  // face lattice: patch length / (v l0) per source particle
    std::vector<double> old_v1_, old_v3_;  // the velocities of the particles with v < 1 (energy)
    Interpolator receivers_, snapshot_points_;
    StableDtResult sdt_;
    std::int64_t step_ = 0;
};

}  // namespace wave::mps
