// mps_solver: the seed's MPS formulation (formulation.md §2) behind the suite's common front end.
#include <CLI/CLI.hpp>

#include "mps/kernels.hpp"
#include "mps/solver.hpp"
#include "wave/cli.hpp"
#include "wave/scene.hpp"

namespace {
struct Options {
    double re = 0.0;
    std::string n0, rotation, neighbours, variant, boundary, kinematics, patch_edge, stabilisation;
    double jitter = -1.0;
    bool source_at_face = false;
};
Options opt;
}  // namespace

int main(int argc, char** argv) {
    wave::SolverDescription d;
    d.method = "mps";
    d.numerics_version = wave::mps::numerics_version;
    d.summary = "MPS particle method for 2-D orthotropic elastic waves (Noguchi & Saitoh)";
    d.add_options = [](CLI::App& app) {
        app.add_option("--re", opt.re, "Influence radius re / l0 (scene mps.re_over_l0)");
        using wave::join_choices;
        app.add_option("--n0", opt.n0, "n0: " + join_choices(wave::kMpsN0) + " (scene mps.n0)")
            ->check(CLI::IsMember(wave::kMpsN0));
        app.add_option("--rotation", opt.rotation, "Rotation removal: " + join_choices(wave::kMpsRotations) +
                                                       " (scene mps.rotation)")
            ->check(CLI::IsMember(wave::kMpsRotations));
        app.add_option("--neighbours", opt.neighbours, "Neighbour path: " + join_choices(wave::kMpsNeighbours) +
                                                           " (scene mps.neighbours)")
            ->check(CLI::IsMember(wave::kMpsNeighbours));
        app.add_option("--variant", opt.variant, "Operator: " + join_choices(wave::kMpsVariants) +
                                                     " (scene mps.variant)");
        app.add_option("--boundary", opt.boundary, "Lattice: " + join_choices(wave::kMpsBoundaries) +
                                                       " (scene mps.boundary; face: variants only)")
            ->check(CLI::IsMember(wave::kMpsBoundaries));
        app.add_option("--kinematics", opt.kinematics,
                       "Equations: " + join_choices(wave::kMpsKinematics) +
                           " (scene mps.kinematics; small_strain: linear elastodynamics, the default)")
            ->check(CLI::IsMember(wave::kMpsKinematics));
        app.add_option("--patch-edge", opt.patch_edge,
                       "Displacement patch edges: " + join_choices(wave::kMpsPatchEdges) +
                           " (scene mps.patch_edge; auto: spring for the variants, prescribed for the seed)")
            ->check(CLI::IsMember(wave::kMpsPatchEdges));
        app.add_option("--stabilisation", opt.stabilisation,
                       "drp's stabilisation moduli: " + join_choices(wave::kMpsStabilisations) +
                           " (scene mps.stabilisation; axis: one per axis and component, from the material)")
            ->check(CLI::IsMember(wave::kMpsStabilisations));
        app.add_flag("--source-at-face", opt.source_at_face,
                     "Variants: impose the displacement source at the face (rows 0, 1 extrapolated)");
        app.add_option("--jitter", opt.jitter, "Seeded jitter of the initial positions (fraction of l0)");
    };
    d.apply_options = [](wave::Scene& s) {
        if (opt.re != 0.0) s.mps.re_over_l0 = opt.re;
        if (!opt.n0.empty()) s.mps.n0 = opt.n0;
        if (!opt.rotation.empty()) s.mps.rotation = opt.rotation;
        if (!opt.neighbours.empty()) s.mps.neighbours = opt.neighbours;
        if (opt.jitter >= 0.0) s.mps.jitter = opt.jitter;
        if (!opt.variant.empty()) s.mps.variant = opt.variant;
        if (!opt.boundary.empty()) s.mps.boundary = opt.boundary;
        if (!opt.kinematics.empty()) s.mps.kinematics = opt.kinematics;
        if (!opt.patch_edge.empty()) s.mps.patch_edge = opt.patch_edge;
        if (!opt.stabilisation.empty()) s.mps.stabilisation = opt.stabilisation;
    };
    d.estimate_memory_bytes = [](const wave::Scene& s) {
        const wave::mps::ModelSettings m = wave::mps::settings_from_scene(s);
        const double n = static_cast<double>(m.n1 * m.n3);
        const double snap = static_cast<double>(s.snapshots.times.size()) * 16.0 *
                            (s.width / s.snapshots.spacing + 1) * (s.height / s.snapshots.spacing + 1);
        return n * wave::mps::bytes_per_particle(m) + snap;
    };
    d.run = [](const wave::Scene& s, const wave::RunContext& ctx) {
        wave::mps::Solver solver(s, ctx, wave::mps::SolverOptions{opt.source_at_face});
        return solver.run();
    };
    return wave::solver_main(argc, argv, d);
}
