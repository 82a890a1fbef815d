// The deal.II explicit FEM reference (formulation.md §4), behind a deal.II-free interface so that
// the front end, the tests and the benchmark compile without deal.II's headers.
//
// Vector FE_Q(p) on Gauss-Lobatto points, Gauss-Lobatto quadrature of p+1 points (diagonal mass),
// stiffness int eps(v):C:eps(u) applied matrix-free, central difference in time; the patch's u3
// DoFs are overwritten with s(t) profile(x1) (displacement source) or loaded by the traction
// p(t) profile(x1) (traction source). Runs on a parallel::distributed::Triangulation under mpirun.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "wave/cli.hpp"
#include "wave/results.hpp"
#include "wave/scene.hpp"
#include "wave/stable_dt.hpp"

namespace wave::fem {

// The numerics version of these kernels: raise it with any change that moves results beyond
// the regression tier (what it decides: wave::SolverDescription::numerics_version).
inline constexpr int numerics_version = 1;

// MPI (and deal.II's p4est/PETSc) set up for the life of the object: one per process, created
// before any other call here. Wraps Utilities::MPI::MPI_InitFinalize.
class MpiSession {
public:
    MpiSession(int& argc, char**& argv);
    ~MpiSession();
    MpiSession(const MpiSession&) = delete;
    MpiSession& operator=(const MpiSession&) = delete;
    [[nodiscard]] static int rank();
    [[nodiscard]] static int size();
    // The largest `value` over the ranks (collective): the one exit code every rank returns.
    [[nodiscard]] static int max_over_ranks(int value);

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

struct RunOptions {
    // > 0: use this time step instead of courant * dt_max (it must still fit the end time: the
    // step count is rounded up and dt shrunk to land on it). For convergence studies that keep
    // the time error equal across meshes.
    double dt_override = 0.0;
    // --mirror-x1: compute only the half x1 >= W/2 of a scene symmetric about x1 = W/2 (source
    // centred; the material is orthotropic in the axes, so u1 is odd and u3 even), with the
    // symmetry condition u1 = 0 on the plane (the u1 DoFs there held at zero; the shear traction
    // vanishes there naturally). Receivers and snapshot points at x1 < W/2 read the mirror image
    // (u1 negated); the energies are the whole body's (twice the half's). A source off the
    // middle is refused, naming source.center.
    bool mirror_x1 = false;
};

// The mesh of the scene: cells of size fem.cell_size whose faces contain the patch edges.
// Throws BadInput naming fem.cell_size when the size does not tile the domain or the patch.
struct MeshSize {
    unsigned n1 = 0;  // cells along x1
    unsigned n3 = 0;  // cells along x3
    double x0 = 0.0;  // x1 of the mesh's first face: W/2 with mirror_x1, else 0
};
[[nodiscard]] MeshSize check_mesh(const Scene& scene, bool mirror_x1 = false);

[[nodiscard]] std::int64_t count_dofs(const Scene& scene, bool mirror_x1 = false);
[[nodiscard]] double estimate_memory_bytes(const Scene& scene, bool mirror_x1 = false);

// Runs the scene (collectively on all MPI ranks); every rank returns the full Results (the
// receiver and snapshot values are summed over the ranks).
[[nodiscard]] Results run(const Scene& scene, const RunContext& ctx, const RunOptions& options = {});

// The stability estimate alone (collective): Lanczos on M^-1 K (M inner product) with the
// patch's u3 DoFs held (the operator the time loop actually advances).
[[nodiscard]] StableDt stable_dt(const Scene& scene, int threads = 1);

// K u through the matrix-free operator and through an assembled sparse matrix (same quadrature)
// on a random vector; one rank only.
struct OperatorComparison {
    std::size_t n_dofs = 0;
    double max_abs_difference = 0.0;
    double max_abs_value = 0.0;  // of the matrix-free K u
    double relative = 0.0;       // max_abs_difference / max_abs_value
    // |x.Ky - y.Kx| / (|x| |Ky|) for two random vectors: K is symmetric.
    double asymmetry = 0.0;
};
[[nodiscard]] OperatorComparison compare_matrix_free_with_sparse(const Scene& scene);

// One central-difference time step of the scene's mesh, for the benchmark: the matrix-free or the
// sparse-matrix stiffness (sparse: one rank only). No sampling, no source.
class StepBenchmark {
public:
    enum class Stiffness { matrix_free, sparse };
    StepBenchmark(const Scene& scene, Stiffness stiffness, int threads);
    ~StepBenchmark();
    StepBenchmark(const StepBenchmark&) = delete;
    StepBenchmark& operator=(const StepBenchmark&) = delete;
    void step();
    [[nodiscard]] std::size_t n_dofs() const;
    [[nodiscard]] double dt() const;
    [[nodiscard]] double checksum() const;  // keeps the work observable

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace wave::fem
