// Kernel identities of the MPS operator (tier: tiers::kernel) and conservation of
// linear momentum through a run of the real kernels.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <numbers>

#include "mps/model.hpp"
#include "mps/solver.hpp"
#include "../tiers.hpp"
#include "mps_test_util.hpp"

using namespace wave::mps;
using namespace wave::mps::testing;

namespace {

namespace tiers = wave::tiers;

// n0 on the stencil and the list path is the same sum of the same weights in another order: equal
// to a few ulp, tighter than the kernel tier.
constexpr double same_sum_other_order = 1e-14;
// sin of a uniform rotation recovered from the pair sums: round-off only (as tight as when written).
constexpr double sn_round_off = 1e-13;

// Particles at least `margin` lattice steps from every face (full support through `margin`
// chained neighbour passes).
bool interior(const ModelSettings& s, std::int64_t p, int margin) {
    const std::int64_t i = p % s.n1, k = p / s.n1;
    const int R = static_cast<int>(std::floor(s.re_over_l0));
    return i >= margin * R && i < s.n1 - margin * R && k >= margin * R && k < s.n3 - margin * R;
}

}  // namespace

// (S3): the MPS divergence (the particle strains) of a linear field is exact on interior
// particles when n0 is the interior value n0 = sum_j w_ij. With the seed's n0 (the mean over all
// particles, surface included) it is off by n0_interior / n0_mean on the same particles: that
// factor is printed, not hidden.
TEST(MpsKernels, StrainOfLinearFieldExactInterior) {
    for (auto path : {NeighbourPath::stencil, NeighbourPath::list}) {
        ModelSettings s = lattice(20, 16, path, Rotation::none);
        s.n0_interior = true;
        Operator op(s);
        const auto n = static_cast<std::size_t>(op.size());
        const double g11 = 3e-4, g13 = -2e-4, g31 = 1.5e-4, g33 = -5e-4;  // u_a = g_ab x_b
        std::vector<double> u1(n), u3(n), zero(n, 0.0), p1(n), p3(n);
        for (std::size_t p = 0; p < n; ++p) {
            u1[p] = g11 * op.x1()[p] + g13 * op.x3()[p];
            u3[p] = g31 * op.x1()[p] + g33 * op.x3()[p];
        }
        Coefficients c = op.coefficients();
        c.q11 = 1.0, c.q13 = 0.0, c.q33 = 0.0;  // P1 = e11
        stress_stencil(op.stencil(), c, u1, u3, zero, zero, p1, p3);
        if (path == NeighbourPath::list) stress_list(op.list(), c, u1, u3, zero, zero, p1, p3);
        Coefficients c3 = c;
        c3.q11 = 0.0, c3.q33 = 1.0;  // P3 = e33
        std::vector<double> q1(n), q3(n);
        if (path == NeighbourPath::list)
            stress_list(op.list(), c3, u1, u3, zero, zero, q1, q3);
        else
            stress_stencil(op.stencil(), c3, u1, u3, zero, zero, q1, q3);
        int checked = 0;
        for (std::size_t p = 0; p < n; ++p) {
            if (!interior(s, static_cast<std::int64_t>(p), 1)) continue;
            EXPECT_NEAR(p1[p], g11, tiers::kernel * std::abs(g11));
            EXPECT_NEAR(q3[p], g33, tiers::kernel * std::abs(g33));
            ++checked;
        }
        EXPECT_GT(checked, 100);
    }
    Operator mean(lattice(20, 16, NeighbourPath::stencil));
    std::printf("[ info ] n0 mean %.6f, interior %.6f: with n0 = mean the interior strain is %.4f x exact\n",
                mean.n0_mean_value(), mean.n0_interior_value(),
                mean.n0_interior_value() / mean.n0_mean_value());
}

// (S5): the midpoint divergence of a linear particle stress field diag(P1, P3) gives
// rho a = (dP1/dx1, dP3/dx3) exactly on interior particles (u = 0 isolates the term).
TEST(MpsKernels, MidpointDivergenceOfLinearStressExactInterior) {
    for (auto path : {NeighbourPath::stencil, NeighbourPath::list}) {
        ModelSettings s = lattice(20, 16, path, Rotation::none);
        s.n0_interior = true;
        Operator op(s);
        const auto n = static_cast<std::size_t>(op.size());
        std::vector<double> zero(n, 0.0), p1(n), p3(n), a1(n), a3(n);
        const double b1 = 7e9, b3 = -4e9;  // Pa per m
        for (std::size_t p = 0; p < n; ++p) {
            p1[p] = 1e5 + b1 * op.x1()[p] - 3e9 * op.x3()[p];
            p3[p] = -2e5 + 5e9 * op.x1()[p] + b3 * op.x3()[p];
        }
        const Coefficients& c = op.coefficients();
        if (path == NeighbourPath::list)
            acceleration_list(op.list(), c, zero, zero, zero, zero, p1, p3, a1, a3);
        else
            acceleration_stencil(op.stencil(), c, zero, zero, zero, zero, p1, p3, a1, a3);
        const double rho = s.material.rho;
        for (std::size_t p = 0; p < n; ++p) {
            if (!interior(s, static_cast<std::int64_t>(p), 1)) continue;
            EXPECT_NEAR(rho * a1[p], b1, tiers::kernel * std::abs(b1));
            EXPECT_NEAR(rho * a3[p], b3, tiers::kernel * std::abs(b3));
        }
    }
}

// (S4): the Laplacian term of a quadratic field is exact on interior particles. With
// C11 = C33 = 2 C55 and C13 = 0 the particle stress vanishes, so rho a = 2 C55 lap(u).
TEST(MpsKernels, LaplacianOfQuadraticFieldExactInterior) {
    for (auto path : {NeighbourPath::stencil, NeighbourPath::list}) {
        ModelSettings s = lattice(20, 16, path, Rotation::none, wave::Material{1000.0, 2e9, 0.0, 2e9, 1e9});
        s.n0_interior = true;
        Operator op(s);
        const auto n = static_cast<std::size_t>(op.size());
        std::vector<double> u1(n), u3(n), a1(n), a3(n);
        // u1 = 3 x1^2 + 2 x1 x3 - x3^2 (lap = 4), u3 = x1^2 + 5 x3^2 + 1e-3 x1 (lap = 12), in 1/m.
        for (std::size_t p = 0; p < n; ++p) {
            const double x = op.x1()[p], z = op.x3()[p];
            u1[p] = 3 * x * x + 2 * x * z - z * z;
            u3[p] = x * x + 5 * z * z + 1e-3 * x;
        }
        op.acceleration(u1, u3, a1, a3);
        const double g = 2.0 * s.material.C55 / s.material.rho;
        for (std::size_t p = 0; p < n; ++p) {
            if (!interior(s, static_cast<std::int64_t>(p), 1)) continue;
            EXPECT_NEAR(a1[p], g * 4.0, tiers::kernel * g * 4.0);
            EXPECT_NEAR(a3[p], g * 12.0, tiers::kernel * g * 12.0);
        }
    }
}

// A rigid translation and a rigid rotation by 30 degrees give zero acceleration on every
// particle, surface and corners included, for polar and bond, on both paths and on a jittered
// particle set. Scale: C11 / (rho l0), the acceleration of a unit strain change over one spacing.
// A finite rotation is a rigid motion of green_lagrange only (test_mps_kinematics: small_strain's
// rigid motions are the translations and the linearised rotations).
TEST(MpsKernels, RigidMotionGivesZeroAccelerationEverywhere) {
    struct Case {
        NeighbourPath path;
        double jitter;
    };
    for (Case cs : {Case{NeighbourPath::stencil, 0.0}, Case{NeighbourPath::list, 0.0},
                    Case{NeighbourPath::list, 0.3}}) {
        for (Rotation rot : {Rotation::polar, Rotation::bond}) {
            ModelSettings s = lattice(17, 11, cs.path, rot);
            s.jitter = cs.jitter;
            s.kinematics = Kinematics::green_lagrange;
            Operator op(s);
            const auto n = static_cast<std::size_t>(op.size());
            const double th = std::numbers::pi / 6.0, c = std::cos(th), sn = std::sin(th);
            const double xc = 0.7e-3, zc = 0.4e-3, t1 = 3e-5, t3 = -2e-5;
            std::vector<double> u1(n), u3(n), a1(n), a3(n);
            for (std::size_t p = 0; p < n; ++p) {
                const double x = op.x1()[p] - xc, z = op.x3()[p] - zc;
                u1[p] = (c - 1.0) * x - sn * z + t1;
                u3[p] = sn * x + (c - 1.0) * z + t3;
            }
            op.acceleration(u1, u3, a1, a3);
            const double scale = s.material.C11 / (s.material.rho * s.l0);
            EXPECT_LT(max_abs(a1) / scale, tiers::kernel) << to_string(rot) << " jitter " << cs.jitter;
            EXPECT_LT(max_abs(a3) / scale, tiers::kernel) << to_string(rot) << " jitter " << cs.jitter;
            // The rotation the kernel found is the imposed one, on every particle.
            for (std::size_t p = 0; p < n; ++p) ASSERT_NEAR(op.sn()[p], sn, sn_round_off);
            for (double& v : u1) v = t1;
            for (double& v : u3) v = t3;
            op.acceleration(u1, u3, a1, a3);
            EXPECT_EQ(max_abs(a1), 0.0);
            EXPECT_EQ(max_abs(a3), 0.0);
        }
    }
}

// Stencil and neighbour-list paths give the same accelerations to round-off on the same lattice,
// for every rotation option, on a random displacement field of wave-like size (1e-4 l0).
TEST(MpsKernels, StencilAndListAgree) {
    for (Rotation rot : {Rotation::polar, Rotation::bond, Rotation::none}) {
        Operator st(lattice(31, 23, NeighbourPath::stencil, rot));
        Operator nl(lattice(31, 23, NeighbourPath::list, rot));
        ASSERT_EQ(st.n_pairs(), nl.n_pairs());
        EXPECT_NEAR(st.n0(), nl.n0(), same_sum_other_order * st.n0());
        const auto n = static_cast<std::size_t>(st.size());
        std::vector<double> u1(n), u3(n), a1(n), a3(n), b1(n), b3(n);
        random_field(u1, 1e-8, 1), random_field(u3, 1e-8, 2);
        st.acceleration(u1, u3, a1, a3);
        nl.acceleration(u1, u3, b1, b3);
        const double scale = std::max(max_abs(a1), max_abs(a3));
        double diff = 0.0;
        for (std::size_t p = 0; p < n; ++p)
            diff = std::max({diff, std::abs(a1[p] - b1[p]), std::abs(a3[p] - b3[p])});
        EXPECT_LT(diff / scale, tiers::kernel) << to_string(rot);
        std::printf("[ info ] %s: stencil vs list max |da| / max |a| = %.2e\n", to_string(rot), diff / scale);
    }
}

// Both pair terms are antisymmetric in (i, j) and every particle has the same mass: total linear
// momentum keeps its initial value through a run with no source (tier: kernel, tiers::kernel relative
// to the momentum scale m sum |v|).
TEST(MpsKernels, LinearMomentumConserved) {
    one_thread();
    for (auto path : {NeighbourPath::stencil, NeighbourPath::list}) {
        ModelSettings s = lattice(30, 20, path);
        Operator op(s);
        const auto n = static_cast<std::size_t>(op.size());
        std::vector<double> u1(n), u3(n), v1(n), v3(n), a1(n), a3(n);
        random_field(u1, 1e-8, 3), random_field(u3, 1e-8, 4);
        random_field(v1, 1e-2, 5), random_field(v3, 1e-2, 6);
        auto momentum = [&](double& m1, double& m3, double& scale) {
            m1 = m3 = scale = 0.0;
            for (std::size_t p = 0; p < n; ++p) m1 += v1[p], m3 += v3[p], scale += std::hypot(v1[p], v3[p]);
        };
        double m1_0, m3_0, sc0;
        momentum(m1_0, m3_0, sc0);
        const double dt = 0.5 * stable_dt(s).dt.dt_max;
        for (int step = 0; step < 1000; ++step) {
            op.acceleration(u1, u3, a1, a3);
            (void)symplectic_euler(dt, a1, a3, v1, v3, u1, u3);
        }
        double m1, m3, sc;
        momentum(m1, m3, sc);
        EXPECT_LT(std::abs(m1 - m1_0) / sc, tiers::kernel);
        EXPECT_LT(std::abs(m3 - m3_0) / sc, tiers::kernel);
        std::printf("[ info ] momentum drift after 1000 steps: %.2e, %.2e (relative to sum |v|)\n",
                    std::abs(m1 - m1_0) / sc, std::abs(m3 - m3_0) / sc);
    }
}

// The stencil passes (their full-stencil rows with the shape fixed at compile time, and the edge
// columns and rows) against the list passes on the same pairs (stencil_neighbour_list: the same
// per-pair constants, summed in index order instead of by offset group), for every variant and
// every pass, on a random field (tier: kernel identities; the paths differ only in summation
// order, so the tier's round-off bound is tightened to kStencilListTolerance).
namespace {

constexpr double kStencilListTolerance = 1e-14;  // max |stencil - list| / max |list|, per output

double relative_difference(std::span<const double> a, std::span<const double> b) {
    double d = 0.0;
    for (std::size_t p = 0; p < a.size(); ++p) d = std::max(d, std::abs(a[p] - b[p]));
    const double scale = max_abs(b);
    return scale > 0.0 ? d / scale : d;
}

struct PathCase {
    Variant variant;
    double re_over_l0;
    Rotation rotation;
};

}  // namespace

TEST(MpsKernels, StencilPathsEqualListPathForEveryVariant) {
    // re = 2.1 and 3.1 run the compile-time shapes, re = 4.0 the shape read from the plan.
    const PathCase cases[] = {
        {Variant::seed, 2.1, Rotation::polar},      {Variant::seed, 2.1, Rotation::bond},
        {Variant::seed, 2.1, Rotation::none},       {Variant::seed, 3.1, Rotation::polar},
        {Variant::seed, 3.1, Rotation::bond},       {Variant::seed, 4.0, Rotation::polar},
        {Variant::corrected, 2.1, Rotation::polar}, {Variant::corrected, 3.1, Rotation::polar},
        {Variant::drp, 2.1, Rotation::polar},       {Variant::lsmps, 2.1, Rotation::polar},
        {Variant::lsmps, 3.1, Rotation::polar},
    };
    for (const PathCase& pc : cases)
    for (Kinematics kin : {Kinematics::small_strain, Kinematics::green_lagrange}) {
        ModelSettings s = lattice(37, 29, NeighbourPath::stencil, pc.rotation);
        s.variant = pc.variant, s.re_over_l0 = pc.re_over_l0, s.kinematics = kin;
        const Operator op(s);
        const NeighbourList nl = stencil_neighbour_list(op.stencil());
        const auto n = static_cast<std::size_t>(op.size());
        std::vector<double> u1(n), u3(n);
        random_field(u1, 1e-8, 3), random_field(u3, 1e-8, 4);
        std::vector<double> a1(n), a3(n), b1(n), b3(n);
        std::string what = std::string(to_string(pc.variant)) + " re " + std::to_string(pc.re_over_l0) + " " +
                           to_string(pc.rotation) + " " + to_string(kin);
        auto expect_equal = [&](const char* field, std::span<const double> st, std::span<const double> li) {
            const double d = relative_difference(st, li);
            EXPECT_LE(d, kStencilListTolerance) << what << ": " << field;
            EXPECT_GT(max_abs(li), 0.0) << what << ": " << field;
            return d;
        };
        double worst = 0.0;
        if (pc.variant == Variant::seed) {
            const Geometry& g = op.geometry();
            const Coefficients& c = op.coefficients();
            std::vector<double> cs(n), ss(n), cl(n), sl(n), ps1(n), ps3(n), pl1(n), pl3(n);
            rotation_stencil(op.stencil(), pc.rotation, g, u1, u3, RotationView{cs, ss});
            rotation_list(nl, pc.rotation, g, u1, u3, RotationView{cl, sl});
            if (pc.rotation != Rotation::none) worst = std::max(worst, expect_equal("sin", ss, sl));
            // cos - 1 is second order: zero in small_strain (its linearisation), on both paths.
            if (pc.rotation != Rotation::none && kin == Kinematics::green_lagrange)
                worst = std::max(worst, expect_equal("cos - 1", cs, cl));
            else {
                EXPECT_EQ(max_abs(cs), 0.0) << what;
                EXPECT_EQ(max_abs(cl), 0.0) << what;
            }
            // Each later pass from the same input fields, so that a difference is the pass's own.
            stress_stencil(op.stencil(), c, u1, u3, cl, sl, ps1, ps3);
            stress_list(nl, c, u1, u3, cl, sl, pl1, pl3);
            worst = std::max({worst, expect_equal("P1", ps1, pl1), expect_equal("P3", ps3, pl3)});
            acceleration_stencil(op.stencil(), c, u1, u3, cl, sl, pl1, pl3, a1, a3);
            acceleration_list(nl, c, u1, u3, cl, sl, pl1, pl3, b1, b3);
        } else if (pc.variant == Variant::lsmps) {
            const VariationalParams& vp = op.variational();
            const LsmpsGeometry& lg = op.lsmps_geometry();
            std::vector<double> ys(10 * n), yl(10 * n);
            lsmps_fit_stencil(op.stencil(), vp, lg, u1, u3, ys);
            lsmps_fit_list(nl, vp, lg, u1, u3, yl);
            worst = std::max(worst, expect_equal("Y", ys, yl));
            lsmps_force_stencil(op.stencil(), vp, lg, u1, u3, yl, a1, a3);
            lsmps_force_list(nl, vp, lg, u1, u3, yl, b1, b3);
        } else {
            const VariationalParams& vp = op.variational();
            const VariationalGeometry& g = op.variational_geometry();
            std::vector<double> ys[4], yl[4];
            for (auto& y : ys) y.resize(n);
            for (auto& y : yl) y.resize(n);
            variational_gradient_stencil(op.stencil(), vp, g, u1, u3, ys[0], ys[1], ys[2], ys[3]);
            variational_gradient_list(nl, vp, g, u1, u3, yl[0], yl[1], yl[2], yl[3]);
            for (int b = 0; b < 4; ++b) worst = std::max(worst, expect_equal("Y", ys[b], yl[b]));
            variational_force_stencil(op.stencil(), vp, g, u1, u3, yl[0], yl[1], yl[2], yl[3], a1, a3);
            variational_force_list(nl, vp, g, u1, u3, yl[0], yl[1], yl[2], yl[3], b1, b3);
        }
        worst = std::max({worst, expect_equal("a1", a1, b1), expect_equal("a3", a3, b3)});
        // The whole operator (all passes chained) through the model's own path.
        std::vector<double> c1(n), c3(n);
        Operator model(s);
        model.acceleration(u1, u3, c1, c3);
        if (pc.variant == Variant::seed) {  // the chained stencil passes against the chained list passes
            std::vector<double> cm(n), sn(n), p1(n), p3(n);
            rotation_list(nl, pc.rotation, op.geometry(), u1, u3, RotationView{cm, sn});
            stress_list(nl, op.coefficients(), u1, u3, cm, sn, p1, p3);
            acceleration_list(nl, op.coefficients(), u1, u3, cm, sn, p1, p3, b1, b3);
            worst = std::max({worst, expect_equal("a1 (chained)", c1, b1), expect_equal("a3 (chained)", c3, b3)});
        }
        std::printf("[ info ] %s: stencil vs list, worst max |d| / max |list| over the passes %.2e\n", what.c_str(),
                    worst);
    }
}

// The fused passes (kernels.hpp "Fused passes": tiles of rows, pass 1's intermediate in a per-thread
// buffer, the update fused into the force) against the unfused stencil passes, bit for bit (each
// particle's pairs are summed by the same code in the same order), and against the list path at
// kStencilListTolerance; on both lattices (the face lattice's volume pass reads the band's Y), with
// tile heights that do not divide the row count (and one taller than the lattice), on 1 and 2
// threads. The update's sums are cross-particle sums in another order: equal to round-off.
namespace {

struct ScriptedHook final : StepHook {
    // As the solver's traction: adds to a3 of a few top-row particles; records what it saw.
    std::vector<std::int64_t> at;
    double seen = 0.0;
    void before_update(std::span<double> a1, std::span<double> a3) override {
        seen = 0.0;
        for (const std::int64_t p : at) seen += a1[p], a3[p] += 1e3;
    }
};

bool bit_equal(std::span<const double> a, std::span<const double> b) {
    return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](double x, double y) {
               return std::bit_cast<std::uint64_t>(x) == std::bit_cast<std::uint64_t>(y);
           });
}

}  // namespace

//
// With the composite stencil (ModelSettings::composite, the solver's default: kernels.hpp
// CompositeStencil) the interior's a is one sum of other terms: a, u^{n+1} and v^{n+1} equal the
// unfused passes' to kCompositeTolerance instead of bit for bit (kernel-identity tier), the band
// next to the faces (which the passes still compute) bit for bit.
constexpr double kCompositeTolerance = 1e-14;  // max |composite - passes| / max |passes|, per output

TEST(MpsKernels, FusedPassesEqualUnfusedAndListPath) {
    const int saved = omp_get_max_threads();
    for (Variant v : {Variant::corrected, Variant::drp, Variant::lsmps}) {
        for (Boundary b : {Boundary::cell, Boundary::face}) {
          for (bool composite : {false, true}) {
            if (composite && v == Variant::lsmps) continue;  // lsmps has no composite stencil
            for (int threads : {1, 2}) {
                for (std::int64_t rows : {1, 3, 7, 40}) {
                    omp_set_num_threads(threads);
                    ModelSettings s = lattice(37, 29, NeighbourPath::stencil);
                    s.variant = v, s.boundary = b, s.tile_rows = rows, s.composite = composite;
                    ModelSettings su = s;
                    su.fused = false;
                    Operator fused(s), unfused(su);
                    ASSERT_EQ(composite, fused.variational_composite() != nullptr);
                    // Equal: bit for bit without the composite stencil, else to kCompositeTolerance.
                    auto same = [&](std::span<const double> x, std::span<const double> y) {
                        return composite ? relative_difference(x, y) <= kCompositeTolerance : bit_equal(x, y);
                    };
                    const std::string what = std::string(to_string(v)) + " " + to_string(b) + " lattice, " +
                                             (composite ? "composite, " : "") + std::to_string(threads) +
                                             " thread(s), tiles of " + std::to_string(rows);
                    const auto n = static_cast<std::size_t>(fused.size());
                    std::vector<double> u1(n), u3(n), v1(n), v3(n);
                    random_field(u1, 1e-8, 3), random_field(u3, 1e-8, 4);
                    random_field(v1, 1e-3, 5), random_field(v3, 1e-3, 6);

                    // Acceleration only.
                    std::vector<double> af1(n), af3(n), au1(n), au3(n), al1(n), al3(n);
                    fused.acceleration(u1, u3, af1, af3);
                    unfused.acceleration(u1, u3, au1, au3);
                    EXPECT_TRUE(same(af1, au1) && same(af3, au3)) << what << ": a fused vs unfused";
                    const NeighbourList nl = stencil_neighbour_list(fused.stencil());
                    const VariationalParams& vp = fused.variational();
                    if (v == Variant::lsmps) {
                        const LsmpsGeometry& lg = fused.lsmps_geometry();
                        std::vector<double> y(10 * n);
                        lsmps_fit_list(nl, vp, lg, u1, u3, y);
                        lsmps_force_list(nl, vp, lg, u1, u3, y, al1, al3);
                        if (b == Boundary::face)
                            lsmps_face_volumes(fused.stencil(), vp, lg, fused.volumes(), u1, u3, y, al1, al3);
                    } else {
                        const VariationalGeometry& g = fused.variational_geometry();
                        std::vector<double> y[4];
                        for (auto& f : y) f.resize(n);
                        variational_gradient_list(nl, vp, g, u1, u3, y[0], y[1], y[2], y[3]);
                        variational_force_list(nl, vp, g, u1, u3, y[0], y[1], y[2], y[3], al1, al3);
                        if (b == Boundary::face)
                            variational_face_volumes(fused.stencil(), vp, g, fused.volumes(), u1, u3, y[0], y[1],
                                                     y[2], y[3], al1, al3);
                    }
                    // lsmps on the face lattice: the unfused stencil path itself is 1.13e-14 from the
                    // list there (the volume pass takes off shares of the size of the force, the
                    // difference of the two paths' round-off stays), so twice the bound; the fused
                    // path equals the unfused bit for bit above.
                    const double tol = kStencilListTolerance * (v == Variant::lsmps && b == Boundary::face ? 2.0 : 1.0);
                    EXPECT_LE(relative_difference(af1, al1), tol) << what << ": a1 vs list";
                    EXPECT_LE(relative_difference(af3, al3), tol) << what << ": a3 vs list";
                    EXPECT_GT(max_abs(al1), 0.0);

                    if (threads == 1 && rows == 1)
                        std::printf("[ info ] %s: fused vs list max |d| / max |list| %.2e, %.2e\n", what.c_str(),
                                    relative_difference(af1, al1), relative_difference(af3, al3));
                    // A whole step with a hook: u^{n+1}, v^{n+1} and the band's a bit for bit.
                    std::vector<double> fv1 = v1, fv3 = v3, uv1 = v1, uv3 = v3;
                    std::vector<double> fn1(n), fn3(n), un1(n), un3(n);
                    ScriptedHook hf, hu;
                    for (std::int64_t i = 3; i < 9; ++i) hf.at.push_back(i), hu.at.push_back(i);
                    const UpdateSums sf = fused.step(1e-9, u1, u3, fv1, fv3, fn1, fn3, af1, af3, &hf);
                    const UpdateSums su_ = unfused.step(1e-9, u1, u3, uv1, uv3, un1, un3, au1, au3, &hu);
                    EXPECT_TRUE(same(fn1, un1) && same(fn3, un3)) << what << ": u^{n+1}";
                    EXPECT_TRUE(same(fv1, uv1) && same(fv3, uv3)) << what << ": v^{n+1}";
                    EXPECT_EQ(hf.seen, hu.seen) << what << ": the hook's a";
                    EXPECT_NEAR(sf.v2, su_.v2, 1e-13 * std::abs(su_.v2)) << what;
                    double ua_scale = 0.0;  // sum |u a|: the round-off scale of the cross-particle sum
                    for (std::size_t p = 0; p < n; ++p) ua_scale += std::abs(u1[p] * au1[p]) + std::abs(u3[p] * au3[p]);
                    EXPECT_NEAR(sf.ua, su_.ua, 1e-13 * ua_scale) << what;
                    // The unfused step is the update of symplectic_euler itself (au: a with the hook's terms).
                    std::vector<double> w1 = v1, w3 = v3, x1 = u1, x3 = u3;
                    (void)symplectic_euler(1e-9, au1, au3, w1, w3, x1, x3);
                    EXPECT_TRUE(bit_equal(x1, un1) && bit_equal(x3, un3)) << what << ": vs symplectic_euler";
                }
            }
          }
        }
    }
    omp_set_num_threads(saved);
}

// The seed's fused passes (rotation over T + 4R rows and stress over T + 2R rows in the tile
// buffer, the acceleration and the update of the tile's rows): the acceleration alone against the
// unfused stencil passes bit for bit and the list passes at kStencilListTolerance; the step against
// the unfused step bit for bit. Every rotation option, tile heights that do not divide the 29 rows,
// 1 and 2 threads.
TEST(MpsKernels, FusedSeedPassesEqualUnfusedAndListPath) {
    const int saved = omp_get_max_threads();
    for (Rotation rot : {Rotation::polar, Rotation::bond, Rotation::none}) {
        for (int threads : {1, 2}) {
            for (std::int64_t rows : {1, 3, 7, 40}) {
                omp_set_num_threads(threads);
                ModelSettings s = lattice(37, 29, NeighbourPath::stencil, rot);
                s.tile_rows = rows;
                ModelSettings su = s;
                su.fused = false;
                Operator fused(s), unfused(su);
                const std::string what = std::string(to_string(rot)) + ", " + std::to_string(threads) +
                                         " thread(s), tiles of " + std::to_string(rows);
                const auto n = static_cast<std::size_t>(fused.size());
                std::vector<double> u1(n), u3(n), v1(n), v3(n);
                random_field(u1, 1e-8, 3), random_field(u3, 1e-8, 4);
                random_field(v1, 1e-3, 5), random_field(v3, 1e-3, 6);
                const Stencil& st = fused.stencil();
                TileScratch ts;
                reserve_tiles(ts, rows, seed_tile_doubles(st, rows), threads);
                std::vector<double> af1(n), af3(n), au1(n), au3(n), al1(n), al3(n);
                (void)seed_fused_stencil(st, rot, fused.geometry(), fused.coefficients(), ts, u1, u3, af1, af3, nullptr);
                unfused.acceleration(u1, u3, au1, au3);
                EXPECT_TRUE(bit_equal(af1, au1) && bit_equal(af3, au3)) << what << ": a fused vs unfused";
                const NeighbourList nl = stencil_neighbour_list(st);
                std::vector<double> cm(n), sn(n), p1(n), p3(n);
                rotation_list(nl, rot, fused.geometry(), u1, u3, RotationView{cm, sn});
                stress_list(nl, fused.coefficients(), u1, u3, cm, sn, p1, p3);
                acceleration_list(nl, fused.coefficients(), u1, u3, cm, sn, p1, p3, al1, al3);
                EXPECT_LE(relative_difference(af1, al1), kStencilListTolerance) << what << ": a1 vs list";
                EXPECT_LE(relative_difference(af3, al3), kStencilListTolerance) << what << ": a3 vs list";

                std::vector<double> fv1 = v1, fv3 = v3, uv1 = v1, uv3 = v3;
                std::vector<double> fn1(n), fn3(n), un1(n), un3(n);
                ScriptedHook hf, hu;
                for (std::int64_t i = 3; i < 9; ++i) hf.at.push_back(i), hu.at.push_back(i);
                (void)fused.step(1e-9, u1, u3, fv1, fv3, fn1, fn3, af1, af3, &hf);
                (void)unfused.step(1e-9, u1, u3, uv1, uv3, un1, un3, au1, au3, &hu);
                EXPECT_TRUE(bit_equal(fn1, un1) && bit_equal(fn3, un3)) << what << ": u^{n+1}";
                EXPECT_TRUE(bit_equal(fv1, uv1) && bit_equal(fv3, uv3)) << what << ": v^{n+1}";
                EXPECT_EQ(hf.seen, hu.seen) << what << ": the hook's a";
            }
        }
    }
    omp_set_num_threads(saved);
}

// The composite stencils the variants measure (kernels.hpp CompositeStencil; kernel-identity tier):
// drp's axis stencil (offsets 1, 2 along each axis) composes to the axis pairs 1..4 of each axis and
// the four off-axis orbits (1|2, 1|2), the latter odd only (its K11, K33 there are exact zeros: no
// pair of axis offsets reaches a diagonal point in one component); corrected's 12 offsets (|di| + |dk| <= 2)
// reach the diamond |di| + |dk| <= 4 (41 points); both are mirror symmetric to round-off. Green-Lagrange (not linear) and
// composite = false have none.
TEST(MpsKernels, CompositeStencilShapes) {
    for (Variant v : {Variant::corrected, Variant::drp}) {
        ModelSettings s = lattice(37, 29, NeighbourPath::stencil);
        s.variant = v;
        const Operator op(s);
        const CompositeStencil* cs = op.variational_composite();
        ASSERT_NE(cs, nullptr) << to_string(v);
        EXPECT_EQ(cs->reach, 4) << to_string(v);
        bool even_off_axis = false;
        for (int o = 0; o < cs->nq; ++o) even_off_axis = even_off_axis || cs->qk11[o] != 0.0 || cs->qk33[o] != 0.0;
        std::printf("[ info ] %s: composite stencil of %d points (%d axis pairs, %d off-axis orbits%s)\n", to_string(v),
                    cs->points(), cs->na, cs->nq, even_off_axis ? " with an even part" : ", odd only");
        if (v == Variant::drp) {
            EXPECT_EQ(cs->na, 8);
            EXPECT_EQ(cs->nq, 4);
            EXPECT_FALSE(even_off_axis);
            // Its odd part is separable, K13(a, b) = s13 f(a) g(b): the gradient of one axis pass times
            // that of the other, so f = g = the ratio of drp's axis terms W_o dx_o at 2 l0 and l0,
            // (w2 / 4 l0^2) 2 l0 / (1 / l0) = w2 / 2.
            EXPECT_TRUE(cs->separable);
            EXPECT_NEAR(cs->sf[2], kDrpW2 / 2.0, 1e-12);
            EXPECT_NEAR(cs->sg[2], kDrpW2 / 2.0, 1e-12);
        } else {
            EXPECT_EQ(cs->na, 8);
            EXPECT_EQ(cs->nq, 6);
            EXPECT_TRUE(even_off_axis);
            EXPECT_FALSE(cs->separable);
        }
        s.composite = false;
        EXPECT_EQ(Operator(s).variational_composite(), nullptr);
        s.composite = true, s.kinematics = Kinematics::green_lagrange;
        EXPECT_EQ(Operator(s).variational_composite(), nullptr);
    }
}
