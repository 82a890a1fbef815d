// Scene parsing and validation, and the real front end refusing every bad scene.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "test_support.hpp"
#include "tiers.hpp"
#include "wave/scene.hpp"

namespace fs = std::filesystem;

namespace {

using wave::testing_support::run_command;

std::string expected_key(const fs::path& file) {
    std::ifstream in(file);
    std::string line;
    while (std::getline(in, line))
        if (line.rfind("# expect-key: ", 0) == 0) return line.substr(14);
    return {};
}

const std::string probe = wave::testing_support::executable("wave_frontend_probe");
const fs::path scenes = wave::testing_support::source_dir() / "scenes";

}  // namespace

TEST(Scene, SteelPlateAsTheContractSays) {
    const wave::Scene s = wave::parse_scene_file((scenes / "steel_plate.toml").string());
    EXPECT_EQ(s.name, "steel_plate");
    EXPECT_DOUBLE_EQ(s.width, 0.1);
    EXPECT_DOUBLE_EQ(s.height, 0.05);
    EXPECT_DOUBLE_EQ(s.material.C55, 80.8e9);
    EXPECT_EQ(s.source.kind, wave::SourceKind::displacement);
    EXPECT_DOUBLE_EQ(s.source.time_function.period, 0.5e-6);
    ASSERT_EQ(s.receivers.size(), 3u);
    EXPECT_EQ(s.receivers[0].name, "A");
    EXPECT_DOUBLE_EQ(s.receivers[0].x3, 0.025);
    EXPECT_DOUBLE_EQ(s.time.end, 20e-6);
    EXPECT_DOUBLE_EQ(s.mps.spacing, 0.1e-3);
    EXPECT_EQ(s.mps.rotation, "polar");
    EXPECT_EQ(s.fem.degree, 4);
    EXPECT_NE(s.text.find("[material]"), std::string::npos);
}

TEST(Scene, CfrpHasTheSnapshotTimes) {
    const wave::Scene s = wave::parse_scene_file((scenes / "cfrp_plate.toml").string());
    ASSERT_EQ(s.snapshots.times.size(), 4u);
    EXPECT_DOUBLE_EQ(s.snapshots.times[3], 8e-6);
}

TEST(Scene, OptionalSectionsTakeDefaults) {
    const std::string text = R"(name = "min"
[domain]
width = 0.01
height = 0.01
[material]
rho = 1000
C11 = 10e9
C13 = 2e9
C33 = 10e9
C55 = 4e9
[source]
kind = "traction"
center = 0.005
width = 0.002
time_function = "ricker"
frequency = 2e6
delay = 0.6e-6
amplitude = 1e6
[time]
end = "auto"
[[receivers]]
name = "R"
x1 = 0.005
x3 = 0.005
)";
    const wave::Scene s = wave::parse_scene_string(text, "inline");
    EXPECT_EQ(s.source.kind, wave::SourceKind::traction);
    EXPECT_EQ(s.source.time_function.kind, wave::TimeFunctionKind::ricker);
    EXPECT_DOUBLE_EQ(s.time.courant, 0.5);
    EXPECT_TRUE(s.time.end_auto);
    // auto: qS arrival straight below (5 mm at 2000 m/s = 2.5 us) + support + 4 / f0.
    const double cs = std::sqrt(4e9 / 1000.0);
    EXPECT_NEAR(s.time.end, 0.005 / cs + s.source.time_function.support_end() + 4 / 2e6,
                wave::tiers::kernel * s.time.end);
    EXPECT_EQ(s.mps.n0, "mean");
    EXPECT_FALSE(s.output.energy);
}

TEST(Scene, ErrorsAreOneLineNamingFileAndKey) {
    try {
        (void)wave::parse_scene_string("name = \"x\"\n[domain]\nwidth = 1\n", "f.toml");
        FAIL() << "no error";
    } catch (const wave::SceneError& e) {
        EXPECT_EQ(std::string(e.what()), "f.toml: domain.height: missing required key");
    }
}

// Every file in scenes/bad/ through the real front end: exit 2, one line, the key named, no
// results file.
TEST(FrontEnd, EveryBadSceneIsRefusedWithItsKey) {
    int count = 0;
    const fs::path out = fs::path(testing::TempDir()) / "bad_scene_result.h5";
    for (const auto& entry : fs::directory_iterator(scenes / "bad")) {
        if (entry.path().extension() != ".toml") continue;
        ++count;
        const std::string key = expected_key(entry.path());
        ASSERT_FALSE(key.empty()) << entry.path() << " has no '# expect-key:' line";
        fs::remove(out);
        const auto r = run_command(probe + " " + entry.path().string() + " -o " + out.string() + " --quiet");
        EXPECT_EQ(r.code, 2) << entry.path() << ": " << r.output;
        EXPECT_NE(r.output.find(key), std::string::npos) << entry.path() << ": " << r.output;
        EXPECT_NE(r.output.find(entry.path().filename().string()), std::string::npos) << r.output;
        EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
        EXPECT_FALSE(fs::exists(out)) << entry.path();
    }
    EXPECT_GE(count, 15);
}

TEST(FrontEnd, BadArgumentsAreRefused) {
    const std::string scene = (scenes / "steel_plate_ci.toml").string();
    const fs::path out = fs::path(testing::TempDir()) / "bad_arg_result.h5";
    struct Case {
        std::string args, key;
    };
    for (const Case& c : std::vector<Case>{
             {"--spacing -1", "--spacing"},
             {"--spacing abc", "--spacing"},
             {"--courant 0", "--courant"},
             {"--courant 1.5", "--courant"},
             {"--end -2", "--end"},
             {"--threads -1", "--threads"},
             {"--no-such-option", "--no-such-option"},
             {"--spacing 1e-7", "GiB"},
         }) {
        fs::remove(out);
        const auto r = run_command(probe + " " + scene + " -o " + out.string() + " --quiet " + c.args);
        EXPECT_EQ(r.code, 2) << c.args << ": " << r.output;
        EXPECT_NE(r.output.find(c.key), std::string::npos) << c.args << ": " << r.output;
        EXPECT_FALSE(fs::exists(out));
    }
    const auto missing = run_command(probe + " /nonexistent/scene.toml -o " + out.string());
    EXPECT_EQ(missing.code, 2);
    EXPECT_NE(missing.output.find("cannot open"), std::string::npos);
    const auto unwritable = run_command(probe + " " + scene + " -o /nonexistent/dir/r.h5 --quiet");
    EXPECT_EQ(unwritable.code, 2);
    EXPECT_NE(unwritable.output.find("-o"), std::string::npos) << unwritable.output;
}

TEST(FrontEnd, FailedOrBlownUpRunsLeaveNoFile) {
    const std::string scene = (scenes / "steel_plate_ci.toml").string();
    const fs::path out = fs::path(testing::TempDir()) / "failed_result.h5";
    fs::remove(out);
    auto r = run_command(probe + " " + scene + " -o " + out.string() + " --quiet --fail-at-step 5");
    EXPECT_EQ(r.code, 1) << r.output;
    EXPECT_FALSE(fs::exists(out));
    r = run_command(probe + " " + scene + " -o " + out.string() + " --quiet --blow-up-at 7");
    EXPECT_EQ(r.code, 3) << r.output;
    EXPECT_NE(r.output.find("step 7"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(out));
    // With --force a courant above 1 is accepted.
    r = run_command(probe + " " + scene + " -o " + out.string() + " --quiet --courant 1.2 --force");
    EXPECT_EQ(r.code, 0) << r.output;
    EXPECT_TRUE(fs::exists(out));
    fs::remove(out);
}
