// In-process checks of the FEM operator and its stability estimate.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>

#include "../results_support.hpp"
#include "../test_support.hpp"
#include "../tiers.hpp"
#include "fem/fem_reference.hpp"
#include "mpi_environment.hpp"
#include "wave/cli.hpp"
#include "wave/results.hpp"
#include "wave/scene.hpp"

namespace {

namespace tiers = wave::tiers;
using wave::testing_support::scene_path;

// The own cell-batched kernel and deal.II's MatrixFree apply the same sums in another order: their
// K u agree to this fraction of max |K u| (a few ulps of the largest terms), far inside
// tiers::kernel.
constexpr double own_vs_dealii = 1e-14;

// Halving h halves the Lanczos stability limit up to what the finer mesh's extra near-degenerate
// modes add at the top of the spectrum: this fraction of the ratio 0.5.
constexpr double limit_scaling_with_h = 0.005;

wave::Scene small_scene(int degree) {
    wave::Scene s = wave::parse_scene_file(scene_path("test/fem_stability.toml").string());
    s.fem.degree = degree;
    return s;
}

// Tier: kernel identity (tiers::kernel). The matrix-free stiffness (sum factorisation on the
// Gauss-Lobatto points) and a sparse matrix assembled with FEValues on the same points apply the
// same bilinear form, so K u agrees to round-off on a random vector, for every degree; and K is
// symmetric (x.Ky = y.Kx), which the central difference's energy conservation rests on.
TEST(FemKernel, MatrixFreeEqualsSparseAndIsSymmetric) {
    for (int p = 1; p <= 6; ++p) {
        const wave::fem::OperatorComparison c = wave::fem::compare_matrix_free_with_sparse(small_scene(p));
        EXPECT_EQ(c.n_dofs, static_cast<std::size_t>(wave::fem::count_dofs(small_scene(p))));
        EXPECT_GT(c.max_abs_value, 0.0);
        std::printf("p = %d  n_dofs = %zu  |K_mf u - K_sparse u|/|K u| = %.3e  asymmetry = %.3e\n", p,
                    c.n_dofs, c.relative, c.asymmetry);
        EXPECT_LT(c.relative, tiers::kernel) << "p = " << p;
        EXPECT_LT(c.asymmetry, tiers::kernel) << "p = " << p;
    }
}

// Tier: kernel identity (own_vs_dealii, within tiers::kernel). The project's cell-batched kernel
// (cells in the SIMD lanes, run-time dispatch) equals deal.II's MatrixFree operator, its oracle:
// K u on a random vector and the lumped mass, for every degree, on steel and on CFRP-like
// (strongly orthotropic) stiffness, with 1 and 2 threads (the phases of the batches' chunks; K u
// bit for bit the same on both, and vmult_into_zero bit for bit vmult's). The mesh
// (20 x 10 cells) leaves the last batch of each row partly filled. Under mpirun -np 2 (as
// FemCli.OwnKernelOnTwoRanks runs it) the same on a mesh split in two: ghosts read and sent. And
// on the tensor-product mesh graded towards the patch edges (3 cells growing by 2 beside each edge:
// columns and rows of four widths, per-cell Jacobians in the lanes).
TEST(FemKernel, OwnKernelEqualsDealii) {
    struct Stiffness {
        const char* name;
        double rho, c11, c13, c33, c55;
    };
    const Stiffness materials[] = {{"steel", 7850.0, 282.7e9, 121.1e9, 282.7e9, 80.8e9},
                                   {"cfrp", 1600.0, 125.5e9, 8.0e9, 15.1e9, 6.5e9}};
    double worst = 0.0, worst_mass = 0.0;
    for (const Stiffness& m : materials) {
        for (int p = 1; p <= 6; ++p) {
            wave::Scene s = small_scene(p);
            s.material.rho = m.rho;
            s.material.C11 = m.c11;
            s.material.C13 = m.c13;
            s.material.C33 = m.c33;
            s.material.C55 = m.c55;
            for (int layers : {0, 3}) {
                std::uint64_t one_thread = 0;
                for (int threads : {1, 2}) {
                    const wave::fem::KernelComparison c =
                        wave::fem::compare_own_kernel_with_dealii(s, threads, layers, 2.0);
                    ASSERT_TRUE(c.own_applies) << c.why_not;
                    if (threads == 1) one_thread = c.own_bits;
                    EXPECT_EQ(c.own_bits, one_thread)
                        << m.name << " p = " << p << " layers " << layers << ": K u differs on 2 threads";
                    EXPECT_TRUE(c.into_zero_identical) << m.name << " p = " << p << " layers " << layers;
                    EXPECT_LT(c.stiffness_relative, own_vs_dealii)
                        << m.name << " p = " << p << " layers " << layers << " threads " << threads;
                    EXPECT_LT(c.mass_relative, own_vs_dealii)
                        << m.name << " p = " << p << " layers " << layers << " threads " << threads;
                    worst = std::max(worst, c.stiffness_relative);
                    worst_mass = std::max(worst_mass, c.mass_relative);
                    std::printf("%s p = %d edge layers %d threads %d n_dofs = %zu: |K_own u - K_dealii u|/|K u| "
                                "= %.3e, mass %.3e\n", m.name, p, layers, threads, c.n_dofs, c.stiffness_relative,
                                c.mass_relative);
                }
            }
        }
    }
    std::printf("own kernel against deal.II: worst K u %.3e, worst mass %.3e\n", worst, worst_mass);
    static_assert(own_vs_dealii <= tiers::kernel);
}

// Tier: limit_scaling_with_h (a 0.5 % bound). The stability limit from the Lanczos estimate follows the mesh:
// on a similar uniform mesh the spectrum of M^-1 K scales as 1/h^2 except for what the larger
// cell count adds at the top (near-degenerate modes), so halving h halves the limit to 0.5 %.
TEST(FemKernel, StableDtScalesWithCellSize) {
    wave::Scene a = small_scene(2);
    wave::Scene b = a;
    b.fem.cell_size = 0.5 * a.fem.cell_size;
    const wave::StableDt da = wave::fem::stable_dt(a);
    const wave::StableDt db = wave::fem::stable_dt(b);
    ASSERT_GT(da.lambda_max, 0.0);
    EXPECT_NEAR(db.dt_limit / da.dt_limit, 0.5, limit_scaling_with_h);
    EXPECT_DOUBLE_EQ(da.dt_max, 0.99 * da.dt_limit);
}

// Tier: input check. A cell size that leaves a patch edge inside a cell is refused naming the key.
TEST(FemKernel, CellSizeMustAlignWithThePatch) {
    wave::Scene s = small_scene(2);
    s.fem.cell_size = 0.3e-3;  // 20 mm / 0.3 mm is not whole
    try {
        (void)wave::fem::check_mesh(s);
        FAIL() << "accepted a cell size that does not tile the domain";
    } catch (const wave::BadInput& e) {
        EXPECT_NE(std::string(e.what()).find("fem.cell_size"), std::string::npos) << e.what();
    }
    s.fem.cell_size = 0.4e-3;  // tiles 20 x 10 mm but the patch edges sit at 9 and 11 mm
    EXPECT_THROW((void)wave::fem::check_mesh(s), wave::BadInput);
    s.fem.cell_size = 0.5e-3;
    EXPECT_NO_THROW((void)wave::fem::check_mesh(s));
}

// Tier: kernel identity (to round-off of the face coordinates, 1e-15 m). The graded mesh: beside
// each patch edge in x1 (both sides) and below the face, K widths growing by q outwards, the last
// no wider than h, over a whole number of cells h; beyond, the uniform faces x0 + k h. On the
// mirror half only the edge at x1 > W/2 is graded. Regions that would overlap (the two edges'
// inside the patch) are refused naming the option.
TEST(FemKernel, GradedMeshFaces) {
    wave::Scene s = small_scene(2);  // 20 x 10 mm, patch edges at 9 and 11 mm
    s.fem.cell_size = 0.25e-3;
    const double h = s.fem.cell_size, tol = 1e-15;
    for (const auto& [K, q] : {std::pair{2, 2.0}, std::pair{5, 1.5}, std::pair{8, 1.3}}) {
        const int L = K;  // the option's name
        const wave::fem::MeshSize g = wave::fem::check_mesh(s, false, L, q);
        ASSERT_EQ(g.x1_faces.size(), g.n1 + 1u);
        ASSERT_EQ(g.x3_faces.size(), g.n3 + 1u);
        EXPECT_NEAR(g.x1_faces.front(), 0.0, tol);
        EXPECT_NEAR(g.x1_faces.back(), 0.020, tol);
        EXPECT_NEAR(g.x3_faces.back(), 0.010, tol);
        std::vector<double> w;
        for (std::size_t i = 0; i + 1 < g.x1_faces.size(); ++i) w.push_back(g.x1_faces[i + 1] - g.x1_faces[i]);
        // Each edge is a face; outwards on both sides the widths grow by q until they reach the
        // uniform faces, which sit at multiples of h.
        for (double edge : {0.009, 0.011}) {
            const unsigned i = wave::fem::MeshSize::locate(g.x1_faces, edge);
            ASSERT_NEAR(g.x1_faces[i], edge, tol) << "the patch edge is a face";
            EXPECT_NEAR(w[i], w[i - 1], tol) << "the same smallest cell on both sides";
            EXPECT_NEAR(w[i + static_cast<std::size_t>(K) - 1] / w[i], std::pow(q, K - 1), 1e-9) << "K cells";
            EXPECT_LE(w[i + static_cast<std::size_t>(K) - 1], h * (1 + 1e-12)) << "the last no wider than h";
            EXPECT_GT(w[i + static_cast<std::size_t>(K) - 1], h / 2) << "m the largest";
            for (int side : {-1, 1}) {
                std::size_t k = side > 0 ? i : i - 1;
                double x = edge;
                while (std::abs(std::remainder(x - edge + side * w[k], h)) > 1e-9 * h) {
                    const std::size_t next = side > 0 ? k + 1 : k - 1;
                    EXPECT_NEAR(w[next] / w[k], q, 1e-9) << "L " << L << " edge " << edge << " side " << side;
                    x += side * w[k];
                    k = next;
                }
            }
        }
        for (std::size_t i = 0; i < w.size(); ++i) {
            const double x = g.x1_faces[i];
            if (x < 0.005 || x > 0.015) {  // far from the patch
                EXPECT_NEAR(w[i], h, 1e-9 * h) << "uniform away from the edges, at " << x;
            }
        }
        EXPECT_NEAR(g.x3_faces[1], w[wave::fem::MeshSize::locate(g.x1_faces, 0.011)], tol)
            << "the first row is as thin as the first column";
        EXPECT_EQ(wave::fem::MeshSize::locate(g.x3_faces, 0.0), 0u);
        EXPECT_EQ(wave::fem::MeshSize::locate(g.x3_faces, 0.010), g.n3 - 1u) << "the far face: the last cell";
        EXPECT_EQ(wave::fem::count_dofs(s, false, L, q),
                  2 * (static_cast<std::int64_t>(g.n1) * 2 + 1) * (static_cast<std::int64_t>(g.n3) * 2 + 1));
        const wave::fem::MeshSize half = wave::fem::check_mesh(s, true, L, q);
        EXPECT_NEAR(half.x1_faces.front(), 0.010, tol);
        EXPECT_EQ(2 * half.n1, g.n1) << "the half has half the columns";
    }
    const auto refused = [&](const wave::Scene& sc, int L, double q, const char* what) {
        try {
            (void)wave::fem::check_mesh(sc, false, L, q);
            ADD_FAILURE() << "accepted " << what;
        } catch (const wave::BadInput& e) {
            EXPECT_NE(std::string(e.what()).find("--edge-"), std::string::npos) << e.what();
        }
    };
    wave::Scene coarse = s;
    coarse.fem.cell_size = 1e-3;  // the patch is 2 cells: each edge's region would span 2 of them
    refused(coarse, 5, 1.5, "overlapping graded regions");
    refused(s, -1, 1.5, "a negative layer count");
    refused(s, 2, 1.0, "a growth of 1");
}

using wave::testing_support::attribute;

// Tier: kernel identity (tiers::kernel). RunOptions::mirror_x1 computes only x1 >= W/2 with u1 = 0 on the
// plane x1 = W/2. The whole plate's solution is symmetric (u1 odd, u3 even), so its u1 DoFs on the
// plane are zero and every other DoF of the half moves as in the whole plate: the receivers (on the
// plane, right of it, and left of it read through the mirror), the snapshots and the energy equal
// the whole plate's up to round-off, at the same dt. The half's stability limit is its own
// operator's (symmetric modes only); it must not exceed the whole plate's. A source off the middle
// is refused, naming the key.
TEST(FemKernel, MirrorHalfEqualsWholePlate) {
    for (const char* kind : {"displacement", "traction", "displacement, graded mesh"}) {
        wave::Scene s = wave::parse_scene_file(scene_path("test/fem_symmetry.toml").string());
        s.time.courant = 0.5;
        s.snapshots.times = {4e-6, 8e-6};
        s.snapshots.spacing = 2.5e-3;
        if (std::string(kind) == "traction") {
            s.source.kind = wave::SourceKind::traction;
            s.source.time_function.amplitude = 1e6;
        }
        wave::RunContext ctx;
        ctx.quiet = true;
        wave::fem::RunOptions o;
        o.edge_layers = std::string(kind).find("graded") != std::string::npos ? 3 : 0;
        o.edge_growth = 2.0;  // the region beside an edge one 2.5 mm cell: it fits the 5 mm patch
        const wave::Results whole = wave::fem::run(s, ctx, o);
        o.mirror_x1 = true;
        const wave::Results natural = wave::fem::run(s, ctx, o);
        // The half's operator is the whole's on its symmetric modes, so its lambda_max is no larger.
        // Each estimate is a Ritz value stopped when it grows by less than 1e-8 in 10 Lanczos
        // steps; on the graded mesh the whole plate's top is a near-degenerate pair (the two
        // edges' smallest cells), where it stops up to ~1e-7 short: the bound allows 1e-6 there.
        const double estimate = o.edge_layers > 0 ? 1e-6 : tiers::kernel;
        EXPECT_LE(attribute(natural, "stable_dt"), attribute(whole, "stable_dt") * (1.0 + estimate)) << kind;
        o.dt_override = attribute(whole, "dt");
        const wave::Results half = wave::fem::run(s, ctx, o);
        EXPECT_EQ(attribute(half, "n_cells") * 2, attribute(whole, "n_cells"));
        ASSERT_EQ(attribute(half, "n_steps"), attribute(whole, "n_steps"));
        ASSERT_EQ(whole.snapshot_x1, half.snapshot_x1);
        const auto d = wave::testing_support::expect_same_results(whole, half, tiers::kernel, kind);
        std::printf("%s source: mirror half against the whole plate, worst %.3g (relative to max |u|), "
                    "energy %.3g; stable dt half / whole = %.9f\n", kind, std::max(d.receivers, d.snapshots),
                    d.energy, attribute(natural, "stable_dt") / attribute(whole, "stable_dt"));
    }
    wave::Scene off = wave::parse_scene_file(scene_path("test/fem_symmetry.toml").string());
    off.source.center = 0.045;
    try {
        (void)wave::fem::check_mesh(off, true);
        ADD_FAILURE() << "an off-centre source was accepted with --mirror-x1";
    } catch (const wave::BadInput& e) {
        EXPECT_NE(std::string(e.what()).find("source.center"), std::string::npos) << e.what();
    }
}

}  // namespace
