// The real fem_solver end to end: the CI scene, symmetry, energy, P arrival, stability limit vs
// observed blow-up, one MPI rank vs two.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "../test_support.hpp"
#include "../tiers.hpp"
#include "fem_test_util.hpp"

namespace {

namespace fs = std::filesystem;
namespace tiers = wave::tiers;

// Thresholds of single tests, with their reasons:
// A (25 mm deep) has seen the P pulse by 6 us: its peak is of the order of u0 = 0.5 um (m).
constexpr double ci_peak_at_a_min = 0.05e-6;
constexpr double ci_peak_at_a_max = 2e-6;
// The discrete energy after the pulse is constant up to the O((omega dt)^2) oscillation of its
// time-centred kinetic part, at courant 0.1 below this fraction.
constexpr double energy_oscillation_bound = 1e-3;
// The P arrival is the first time |u| exceeds this fraction of its peak (the raised cosine
// crosses it 0.036 T = 18 ns after its start, well inside the 1 % window).
constexpr double arrival_fraction = 0.05;
// The stability test runs 2 % below and 2 % above the predicted limit; rounding dt down onto the
// end time keeps the run below the limit by less than the further 0.5 %.
constexpr double below_limit = 0.98;
constexpr double above_limit = 1.02;
constexpr double end_time_rounding = 0.005;
using wave::fem_test::ResultsFile;
using wave::testing_support::executable;
using wave::testing_support::run_command;
using wave::testing_support::scene_path;

std::string out_path(const std::string& name) {
    return (fs::temp_directory_path() / ("test_fem_" + name + "_" + std::to_string(::getpid()) + ".h5")).string();
}

wave::testing_support::CommandResult fem(const std::string& scene, const std::string& out,
                                         const std::string& extra = "") {
    return run_command(executable("fem_solver") + " " + scene_path(scene).string() + " -o " + out +
                       " --quiet --threads 1 " + extra);
}

double max_abs(const std::vector<double>& v) {
    double m = 0.0;
    for (double x : v) m = std::max(m, std::abs(x));
    return m;
}

// Tier: contract. The CI scene runs through the real executable (short end time) and writes the
// common layout: the three receivers on one time axis, finite, with the P pulse at A, and the
// required attributes.
TEST(FemCli, SteelCiSceneEndToEnd) {
    const std::string out = out_path("ci");
    const auto r = fem("steel_plate_ci.toml", out, "--end 6e-6");
    ASSERT_EQ(r.code, 0) << r.output;
    ResultsFile f(out);
    ASSERT_TRUE(f.ok());
    const double n_steps = f.attribute("n_steps");
    EXPECT_GT(n_steps, 10);
    EXPECT_NEAR(f.attribute("dt") * n_steps, 6e-6, tiers::kernel * 6e-6);
    EXPECT_EQ(f.attribute("degree"), 2.0);
    EXPECT_GT(f.attribute("n_unknowns"), 0.0);
    EXPECT_LE(f.attribute("dt"), f.attribute("stable_dt") * 0.5 * (1 + tiers::kernel));
    // A missing attribute is an error naming it, not a value.
    try {
        (void)f.attribute("no_such_attribute");
        ADD_FAILURE() << "a missing attribute was read as a value";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("no_such_attribute"), std::string::npos) << e.what();
    }
    for (const char* name : {"A", "B", "C"}) {
        const auto t = f.dataset(std::string("/receivers/") + name + "/t");
        const auto u3 = f.dataset(std::string("/receivers/") + name + "/u3");
        ASSERT_EQ(t.size(), static_cast<std::size_t>(n_steps) + 1) << name;
        ASSERT_EQ(u3.size(), t.size()) << name;
        for (double v : u3) ASSERT_TRUE(std::isfinite(v)) << name;
    }
    const double a = max_abs(f.dataset("/receivers/A/u3"));
    EXPECT_GT(a, ci_peak_at_a_min);
    EXPECT_LT(a, ci_peak_at_a_max);
    fs::remove(out);
}

// Tier: input check. A cell size that does not tile the plate is exit 2, naming fem.cell_size,
// and leaves no file.
TEST(FemCli, BadCellSizeIsRefused) {
    const std::string out = out_path("bad");
    const auto r = fem("steel_plate_ci.toml", out, "--spacing 0.7e-3");
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find("fem.cell_size"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(out));
}

// Tier: kernel identity (tiers::kernel of the peak). The plate, the patch and the mesh are symmetric
// about x1 = 50 mm: u1 is odd and u3 even there, so mirrored receivers agree up to the sign of
// u1 and u1 vanishes on the axis (A), to round-off.
TEST(FemCli, SymmetricAboutTheCentre) {
    const std::string out = out_path("sym");
    const auto r = fem("test/fem_symmetry.toml", out);
    ASSERT_EQ(r.code, 0) << r.output;
    ResultsFile f(out);
    for (const auto& [a, b] : {std::pair{"C", "Cm"}, std::pair{"D", "Dm"}}) {
        const auto u1a = f.dataset(std::string("/receivers/") + a + "/u1");
        const auto u1b = f.dataset(std::string("/receivers/") + b + "/u1");
        const auto u3a = f.dataset(std::string("/receivers/") + a + "/u3");
        const auto u3b = f.dataset(std::string("/receivers/") + b + "/u3");
        const double peak = std::max(max_abs(u1a), max_abs(u3a));
        ASSERT_GT(peak, 0.0);
        double odd = 0.0, even = 0.0;
        for (std::size_t i = 0; i < u1a.size(); ++i) {
            odd = std::max(odd, std::abs(u1a[i] + u1b[i]));
            even = std::max(even, std::abs(u3a[i] - u3b[i]));
        }
        EXPECT_LT(odd / peak, tiers::kernel) << a;
        EXPECT_LT(even / peak, tiers::kernel) << a;
    }
    EXPECT_LT(max_abs(f.dataset("/receivers/A/u1")), tiers::kernel * max_abs(f.dataset("/receivers/A/u3")));
    fs::remove(out);
}

// Physical bound (energy_oscillation_bound). After the pulse (t > T) the patch is clamped at s = 0 and every face
// is free: no work is done, and the discrete energy 1/2 v.Mv + 1/2 u.Ku is constant up to the
// O((omega dt)^2) oscillation of its time-centred kinetic part, here (courant 0.1) below 1e-3.
TEST(FemCli, EnergyConstantAfterThePulse) {
    const std::string out = out_path("energy");
    const auto r = fem("test/fem_symmetry.toml", out);
    ASSERT_EQ(r.code, 0) << r.output;
    ResultsFile f(out);
    const auto t = f.dataset("/energy/t");
    const auto k = f.dataset("/energy/kinetic");
    const auto s = f.dataset("/energy/strain");
    ASSERT_GT(t.size(), 100u);
    double lo = 1e300, hi = 0.0;
    for (std::size_t i = 0; i < t.size(); ++i)
        if (t[i] > 0.5e-6) lo = std::min(lo, k[i] + s[i]), hi = std::max(hi, k[i] + s[i]);
    ASSERT_GT(lo, 0.0);
    EXPECT_LT((hi - lo) / lo, energy_oscillation_bound) << "min " << lo << " max " << hi;
    fs::remove(out);
}

// Tier: cross-method (analytic, tiers::cross_method). The direct P wave reaches A (25 mm below the patch centre, the nearest
// patch point) at 25 mm / c_P = 4.166 us. Arrival = first time |u| exceeds 5 % of its peak before
// the S wave (the raised cosine itself crosses 5 % of its peak 0.036 T = 18 ns after its start,
// well inside the 1 % = 42 ns window).
TEST(FemCli, PArrivalAtA) {
    const std::string out = out_path("arrival");
    const auto r = fem("test/fem_arrival.toml", out);
    ASSERT_EQ(r.code, 0) << r.output;
    ResultsFile f(out);
    const auto t = f.dataset("/receivers/A/t");
    const auto u1 = f.dataset("/receivers/A/u1");
    const auto u3 = f.dataset("/receivers/A/u3");
    std::vector<double> u(t.size());
    double peak = 0.0;
    for (std::size_t i = 0; i < t.size(); ++i) {
        u[i] = std::hypot(u1[i], u3[i]);
        peak = std::max(peak, u[i]);
    }
    std::size_t i = 0;
    while (i < u.size() && u[i] < arrival_fraction * peak) ++i;
    ASSERT_LT(i, u.size());
    const double expected = 0.025 / 6001.0;
    EXPECT_NEAR(t[i] / expected, 1.0, tiers::cross_method) << "arrival " << t[i] << " s";
    fs::remove(out);
}

// Tier: cross-method (tiers::cross_method). The predicted limit dt_limit = 2 / omega_max is where the run turns
// unstable: 2 % below it the run finishes, 2 % above it blows up (exit 3, no file). dt_max is
// 0.99 dt_limit, so courant c runs at dt = 0.99 c dt_limit (rounded down onto the end time).
TEST(FemCli, PredictedLimitMatchesObservedBlowUp) {
    const std::string below = out_path("below"), above = out_path("above");
    const auto ok = fem("test/fem_stability.toml", below, "--force --courant " + std::to_string(below_limit / 0.99));
    ASSERT_EQ(ok.code, 0) << ok.output;
    ResultsFile f(below);
    const double ratio = f.attribute("dt") / f.attribute("stable_dt_limit");
    EXPECT_GT(ratio, below_limit - end_time_rounding);
    EXPECT_LE(ratio, below_limit * (1 + tiers::kernel));
    const auto bad = fem("test/fem_stability.toml", above, "--force --courant " + std::to_string(above_limit / 0.99));
    EXPECT_EQ(bad.code, 3) << bad.output;
    EXPECT_NE(bad.output.find("blew up"), std::string::npos) << bad.output;
    EXPECT_FALSE(fs::exists(above));
    fs::remove(below);
}

// Tier: regression (tiers::regression). Two MPI ranks (a parallel::distributed mesh split in two) give
// the receiver histories of one rank: the same operator, the same stability estimate (its start
// vector depends on DoF positions, not numbers), sums in a different order only.
TEST(FemCli, OneRankEqualsTwoRanks) {
    const std::string one = out_path("np1"), two = out_path("np2");
    const std::string args = scene_path("steel_plate_ci.toml").string() + " --quiet --threads 1 --end 6e-6 -o ";
    const std::string mpirun = "mpirun --allow-run-as-root --oversubscribe -np ";
    const auto r1 = run_command(mpirun + "1 " + executable("fem_solver") + " " + args + one);
    ASSERT_EQ(r1.code, 0) << r1.output;
    const auto r2 = run_command(mpirun + "2 " + executable("fem_solver") + " " + args + two);
    ASSERT_EQ(r2.code, 0) << r2.output;
    ResultsFile a(one), b(two);
    EXPECT_EQ(b.attribute("mpi_ranks"), 2.0);
    EXPECT_EQ(a.attribute("n_steps"), b.attribute("n_steps"));
    EXPECT_NEAR(a.attribute("dt") / b.attribute("dt"), 1.0, tiers::kernel);
    for (const char* name : {"A", "B", "C"}) {
        for (const char* c : {"u1", "u3"}) {
            const auto x = a.dataset(std::string("/receivers/") + name + "/" + c);
            const auto y = b.dataset(std::string("/receivers/") + name + "/" + c);
            ASSERT_EQ(x.size(), y.size());
            const double peak = std::max(max_abs(a.dataset(std::string("/receivers/") + name + "/u1")),
                                         max_abs(a.dataset(std::string("/receivers/") + name + "/u3")));
            double diff = 0.0;
            for (std::size_t i = 0; i < x.size(); ++i) diff = std::max(diff, std::abs(x[i] - y[i]));
            EXPECT_LT(diff / peak, tiers::regression) << name << " " << c;
        }
    }
    fs::remove(one);
    fs::remove(two);
}

// Tier: kernel identity (the in-process test's own_vs_dealii). FemKernel.OwnKernelEqualsDealii
// under mpirun -np 2: the own kernel on a mesh split between two ranks (ghost values read,
// ghost contributions sent to their owners) equals deal.II's MatrixFree operator.
TEST(FemCli, OwnKernelOnTwoRanks) {
    const std::string test_exe = std::string(WAVE_BIN_DIR) + "/../tests/test_fem_kernel";
    const auto r = run_command("mpirun --allow-run-as-root --oversubscribe -np 2 " + test_exe +
                               " --gtest_color=no --gtest_filter=FemKernel.OwnKernelEqualsDealii");
    EXPECT_EQ(r.code, 0) << r.output;
    EXPECT_NE(r.output.find("[  PASSED  ] 1 test"), std::string::npos) << r.output;
}

// Tier: regression (tiers::regression). The whole solver with either kernel (--fem-kernel) on two
// ranks: the same histories up to summation order, and the attribute fem_kernel says which ran.
TEST(FemCli, KernelsAgreeOnTwoRanks) {
    const std::string own = out_path("kernel_own"), ref = out_path("kernel_dealii");
    const std::string args = scene_path("steel_plate_ci.toml").string() + " --quiet --threads 1 --end 6e-6 -o ";
    const std::string mpirun = "mpirun --allow-run-as-root --oversubscribe -np 2 " + executable("fem_solver") + " ";
    const auto r1 = run_command(mpirun + args + own + " --fem-kernel own");
    ASSERT_EQ(r1.code, 0) << r1.output;
    const auto r2 = run_command(mpirun + args + ref + " --fem-kernel deal.ii");
    ASSERT_EQ(r2.code, 0) << r2.output;
    ResultsFile a(own), b(ref);
    ASSERT_EQ(a.attribute("n_steps"), b.attribute("n_steps"));
    EXPECT_NEAR(a.attribute("dt") / b.attribute("dt"), 1.0, tiers::kernel);
    double worst = 0.0;
    for (const char* name : {"A", "B", "C"}) {
        const std::string base = std::string("/receivers/") + name + "/";
        const double peak = std::max(max_abs(b.dataset(base + "u1")), max_abs(b.dataset(base + "u3")));
        for (const char* c : {"u1", "u3"}) {
            const auto x = a.dataset(base + c), y = b.dataset(base + c);
            ASSERT_EQ(x.size(), y.size());
            double diff = 0.0;
            for (std::size_t i = 0; i < x.size(); ++i) diff = std::max(diff, std::abs(x[i] - y[i]));
            EXPECT_LT(diff / peak, tiers::regression) << name << " " << c;
            worst = std::max(worst, diff / peak);
        }
    }
    std::printf("own against deal.II kernel, 2 ranks, steel_plate_ci 6 us: worst receiver difference %.3e\n", worst);
    EXPECT_EQ(a.string_attribute("fem_kernel"), "own");
    EXPECT_EQ(b.string_attribute("fem_kernel"), "deal.ii");
    fs::remove(own);
    fs::remove(ref);
}

// Tier: kernel identity (tiers::kernel). The report's reference levels run on the mirror half under
// mpirun -np 2 (fem_solver --mirror-x1): the mirror plane's u1 DoFs are held on whichever rank
// owns them, so two ranks on the half give the whole plate's histories (both sides of the plane,
// and on it) and energy, as one rank does.
TEST(FemCli, MirrorHalfOnTwoRanksEqualsWholePlate) {
    const std::string whole = out_path("mirror_whole"), half = out_path("mirror_np2");
    const auto r1 = fem("test/fem_symmetry.toml", whole);
    ASSERT_EQ(r1.code, 0) << r1.output;
    const auto r2 = run_command("mpirun --allow-run-as-root --oversubscribe -np 2 " + executable("fem_solver") + " " +
                                scene_path("test/fem_symmetry.toml").string() + " --quiet --threads 1 --mirror-x1 -o " + half);
    ASSERT_EQ(r2.code, 0) << r2.output;
    ResultsFile a(whole), b(half);
    EXPECT_EQ(b.attribute("mpi_ranks"), 2.0);
    EXPECT_EQ(b.attribute("n_cells") * 2, a.attribute("n_cells"));
    ASSERT_EQ(a.attribute("n_steps"), b.attribute("n_steps"));
    for (const char* name : {"A", "C", "Cm", "D", "Dm"}) {
        const std::string base = std::string("/receivers/") + name + "/";
        const double peak = std::max(max_abs(a.dataset(base + "u1")), max_abs(a.dataset(base + "u3")));
        ASSERT_GT(peak, 0.0) << name;
        for (const char* c : {"u1", "u3"}) {
            const auto x = a.dataset(base + c), y = b.dataset(base + c);
            ASSERT_EQ(x.size(), y.size());
            double diff = 0.0;
            for (std::size_t i = 0; i < x.size(); ++i) diff = std::max(diff, std::abs(x[i] - y[i]));
            EXPECT_LT(diff / peak, tiers::kernel) << name << " " << c;
        }
    }
    const auto ka = a.dataset("/energy/kinetic"), sa = a.dataset("/energy/strain");
    const auto kb = b.dataset("/energy/kinetic"), sb = b.dataset("/energy/strain");
    ASSERT_EQ(ka.size(), kb.size());
    double emax = 0.0, eerr = 0.0;
    for (std::size_t i = 0; i < ka.size(); ++i) {
        emax = std::max(emax, ka[i] + sa[i]);
        eerr = std::max(eerr, std::abs(ka[i] + sa[i] - kb[i] - sb[i]));
    }
    ASSERT_GT(emax, 0.0);
    EXPECT_LT(eerr / emax, tiers::kernel);
    fs::remove(whole);
    fs::remove(half);
}

}  // namespace
