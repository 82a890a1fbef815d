// The real mps_solver executable end to end: the CI scene, the symmetric steel scene, a jittered
// particle set, bad input. Tiers are named per test.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "../test_support.hpp"
#include "../tiers.hpp"

namespace ts = wave::testing_support;

namespace {

namespace tiers = wave::tiers;

// Thresholds of single tests, with their reasons:
// The 0.5 um source, 25 mm away: a few percent of u0 arrives at A (m).
constexpr double ci_peak_min = 1e-8;
// The onset printed for the CI scene is the first pass of this fraction of the peak; the P peak
// lies within one pulse length T = 0.5 us after the analytic front (s).
constexpr double onset_fraction = 0.02;
constexpr double pulse_length = 0.5e-6;
// Mirrored receivers of a symmetric scene: the mirrored neighbour sums round differently, and the
// run carries that round-off through its steps (polar's flutter amplifies it): u1 on the axis of
// the 2-thread CI run, and the 1-thread symmetric scene's pairs, stay below these fractions of
// the peak.
constexpr double mirror_round_off_ci = 1e-9;
constexpr double mirror_round_off_symmetric = 1e-10;
// The polar seed's energy after the pulse: the kinetic energy lives half a step off the strain
// energy and polar loses 1.5 % over the run (mps/README.md): within 2 % of its value at 1 us.
constexpr double polar_energy_band = 0.02;
// bond and none conserve the leap-frog energy up to its O((omega dt)^2) oscillation: below this
// over 11 us.
constexpr double symmetric_energy_change = 1e-4;
// The stability runs go 2 % below and 2 % above the predicted limit.
constexpr double below_limit = 0.98;
constexpr double above_limit = 1.02;

std::vector<double> read_dataset(const std::string& file, const std::string& name) {
    std::vector<double> out;
    hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0) return out;
    hid_t ds = H5Dopen2(f, name.c_str(), H5P_DEFAULT);
    if (ds >= 0) {
        hid_t sp = H5Dget_space(ds);
        out.resize(static_cast<std::size_t>(H5Sget_simple_extent_npoints(sp)));
        H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data());
        H5Sclose(sp);
        H5Dclose(ds);
    }
    H5Fclose(f);
    return out;
}

double read_number(const std::string& file, const std::string& name) {
    double v = NAN;
    hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    hid_t a = H5Aopen(f, name.c_str(), H5P_DEFAULT);
    H5Aread(a, H5T_NATIVE_DOUBLE, &v);
    H5Aclose(a);
    H5Fclose(f);
    return v;
}

std::string read_string(const std::string& file, const std::string& name) {
    std::string out;
    hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    hid_t a = H5Aopen(f, name.c_str(), H5P_DEFAULT);
    hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, H5T_VARIABLE);
    H5Tset_cset(t, H5T_CSET_UTF8);
    char* p = nullptr;
    if (H5Aread(a, t, &p) >= 0 && p) {
        out = p;
        H5free_memory(p);
    }
    H5Tclose(t);
    H5Aclose(a);
    H5Fclose(f);
    return out;
}

double max_abs(const std::vector<double>& v) {
    double m = 0.0;
    for (double x : v) m = std::max(m, std::abs(x));
    return m;
}

std::string tmp(const std::string& name) {
    return (std::filesystem::temp_directory_path() / ("mps_test_" + name + ".h5")).string();
}

}  // namespace

// CI: the coarse steel scene through the real executable (2 threads). Checks the contract (exit 0,
// the attributes, the receivers) and that the P pulse peaks at A inside the analytic P window
// [t_front, t_front + T], t_front = (25 mm - l0/2) / c_P from the patch's particle row.
// Measured, not asserted: a precursor ~5 l0 ahead of the front (|u3| passes 2 % of its peak at
// 3.72 us at l0 = 0.5 mm and 3.95 us at 0.25 mm against fronts of 4.12 and 4.15 us).
TEST(MpsSolver, SteelCiSceneEndToEnd) {
    const std::string out = tmp("ci");
    const auto r = ts::run_command(ts::executable("mps_solver") + " " + ts::scene_path("steel_plate_ci.toml").string() +
                                   " -o " + out + " --quiet --threads 2");
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_EQ(read_string(out, "method"), "mps");
    EXPECT_EQ(read_number(out, "threads"), 2.0);
    EXPECT_EQ(read_string(out, "neighbours"), "stencil");
    EXPECT_EQ(read_string(out, "n0_kind"), "mean");
    EXPECT_EQ(read_string(out, "rotation"), "polar");
    EXPECT_DOUBLE_EQ(read_number(out, "re_over_l0"), 2.1);
    const double l0 = read_number(out, "spacing"), dt = read_number(out, "dt");
    EXPECT_DOUBLE_EQ(l0, 0.5e-3);
    EXPECT_LE(dt, 0.5 * read_number(out, "stable_dt") * (1 + tiers::kernel));
    const auto t = read_dataset(out, "/receivers/A/t");
    const auto u1 = read_dataset(out, "/receivers/A/u1");
    const auto u3 = read_dataset(out, "/receivers/A/u3");
    ASSERT_EQ(t.size(), u3.size());
    ASSERT_GT(t.size(), 100u);
    EXPECT_NEAR(t.back(), 10e-6, tiers::kernel * 10e-6);
    const double cP = std::sqrt(282.7e9 / 7850.0);
    const double peak = max_abs(u3);
    ASSERT_TRUE(std::isfinite(peak));
    EXPECT_GT(peak, ci_peak_min);
    std::size_t onset = 0, ipk = 0;
    while (onset < u3.size() && std::abs(u3[onset]) < onset_fraction * peak) ++onset;
    for (std::size_t k = 0; k < u3.size() && t[k] < 6e-6; ++k)
        if (std::abs(u3[k]) > std::abs(u3[ipk])) ipk = k;
    const double t_front = (0.025 - 0.5 * l0) / cP;
    std::printf("[ info ] CI scene: |u3| at A passes 2 %% of its peak at %.3f us, P peak at %.3f us; P front "
                "%.3f us\n", t[onset] * 1e6, t[ipk] * 1e6, t_front * 1e6);
    EXPECT_GT(t[ipk], t_front);
    EXPECT_LT(t[ipk], t_front + pulse_length);
    // u1 vanishes on the symmetry axis (round-off of the mirrored sums, mirror_round_off_ci).
    EXPECT_LT(max_abs(u1), mirror_round_off_ci * peak);
    std::filesystem::remove(out);
}

// Symmetry of the symmetric steel scene (round-off, mirror_round_off_symmetric): u1 odd and u3 even
// about x1 = 50 mm at mirrored receivers, through 12 us (reflections included). Also the energy
// history: after the pulse the scene is closed (patch clamped, faces free), so kinetic + strain
// stays near its value at the pulse's end (polar_energy_band).
TEST(MpsSolver, SymmetricSteelScene) {
    const std::string out = tmp("sym");
    const auto r = ts::run_command(ts::executable("mps_solver") + " " +
                                   ts::scene_path("test/mps_symmetry.toml").string() + " -o " + out + " --quiet --threads 1");
    ASSERT_EQ(r.code, 0) << r.output;
    for (const auto& [L, R] : {std::pair{"L1", "R1"}, std::pair{"L2", "R2"}}) {
        const auto l1 = read_dataset(out, std::string("/receivers/") + L + "/u1");
        const auto r1 = read_dataset(out, std::string("/receivers/") + R + "/u1");
        const auto l3 = read_dataset(out, std::string("/receivers/") + L + "/u3");
        const auto r3 = read_dataset(out, std::string("/receivers/") + R + "/u3");
        ASSERT_EQ(l1.size(), r1.size());
        const double scale = std::max(max_abs(l1), max_abs(l3));
        double odd = 0.0, even = 0.0;
        for (std::size_t k = 0; k < l1.size(); ++k) {
            odd = std::max(odd, std::abs(l1[k] + r1[k]));
            even = std::max(even, std::abs(l3[k] - r3[k]));
        }
        std::printf("[ info ] %s/%s: max |u1(L) + u1(R)| = %.2e, max |u3(L) - u3(R)| = %.2e (peak %.2e)\n", L, R,
                    odd, even, scale);
        EXPECT_LT(odd, mirror_round_off_symmetric * scale);
        EXPECT_LT(even, mirror_round_off_symmetric * scale);
    }
    // Snapshot: u1 odd, u3 even across the grid's centre column.
    const auto x1 = read_dataset(out, "/snapshots/x1");
    const auto s1 = read_dataset(out, "/snapshots/0/u1");
    const auto s3 = read_dataset(out, "/snapshots/0/u3");
    const std::size_t n1 = x1.size();
    ASSERT_GT(n1, 2u);
    ASSERT_EQ(s1.size() % n1, 0u);
    double worst = 0.0;
    for (std::size_t k = 0; k < s1.size() / n1; ++k)
        for (std::size_t i = 0; i < n1; ++i) {
            const std::size_t a = k * n1 + i, b = k * n1 + (n1 - 1 - i);
            worst = std::max({worst, std::abs(s1[a] + s1[b]), std::abs(s3[a] - s3[b])});
        }
    EXPECT_LT(worst, mirror_round_off_symmetric * std::max(max_abs(s1), max_abs(s3)));

    const auto et = read_dataset(out, "/energy/t");
    const auto ek = read_dataset(out, "/energy/kinetic");
    const auto es = read_dataset(out, "/energy/strain");
    ASSERT_EQ(et.size(), ek.size());
    ASSERT_GT(et.size(), 10u);
    double e_ref = NAN, lo = INFINITY, hi = 0.0;
    for (std::size_t k = 0; k < et.size(); ++k) {
        if (et[k] < 1.0e-6) continue;  // the pulse (0.5 us) and a margin
        const double e = ek[k] + es[k];
        if (std::isnan(e_ref)) e_ref = e;
        lo = std::min(lo, e), hi = std::max(hi, e);
    }
    std::printf("[ info ] energy after the pulse: min %.4f, max %.4f of its value at 1 us\n", lo / e_ref, hi / e_ref);
    EXPECT_GT(lo / e_ref, 1.0 - polar_energy_band);
    EXPECT_LT(hi / e_ref, 1.0 + polar_energy_band);
    std::filesystem::remove(out);
    std::filesystem::remove(std::filesystem::path(out).replace_extension(".xdmf"));
}

// A jittered particle set runs through the general neighbour list and least-squares receivers;
// asking for the stencil on it is bad input (exit 2, one line naming the key).
TEST(MpsSolver, JitteredSetUsesNeighbourList) {
    const std::string out = tmp("jitter");
    const std::string cmd = ts::executable("mps_solver") + " " + ts::scene_path("test/mps_jitter.toml").string() +
                            " -o " + out + " --quiet --threads 1";
    const auto r = ts::run_command(cmd);
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_EQ(read_string(out, "neighbours"), "list");
    EXPECT_EQ(read_string(out, "receiver_interpolation"), "weighted_least_squares");
    EXPECT_DOUBLE_EQ(read_number(out, "jitter"), 0.2);
    const auto u3 = read_dataset(out, "/receivers/L1/u3");
    ASSERT_FALSE(u3.empty());
    EXPECT_TRUE(std::isfinite(max_abs(u3)));
    std::filesystem::remove(out);
    std::filesystem::remove(std::filesystem::path(out).replace_extension(".xdmf"));
    const auto bad = ts::run_command(cmd + " --neighbours stencil");
    EXPECT_EQ(bad.code, 2) << bad.output;
    EXPECT_NE(bad.output.find("mps.neighbours"), std::string::npos) << bad.output;
    EXPECT_FALSE(std::filesystem::exists(out));
}

// The two neighbour paths through the whole executable agree to round-off (tiers::kernel).
TEST(MpsSolver, StencilAndListRunsAgree) {
    const std::string a = tmp("st"), b = tmp("nl");
    const std::string base = ts::executable("mps_solver") + " " + ts::scene_path("test/mps_symmetry.toml").string() +
                             " --quiet --threads 1 --end 4e-6 ";
    ASSERT_EQ(ts::run_command(base + "-o " + a + " --neighbours stencil").code, 0);
    ASSERT_EQ(ts::run_command(base + "-o " + b + " --neighbours list").code, 0);
    EXPECT_EQ(read_string(b, "neighbours"), "list");
    for (const char* rc : {"L1", "L2", "A"}) {
        const std::string g = std::string("/receivers/") + rc + "/";
        const double scale = std::max(max_abs(read_dataset(a, g + "u1")), max_abs(read_dataset(a, g + "u3")));
        for (const char* c : {"u1", "u3"}) {
            const auto x = read_dataset(a, g + c);
            const auto y = read_dataset(b, g + c);
            ASSERT_EQ(x.size(), y.size());
            double d = 0.0;
            for (std::size_t k = 0; k < x.size(); ++k) d = std::max(d, std::abs(x[k] - y[k]));
            EXPECT_LE(d, tiers::kernel * scale) << rc << " " << c;
        }
    }
    for (const auto& f : {a, b}) {
        std::filesystem::remove(f);
        std::filesystem::remove(std::filesystem::path(f).replace_extension(".xdmf"));
    }
}

// With rotation bond or none the linearised operator is symmetric (test_mps_dispersion,
// LinearisedSpectrum) and the leap-frog energy (kinetic 1/2 m v^{n-1/2}.v^{n+1/2} + strain) of the
// closed plate after the pulse is conserved (symmetric_energy_change, 1e-4 over 11 us). Polar's
// non-symmetric operator loses 1.5 % over the same time at l0 = 0.5 mm (SymmetricSteelScene
// prints it): a finding, not asserted here.
TEST(MpsSolver, EnergyConservedForSymmetricOperators) {
    for (const char* rot : {"bond", "none"}) {
        const std::string out = tmp(std::string("energy_") + rot);
        const auto r = ts::run_command(ts::executable("mps_solver") + " " +
                                       ts::scene_path("test/mps_symmetry.toml").string() + " -o " + out +
                                       " --quiet --threads 1 --rotation " + rot);
        ASSERT_EQ(r.code, 0) << r.output;
        EXPECT_EQ(read_string(out, "rotation"), rot);
        const auto et = read_dataset(out, "/energy/t");
        const auto ek = read_dataset(out, "/energy/kinetic");
        const auto es = read_dataset(out, "/energy/strain");
        double e_ref = NAN, worst = 0.0;
        for (std::size_t k = 0; k < et.size(); ++k) {
            if (et[k] < 1.0e-6) continue;
            const double e = ek[k] + es[k];
            if (std::isnan(e_ref)) e_ref = e;
            worst = std::max(worst, std::abs(e / e_ref - 1.0));
        }
        std::printf("[ info ] %s: max relative energy change after the pulse %.2e\n", rot, worst);
        EXPECT_LT(worst, symmetric_energy_change);
        std::filesystem::remove(out);
        std::filesystem::remove(std::filesystem::path(out).replace_extension(".xdmf"));
    }
}

// Above the stability limit (courant 1.1 with --force) the run blows up: exit 3, a message naming
// the step and time, and no results file. Without --force the front end refuses it (exit 2).
TEST(MpsSolver, AboveTheLimitBlowsUpWithExit3) {
    const std::string out = tmp("blowup");
    const std::string cmd = ts::executable("mps_solver") + " " + ts::scene_path("steel_plate_ci.toml").string() +
                            " -o " + out + " --quiet --threads 1 --courant 1.1";
    const auto refused = ts::run_command(cmd);
    EXPECT_EQ(refused.code, 2) << refused.output;
    const auto r = ts::run_command(cmd + " --force");
    EXPECT_EQ(r.code, 3) << r.output;
    EXPECT_NE(r.output.find("step"), std::string::npos) << r.output;
    EXPECT_FALSE(std::filesystem::exists(out));
}

// Predicted against observed stability on the CI scene's own 200 x 100 lattice through the
// executable (the prediction comes from the 96 x 96 capped lattice): dt = 0.98 dt_limit runs the
// 10 us through, dt = 1.02 dt_limit blows up (dt = courant x 0.99 x dt_limit).
TEST(MpsSolver, StabilityLimitWithinTwoPercentOnTheScene) {
    const std::string out = tmp("limit");
    const std::string cmd = ts::executable("mps_solver") + " " + ts::scene_path("steel_plate_ci.toml").string() +
                            " -o " + out + " --quiet --threads 1 --force --courant ";
    const auto below = ts::run_command(cmd + std::to_string(below_limit / 0.99));
    EXPECT_EQ(below.code, 0) << below.output;
    const auto above = ts::run_command(cmd + std::to_string(above_limit / 0.99));
    EXPECT_EQ(above.code, 3) << above.output;
    std::filesystem::remove(out);
}

// The operator variants (--variant seed | corrected | lsmps | drp) through the executable: the CI scene runs with each implemented variant and
// writes the attribute; unsupported combinations are refused with exit 2, a message naming the
// key and no results file.
TEST(MpsSolver, VariantsRunAndBadCombinationsRefused) {
    const std::string base = ts::executable("mps_solver") + " " + ts::scene_path("steel_plate_ci.toml").string();
    for (const char* v : {"corrected", "drp", "lsmps"}) {
        const std::string out = tmp(std::string("variant_") + v);
        const auto r = ts::run_command(base + " -o " + out + " --quiet --threads 1 --variant " + v);
        ASSERT_EQ(r.code, 0) << r.output;
        EXPECT_EQ(read_string(out, "variant"), v);
        EXPECT_GT(max_abs(read_dataset(out, "/receivers/A/u3")), 0.0);
        std::filesystem::remove(out);
        std::filesystem::remove(std::filesystem::path(out).replace_extension(".xdmf"));
    }
    struct Bad {
        std::string args, key;
    };
    for (const Bad& b : {Bad{"--variant lsmps --neighbours list", "mps.variant"}, Bad{"--variant corrected --jitter 0.1", "mps.variant"},
                         Bad{"--variant drp --neighbours list", "mps.variant"},
                         Bad{"--variant corrected --rotation bond", "mps.rotation"},
                         Bad{"--variant drp --re 3.1", "mps.re_over_l0"}, Bad{"--variant nonsense", "mps.variant"}}) {
        const std::string out = tmp("variant_bad");
        const auto r = ts::run_command(base + " -o " + out + " --quiet --threads 1 " + b.args);
        EXPECT_EQ(r.code, 2) << b.args << ": " << r.output;
        EXPECT_NE(r.output.find(b.key), std::string::npos) << b.args << ": " << r.output;
        EXPECT_FALSE(std::filesystem::exists(out)) << b.args;
    }
}

// --source-at-face: accepted with a variant (attribute source_position says where), refused for
// the seed (exit 2, naming the option); the default is the seed's particle row for every variant.
TEST(MpsSolver, SourceAtFaceOption) {
    const std::string base = ts::executable("mps_solver") + " " + ts::scene_path("steel_plate_ci.toml").string();
    const std::string out = tmp("face");
    auto r = ts::run_command(base + " -o " + out + " --quiet --threads 1 --variant drp --source-at-face");
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_EQ(read_string(out, "source_position"), "face x3 = 0 (rows 0, 1 extrapolated linearly)");
    r = ts::run_command(base + " -o " + out + " --quiet --threads 1 --variant drp");
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_EQ(read_string(out, "source_position"), "top particle row (x3 = l0/2)");
    std::filesystem::remove(out);
    std::filesystem::remove(std::filesystem::path(out).replace_extension(".xdmf"));
    r = ts::run_command(base + " -o " + out + " --quiet --threads 1 --source-at-face");
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find("--source-at-face"), std::string::npos) << r.output;
    EXPECT_FALSE(std::filesystem::exists(out));
}
