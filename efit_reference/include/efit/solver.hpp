// The EFIT reference solver (formulation.md §3) behind the shared time loop (wave/time_loop.hpp):
// setup() builds the staggered grid, advance(dt) is one leap-frog step, sample_receivers()
// reads the receiver displacements integrated from the velocities.
#pragma once

#include <cstdint>
#include <vector>

#include "efit/kernels.hpp"
#include "wave/cli.hpp"
#include "wave/results.hpp"
#include "wave/sampling.hpp"
#include "wave/scene.hpp"
#include "wave/stable_dt.hpp"
#include "wave/time_loop.hpp"

namespace efit {

// Cells along one side of length `length` at spacing h; throws wave::BadInput unless the length
// is a whole number of cells (the free faces must be cell faces).
[[nodiscard]] std::int64_t cells_along(double length, double h, const char* what);

// Power iteration on the discrete operator M^-1 K of the second-order form of the scheme
// (v'' = M^-1 D C D^T v, what the leap-frog integrates), via wave::estimate_stable_dt. No longer
// what a run uses (it cost up to half a run: as many operator applications as the run has steps,
// serially); kept as the oracle of the tests.
[[nodiscard]] wave::StableDt estimate_efit_stable_dt(const Layout& g, const Stiffness& c, double rho,
                                                    double h);

// The stability limit a run uses: the exact supremum of the homogeneous staggered grid's spectrum.
// Its dispersion relation is rho omega^2 = eig Gamma(a) with Gamma11 = C11 a1^2 + C55 a3^2,
// Gamma33 = C55 a1^2 + C33 a3^2, Gamma13 = (C13 + C55) a1 a3 and a_j = (2/h) sin(theta_j/2). For a
// unit w = (p, q), w.Gamma.w = C11 (p a1)^2 + C33 (q a3)^2 + 2 C13 (p a1)(q a3) + C55 (p a3 + q a1)^2
// grows with |a1| and |a3| once the sign of q makes p q (C13 + C55) >= 0, so the maximum is at
// theta = (pi, pi), a_j = 2/h: lambda_max = 4 / (rho h^2) * (s + sqrt(d^2 + (C13 + C55)^2)), with
// s = (C11 + C33)/2 + C55 and d = (C11 - C33)/2. The plate's grid with its free faces (and its mirror
// plane) has the mirror-symmetric modes of a larger periodic grid, so its spectrum lies below: the
// limit errs on the safe side, by 1e-4 of dt on the CI grids (tests/efit: the power iteration on
// finite grids). `safety` as the power iteration's (0.99), so that a run's dt stays what it was.
[[nodiscard]] wave::StableDt homogeneous_grid_stable_dt(const Stiffness& c, double rho, double h,
                                                        double safety = 0.99);

// Bytes a run of `scene` needs: the five fields, the displacement fields while snapshots are
// pending, and the snapshot storage (on half the plate's width with --mirror-x1).
[[nodiscard]] double estimate_memory_bytes(const wave::Scene& scene, bool mirror_x1 = false);

// A bilinear stencil on a node grid that extrapolates linearly (instead of clamping) over the
// up-to-half-cell strip between the outermost nodes and a face, so that values on the faces stay
// second-order accurate.
[[nodiscard]] wave::BilinearStencil face_stencil(const wave::RegularGrid& grid, double x1, double x3);

// Solver options beyond the scene (efit_solver's own flags).
struct EfitOptions {
    // --mirror-x1: compute only the half x1 >= W/2 of a scene symmetric about x1 = W/2 (source
    // centred; the material is orthotropic in the axes, so u1 is odd and u3 even), with a mirror
    // plane there (Layout::mirror_x0). Receivers and snapshot points at x1 < W/2 read the mirror
    // image (u1 negated); energies are doubled. Half the cells and the same histories.
    bool mirror_x1 = false;
    // --time-block: steps per temporal block (leapfrog_block); 0 = auto (block_steps_for), 1 =
    // none. Any value gives the same results bit for bit.
    std::int64_t time_block = 0;
};

// The automatic block length: as many steps as keep a block's wave fronts (about 4 rows a step,
// of the five fields and, while snapshots are pending, the two displacement fields) within
// `cache_bytes`, between 1 and 16 (docs/performance.md "Round 3"). 16 MB: on cfrp_plate's
// 0.00625 mm mirror half (8000-cell rows, 7 fields) blocks of 8 ran a 0.2 us run in 29.3 s against
// 34.3 s for the 4 an 8 MB budget gave, and 16 steps in 29.9 s.
[[nodiscard]] std::int64_t block_steps_for(const Layout& g, bool track_fields,
                                           double cache_bytes = 16.0 * 1024 * 1024);

class EfitSolver final : public wave::SteppedSolver {
public:
    EfitSolver(const wave::Scene& scene, const wave::RunContext& ctx, EfitOptions options = {});

    // The whole scene through the shared time loop (wave/time_loop.hpp), flushing subnormals.
    [[nodiscard]] wave::Results run();

    // SteppedSolver: the grid, the source, the samplers and the stable-dt estimate.
    [[nodiscard]] wave::StableDt setup() override;
    void start(const wave::TimePlan& plan) override;
    // One leap-frog step from t_n to t_{n+1} = t_n + dt (n = step()); the energy of level n
    // every output.energy_interval steps.
    bool advance(double dt, wave::StepEnergy& energy) override;
    // Temporal blocking (kernels.hpp leapfrog_block): up to block_steps() steps in one sweep of
    // wave fronts, the receivers and the displacement fields integrated inside it, bit for bit
    // advance()'s results.
    [[nodiscard]] std::int64_t block_steps() const override;
    void advance_block(double dt, std::int64_t m, std::span<wave::StepEnergy> energy,
                       std::span<std::uint8_t> have, std::span<double> u1, std::span<double> u3) override;
    void sample_receivers(std::span<double> u1, std::span<double> u3) override;
    void sample_snapshot(std::span<double> u1, std::span<double> u3) override;
    [[nodiscard]] std::int64_t n_unknowns() const override;
    [[nodiscard]] double spacing() const override { return h_; }
    void add_attributes(wave::Results& r, const wave::LoopTiming& timing) const override;
    // Checkpoint: the five fields, the displacement fields while snapshots are pending, the
    // receivers' running integrals and the counters.
    [[nodiscard]] bool can_checkpoint() const override { return true; }
    void save_state(wave::StateWriter& w) const override;
    void load_state(const wave::StateReader& r) override;

    [[nodiscard]] const wave::StableDt& stable() const { return stable_; }
    [[nodiscard]] const wave::TimePlan& plan() const { return plan_; }
    [[nodiscard]] const Layout& layout() const { return g_; }
    [[nodiscard]] std::int64_t step() const { return step_; }

private:
    // The patch's values (sigma33 or v3) for the step from t_n, into `values`, and the top
    // boundary that applies them.
    [[nodiscard]] TopBoundary top_boundary(double t_n, double dt, std::span<double> values) const;
    // The energy of level n from the sums of the step n -> n + 1 (true if computed), as advance().
    bool step_energy(std::int64_t n, const StepSums& sums, wave::StepEnergy& energy);
    // leapfrog_block's row hook: after velocity row k of the block's step s, the displacement
    // rows k and the receivers' values on row k.
    static void on_row(void* self, std::int64_t s, std::int64_t k);
    // The stencil that samples a node grid at (x1, x3), through the mirror plane if x1 < x0_;
    // sign = -1 for the odd component (u1) seen through the mirror.
    [[nodiscard]] wave::BilinearStencil sampler(const wave::RegularGrid& grid, double x1, double x3,
                                                bool odd, double& sign) const;

    const wave::Scene& scene_;
    wave::RunContext ctx_;
    EfitOptions opt_;
    double x0_ = 0.0;       // x1 of the grid's first face: W/2 with mirror_x1, else 0
    double mass_ = 1.0;     // 2 with mirror_x1: the energy of the whole body
    double h_ = 0.0;
    Layout g_;
    Stiffness c_;
    double rho_ = 0.0;
    wave::StableDt stable_;
    wave::TimePlan plan_;

    // The five fields (structure of arrays) and, while snapshots are pending, the displacements.
    std::vector<double> t11_, t33_, t13_, v1_, v3_;
    std::vector<double> u1_, u3_;
    bool track_fields_ = false;

    // Source patch: top-row v3 nodes [patch_begin_, patch_begin_ + profile_.size()).
    std::int64_t patch_begin_ = 0;
    std::vector<double> profile_;
    std::vector<double> source_values_;  // sigma33 (traction) or v3 (displacement) this step
    std::vector<double> row_sums_;       // leapfrog_step's per-row sums

    // Receivers: stencils on the v1 and v3 grids and the running displacement integrals.
    std::vector<wave::BilinearStencil> rec1_, rec3_;
    std::vector<double> rec_sign1_;  // -1 where a receiver reads u1 through the mirror
    std::vector<double> rec_u1_, rec_u3_;
    // Temporal blocking's receivers: per block step, receiver and component (v1, v3), the stencil's
    // four values gathered row by row from leapfrog_block's hook, and how many have arrived; the
    // step's increment is added when the last one does, with the same arithmetic as apply().
    struct Pending {
        double value[4] = {0.0, 0.0, 0.0, 0.0};
        int count = 0;
    };
    std::vector<Pending> pending_;  // [step][receiver][component]
    std::int64_t split_ = 0;        // leapfrog_block's split: no receiver stencil straddles it
    // Temporal blocking: the block length, and per block step its source values, its kernel step
    // and sums, the receivers at its new level; the step size of the block in flight.
    std::int64_t block_ = 1;
    std::vector<double> block_source_;
    std::vector<BlockStep> block_steps_;
    std::vector<StepSums> block_sums_;
    std::vector<double> block_row_sums_;
    std::vector<double> block_u1_, block_u3_;
    double block_dt_ = 0.0;
    // Snapshot sampling stencils on the common grid.
    std::vector<wave::BilinearStencil> snap1_, snap3_;
    std::vector<double> snap_sign1_;

    std::int64_t step_ = 0;
    double strain_sum_ = 0.0;       // sum T : C^-1 : T of T^{step}
    std::size_t snapshots_taken_ = 0;
    int energy_interval_ = 10;
};

[[nodiscard]] wave::Results run_efit(const wave::Scene& scene, const wave::RunContext& ctx,
                                    EfitOptions options = {});

}  // namespace efit
