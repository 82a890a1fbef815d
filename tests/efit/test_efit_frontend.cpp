// efit_solver through the real executable: the CI scene end to end with the contract's file
// layout, the stability limit located by bisection over courant (--force), and bad input.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "../test_support.hpp"
#include "../tiers.hpp"
#include "efit/solver.hpp"
#include "wave/scene.hpp"

namespace {

namespace tiers = wave::tiers;
using wave::testing_support::executable;

// Thresholds of single tests, with their reasons:
// dt is courant x stable_dt rounded down onto the end time: by less than this fraction here.
constexpr double end_time_rounding = 1e-2;
// The 0.5 um pulse reaches every receiver of the CI scene within 10 us, with a fraction of its
// amplitude (m).
constexpr double ci_peak_min = 1e-9;
constexpr double ci_peak_max = 1e-6;
// The predicted limit must hold to 2 %: dt_max = 0.99 dt_limit then stays safe, and a prediction
// further below the observed threshold would waste steps.
constexpr double limit_prediction = 0.02;
// The bisection over courant stops when its bracket is this narrow (in units of dt_max).
constexpr double bisection_width = 1e-3;
using wave::testing_support::run_command;
using wave::testing_support::scene_path;

std::string tmp(const std::string& name) {
    return (std::filesystem::temp_directory_path() / ("efit_test_" + name)).string();
}

bool exists(hid_t f, const std::string& path) { return H5Lexists(f, path.c_str(), H5P_DEFAULT) > 0; }

std::vector<double> read_vector(hid_t f, const std::string& path) {
    const hid_t d = H5Dopen2(f, path.c_str(), H5P_DEFAULT);
    const hid_t sp = H5Dget_space(d);
    std::vector<double> v(static_cast<std::size_t>(H5Sget_simple_extent_npoints(sp)));
    H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    H5Sclose(sp);
    H5Dclose(d);
    return v;
}

double read_number_attribute(hid_t f, const char* name) {
    const hid_t a = H5Aopen(f, name, H5P_DEFAULT);
    double v = NAN;
    H5Aread(a, H5T_NATIVE_DOUBLE, &v);
    H5Aclose(a);
    return v;
}

std::string read_string_attribute(hid_t f, const char* name) {
    const hid_t a = H5Aopen(f, name, H5P_DEFAULT);
    const hid_t t = H5Aget_type(a);
    std::string out;
    if (H5Tis_variable_str(t) > 0) {
        char* s = nullptr;
        const hid_t mt = H5Tcopy(H5T_C_S1);
        H5Tset_size(mt, H5T_VARIABLE);
        H5Tset_cset(mt, H5Tget_cset(t));
        H5Aread(a, mt, &s);
        out = s ? s : "";
        H5free_memory(s);
        H5Tclose(mt);
    } else {
        std::vector<char> buf(H5Tget_size(t) + 1, '\0');
        H5Aread(a, t, buf.data());
        out = buf.data();
    }
    H5Tclose(t);
    H5Aclose(a);
    return out;
}

// Tier: regression of the file layout (contract §4) and of the run's own bookkeeping.
TEST(EfitFrontend, CiSceneEndToEnd) {
    const std::string out = tmp("ci.h5");
    std::filesystem::remove(out);
    const auto r = run_command(executable("efit_solver") + " " + scene_path("steel_plate_ci.toml").string() +
                               " -o " + out + " --quiet");
    ASSERT_EQ(r.code, 0) << r.output;
    const hid_t f = H5Fopen(out.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    EXPECT_EQ(read_string_attribute(f, "method"), "efit");
    EXPECT_EQ(read_string_attribute(f, "scene"), "steel_plate_ci");
    for (const char* a : {"scene_toml", "version", "spacing", "dt", "n_steps", "stable_dt", "courant",
                          "wall_time_s", "setup_time_s", "threads", "n_unknowns", "stable_dt_limit",
                          "stable_dt_iterations"})
        EXPECT_GT(H5Aexists(f, a), 0) << a;
    const double dt = read_number_attribute(f, "dt");
    const double n_steps = read_number_attribute(f, "n_steps");
    const double stable = read_number_attribute(f, "stable_dt");
    EXPECT_DOUBLE_EQ(read_number_attribute(f, "spacing"), 0.25e-3);
    EXPECT_NEAR(n_steps * dt, 10e-6, tiers::kernel * 10e-6);
    EXPECT_LE(dt, 0.5 * stable * (1 + tiers::kernel));
    EXPECT_GT(dt, 0.5 * stable * (1 - end_time_rounding));
    for (const char* name : {"A", "B", "C"}) {
        const std::string g = std::string("/receivers/") + name;
        ASSERT_TRUE(exists(f, g + "/t") && exists(f, g + "/u1") && exists(f, g + "/u3")) << g;
        const auto t = read_vector(f, g + "/t"), u1 = read_vector(f, g + "/u1"), u3 = read_vector(f, g + "/u3");
        EXPECT_EQ(t.size(), static_cast<std::size_t>(n_steps) + 1);
        EXPECT_EQ(u1.size(), t.size());
        EXPECT_EQ(u3.size(), t.size());
        EXPECT_EQ(t.front(), 0.0);
        EXPECT_NEAR(t.back(), 10e-6, tiers::kernel * 10e-6);
        double peak = 0.0;
        for (std::size_t i = 0; i < t.size(); ++i) {
            ASSERT_TRUE(std::isfinite(u1[i]) && std::isfinite(u3[i]));
            peak = std::max(peak, std::hypot(u1[i], u3[i]));
        }
        EXPECT_GT(peak, ci_peak_min) << name;
        EXPECT_LT(peak, ci_peak_max) << name;
    }
    EXPECT_FALSE(exists(f, "/energy"));  // not asked for
    H5Fclose(f);
    std::filesystem::remove(out);
}

// Tier: analytic agreement within limit_prediction = 2 %. The predicted limit dt_limit =
// 2 / omega_max is where the leap-frog must start to blow up. Bisection over courant (dt =
// courant * dt_max, dt_max = safety * dt_limit) on a small CFRP block, through --force, locates
// the observed threshold: exit 0 below, exit 3 (blow-up) above.
TEST(EfitFrontend, StabilityLimitMatchesObservedBlowUp) {
    const std::string scene = scene_path("test/efit_stability.toml").string();
    const wave::Scene s = wave::parse_scene_file(scene);
    const efit::Layout g{efit::cells_along(s.width, s.efit.spacing, "w"),
                         efit::cells_along(s.height, s.efit.spacing, "h")};
    const wave::StableDt st = efit::estimate_efit_stable_dt(
        g, {s.material.C11, s.material.C13, s.material.C33, s.material.C55}, s.material.rho, s.efit.spacing);
    const std::string out = tmp("stability.h5");
    auto blows_up = [&](double courant) {
        char arg[64];
        std::snprintf(arg, sizeof arg, "%.6f", courant);
        const auto r = run_command(executable("efit_solver") + " " + scene + " -o " + out +
                                   " --quiet --force --courant " + arg);
        EXPECT_TRUE(r.code == 0 || r.code == 3) << r.output;
        if (r.code == 3) {
            EXPECT_NE(r.output.find("blew up at step"), std::string::npos) << r.output;
            EXPECT_FALSE(std::filesystem::exists(out));
        }
        std::filesystem::remove(out);
        return r.code == 3;
    };
    double lo = 0.9, hi = 1.2;  // in units of dt_max
    ASSERT_FALSE(blows_up(lo));
    ASSERT_TRUE(blows_up(hi));
    while (hi - lo > bisection_width) {
        const double mid = 0.5 * (lo + hi);
        (blows_up(mid) ? hi : lo) = mid;
    }
    const double observed = 0.5 * (lo + hi) * st.dt_max;
    std::printf("stability: predicted dt_limit %.6g s, observed blow-up at dt %.6g s (courant %.4f of "
                "dt_max), observed/predicted - 1 = %.3g\n",
                st.dt_limit, observed, 0.5 * (lo + hi), observed / st.dt_limit - 1.0);
    EXPECT_NEAR(observed / st.dt_limit, 1.0, limit_prediction);
}

// Tier: contract (exit codes). A spacing that does not divide the plate is refused before any
// work, naming the key; so is courant > 1 without --force.
TEST(EfitFrontend, BadInputIsRefused) {
    const std::string out = tmp("bad.h5");
    auto r = run_command(executable("efit_solver") + " " + scene_path("steel_plate_ci.toml").string() +
                         " -o " + out + " --quiet --spacing 0.3e-3");
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find("efit.spacing"), std::string::npos) << r.output;
    r = run_command(executable("efit_solver") + " " + scene_path("steel_plate_ci.toml").string() + " -o " +
                    out + " --quiet --courant 1.5");
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_FALSE(std::filesystem::exists(out));
}

}  // namespace
