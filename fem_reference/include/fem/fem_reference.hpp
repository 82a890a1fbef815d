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
#include <string>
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
    // This process's rank and the number of processes as the launcher (mpirun, srun) states them
    // in the environment, before MPI is initialised: 0 and 1 without one. The solver checks its
    // input before it pays for MPI's start-up (about 0.8 s with OpenMPI), and these say which rank
    // speaks for all and how many share the cores.
    [[nodiscard]] static int launched_rank();
    [[nodiscard]] static int launched_size();
    // The largest `value` over the ranks (collective): the one exit code every rank returns.
    [[nodiscard]] static int max_over_ranks(int value);

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// The stiffness kernels (fem_solver --fem-kernel): "own", the project's cell-batched kernel
// (sum factorisation with kLanes cells in the SIMD lanes, compiled for baseline / AVX2 / AVX-512
// and picked at run time; axis-aligned rectangular cells, uniform or tensor-product graded), the
// default; "deal.ii", deal.II's MatrixFree / FEEvaluation (scalar in Debian's build, which has no
// SIMD width), kept as the oracle. Both apply the same discrete operator: results differ by
// summation order only.
inline const std::vector<std::string> kFemKernels{"own", "deal.ii"};

// The graded mesh's default growth factor (MeshSize, fem_solver --edge-growth).
inline constexpr double kEdgeGrowth = 1.5;

struct RunOptions {
    // One of kFemKernels. "own" falls back to "deal.ii" (with a message on stderr) where it does
    // not apply; the results attribute fem_kernel names the one that ran.
    std::string kernel = "own";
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
    // --edge-layers L, --edge-growth q: grade the mesh towards the patch edges (MeshSize).
    int edge_layers = 0;
    double edge_growth = kEdgeGrowth;
};

// The mesh of the scene: cells of size h = fem.cell_size whose faces contain the patch edges.
// Throws BadInput naming fem.cell_size when the size does not tile the domain or the patch.
//
// edge_layers = K >= 2 grades it towards the two singular points of the mixed face condition,
// the patch edges (x1 = c -+ w/2, x3 = 0), as a tensor product of graded columns and rows: beside
// each patch edge in x1 (both sides) and below the face in x3, K cells whose widths grow by
// edge_growth = q from the edge outwards and fill m cells of size h exactly (m the largest whole
// number for which the last graded cell is no wider than h), so that the faces beyond are the
// uniform mesh's. The smallest cell is h m (q - 1) / (q^K - 1). A ratio of cell size to distance
// from the edge bounded by about q - 1 over the whole graded region is what a geometric mesh gives
// a corner singularity (Babuska & Guo 1986; Schwab, p- and hp-Finite Element Methods, 1998,
// ch. 4); refining only the cell at the edge leaves its neighbours, of size h at distance h,
// carrying the singular error. The stable step shrinks about as the smallest cell does.
// K = 0 or 1 is the uniform mesh.
struct MeshSize {
    unsigned n1 = 0;  // cells along x1
    unsigned n3 = 0;  // cells along x3
    double x0 = 0.0;  // x1 of the mesh's first face: W/2 with mirror_x1, else 0
    int edge_layers = 0;
    double edge_growth = kEdgeGrowth;
    std::vector<double> x1_faces;  // n1 + 1 faces from x0 to W
    std::vector<double> x3_faces;  // n3 + 1 faces from 0 to H
    [[nodiscard]] bool graded() const { return edge_layers > 0; }
    // The cell whose interval [face_i, face_i+1) holds x (the last one for x at the far face);
    // a point on a face (to 1e-9 of the smallest cell) belongs to the cell after it.
    [[nodiscard]] static unsigned locate(const std::vector<double>& faces, double x);
};
[[nodiscard]] MeshSize check_mesh(const Scene& scene, bool mirror_x1 = false, int edge_layers = 0,
                                  double edge_growth = kEdgeGrowth);

[[nodiscard]] std::int64_t count_dofs(const Scene& scene, bool mirror_x1 = false, int edge_layers = 0,
                                      double edge_growth = kEdgeGrowth);
[[nodiscard]] double estimate_memory_bytes(const Scene& scene, bool mirror_x1 = false, int edge_layers = 0,
                                           double edge_growth = kEdgeGrowth);

// Runs the scene (collectively on all MPI ranks); every rank returns the full Results (the
// receiver and snapshot values are summed over the ranks).
[[nodiscard]] Results run(const Scene& scene, const RunContext& ctx, const RunOptions& options = {});

// The stability estimate alone (collective): Lanczos on M^-1 K (M inner product) with the
// patch's u3 DoFs held (the operator the time loop actually advances).
[[nodiscard]] StableDt stable_dt(const Scene& scene, int threads = 1,
                                 const std::string& kernel = kFemKernels[0], int edge_layers = 0);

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

// The own cell-batched kernel against deal.II's MatrixFree operator on the same mesh and DoFs
// (collective: any number of MPI ranks, `threads` threads for the own kernel): K u on a random
// vector (partition-independent), and the lumped mass. Max norms over all ranks.
struct KernelComparison {
    std::size_t n_dofs = 0;
    bool own_applies = false;       // false: the own kernel refused the mesh (why_not)
    std::string why_not;
    double stiffness_relative = 0.0;  // max |K_own u - K_dealii u| / max |K_dealii u|
    double mass_relative = 0.0;       // max |m_own - m_dealii| / max |m_dealii|
    std::uint64_t own_bits = 0;       // a hash of the bits of K_own u (this rank's entries): the
                                      // same on any number of threads (the batches' fixed order)
    bool into_zero_identical = false;  // vmult_into_zero on a zero vector gives vmult's bits
};
[[nodiscard]] KernelComparison compare_own_kernel_with_dealii(const Scene& scene, int threads = 1,
                                                             int edge_layers = 0,
                                                             double edge_growth = kEdgeGrowth);

// One central-difference time step of the scene's mesh, for the benchmark: a matrix-free or the
// sparse-matrix stiffness (sparse: one rank only). No sampling, no source.
class StepBenchmark {
public:
    // matrix_free: the solver's default kernel (kFemKernels[0]); dealii_matrix_free: deal.II's
    // MatrixFree operator; sparse: an assembled matrix.
    enum class Stiffness { matrix_free, sparse, dealii_matrix_free };
    StepBenchmark(const Scene& scene, Stiffness stiffness, int threads);
    ~StepBenchmark();
    StepBenchmark(const StepBenchmark&) = delete;
    StepBenchmark& operator=(const StepBenchmark&) = delete;
    void step();
    // K u alone (matrix-free only): the stiffness kernel without the update's memory traffic.
    void apply_stiffness();
    [[nodiscard]] std::size_t n_dofs() const;
    [[nodiscard]] double dt() const;
    [[nodiscard]] double checksum() const;  // keeps the work observable

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace wave::fem
