// In-process checks of the FEM operator and its stability estimate.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <variant>

#include "../test_support.hpp"
#include "fem/fem_reference.hpp"
#include "mpi_environment.hpp"
#include "wave/cli.hpp"
#include "wave/results.hpp"
#include "wave/scene.hpp"

namespace {

using wave::testing_support::scene_path;

wave::Scene small_scene(int degree) {
    wave::Scene s = wave::parse_scene_file(scene_path("test/fem_stability.toml").string());
    s.fem.degree = degree;
    return s;
}

// Tier: kernel identity (~1e-12). The matrix-free stiffness (sum factorisation on the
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
        EXPECT_LT(c.relative, 1e-12) << "p = " << p;
        EXPECT_LT(c.asymmetry, 1e-12) << "p = " << p;
    }
}

// Tier: cross-method (~1e-2). The stability limit from the Lanczos estimate follows the mesh:
// on a similar uniform mesh the spectrum of M^-1 K scales as 1/h^2 except for what the larger
// cell count adds at the top (near-degenerate modes), so halving h halves the limit to ~1 %.
TEST(FemKernel, StableDtScalesWithCellSize) {
    wave::Scene a = small_scene(2);
    wave::Scene b = a;
    b.fem.cell_size = 0.5 * a.fem.cell_size;
    const wave::StableDt da = wave::fem::stable_dt(a);
    const wave::StableDt db = wave::fem::stable_dt(b);
    ASSERT_GT(da.lambda_max, 0.0);
    EXPECT_NEAR(db.dt_limit / da.dt_limit, 0.5, 0.005);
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

double attribute(const wave::Results& r, const std::string& key) {
    for (const auto& [k, v] : r.attributes)
        if (k == key) {
            if (const double* d = std::get_if<double>(&v)) return *d;
            if (const auto* i = std::get_if<std::int64_t>(&v)) return static_cast<double>(*i);
        }
    ADD_FAILURE() << "no attribute " << key;
    return 0.0;
}

const wave::ReceiverTrace* find_trace(const wave::Results& r, const std::string& name) {
    for (const auto& t : r.receivers)
        if (t.name == name) return &t;
    return nullptr;
}

// Tier: kernel identity (~1e-12). RunOptions::mirror_x1 computes only x1 >= W/2 with u1 = 0 on the
// plane x1 = W/2. The whole plate's solution is symmetric (u1 odd, u3 even), so its u1 DoFs on the
// plane are zero and every other DoF of the half moves as in the whole plate: the receivers (on the
// plane, right of it, and left of it read through the mirror), the snapshots and the energy equal
// the whole plate's up to round-off, at the same dt. The half's stability limit is its own
// operator's (symmetric modes only); it must not exceed the whole plate's. A source off the middle
// is refused, naming the key.
TEST(FemKernel, MirrorHalfEqualsWholePlate) {
    for (const char* kind : {"displacement", "traction"}) {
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
        const wave::Results whole = wave::fem::run(s, ctx);
        wave::fem::RunOptions o;
        o.mirror_x1 = true;
        const wave::Results natural = wave::fem::run(s, ctx, o);
        EXPECT_LE(attribute(natural, "stable_dt"), attribute(whole, "stable_dt") * (1.0 + 1e-12)) << kind;
        o.dt_override = attribute(whole, "dt");
        const wave::Results half = wave::fem::run(s, ctx, o);
        EXPECT_EQ(attribute(half, "n_cells") * 2, attribute(whole, "n_cells"));
        ASSERT_EQ(attribute(half, "n_steps"), attribute(whole, "n_steps"));
        double worst = 0.0;
        for (const auto& w : whole.receivers) {
            const wave::ReceiverTrace* m = find_trace(half, w.name);
            ASSERT_NE(m, nullptr) << w.name;
            ASSERT_EQ(w.t.size(), m->t.size());
            double scale = 0.0, err = 0.0;
            for (std::size_t i = 0; i < w.t.size(); ++i) {
                scale = std::max({scale, std::abs(w.u1[i]), std::abs(w.u3[i])});
                err = std::max({err, std::abs(w.u1[i] - m->u1[i]), std::abs(w.u3[i] - m->u3[i])});
            }
            ASSERT_GT(scale, 0.0) << w.name;
            worst = std::max(worst, err / scale);
            EXPECT_LT(err / scale, 1e-12) << kind << " " << w.name;
        }
        ASSERT_EQ(whole.snapshots.size(), half.snapshots.size());
        ASSERT_EQ(whole.snapshot_x1, half.snapshot_x1);
        for (std::size_t k = 0; k < whole.snapshots.size(); ++k) {
            const auto &a = whole.snapshots[k], &b = half.snapshots[k];
            ASSERT_EQ(a.u1.size(), b.u1.size());
            double scale = 0.0, err = 0.0;
            for (std::size_t q = 0; q < a.u1.size(); ++q) {
                scale = std::max({scale, std::abs(a.u1[q]), std::abs(a.u3[q])});
                err = std::max({err, std::abs(a.u1[q] - b.u1[q]), std::abs(a.u3[q] - b.u3[q])});
            }
            ASSERT_GT(scale, 0.0);
            worst = std::max(worst, err / scale);
            EXPECT_LT(err / scale, 1e-12) << kind << " snapshot " << k;
        }
        ASSERT_EQ(whole.energy.t.size(), half.energy.t.size());
        ASSERT_FALSE(whole.energy.t.empty());
        double emax = 0.0, eerr = 0.0;
        for (std::size_t i = 0; i < whole.energy.t.size(); ++i) {
            const double ew = whole.energy.kinetic[i] + whole.energy.strain[i];
            emax = std::max(emax, ew);
            eerr = std::max(eerr, std::abs(ew - half.energy.kinetic[i] - half.energy.strain[i]));
        }
        ASSERT_GT(emax, 0.0);
        EXPECT_LT(eerr / emax, 1e-12) << kind;
        std::printf("%s source: mirror half against the whole plate, worst %.3g (relative to max |u|), "
                    "energy %.3g; stable dt half / whole = %.9f\n", kind, worst, eerr / emax,
                    attribute(natural, "stable_dt") / attribute(whole, "stable_dt"));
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
