// The results writer: the contract's layout (read back through the HDF5 C API) and no file on
// failure. pytest reads the same kind of file through h5py.
#include <gtest/gtest.h>

#include <hdf5.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>

#include "wave/results.hpp"
#include "wave/scene.hpp"
#include "wave/standard_attributes.hpp"

namespace fs = std::filesystem;

namespace {
wave::Results sample() {
    wave::Results r;
    r.method = "efit";
    r.receivers.push_back({"A", {0.0, 1.0, 2.0}, {0.1, 0.2, 0.3}, {1.0, 2.0, 3.0}});
    r.snapshot_x1 = {0.0, 0.5, 1.0};
    r.snapshot_x3 = {0.0, 0.5};
    r.snapshots.push_back({2e-6, std::vector<double>(6, 1.0), std::vector<double>(6, 2.0)});
    // Every standard attribute but the writer's own (common/standard_attributes.tsv), by type.
    for (const wave::StandardAttribute& a : wave::standard_attributes) {
        if (a.set_by == "writer") continue;
        const std::string k(a.name);
        if (a.type == "float") r.set(k, 0.5);
        if (a.type == "int") r.set(k, std::int64_t{3});
        if (a.type == "str") r.set(k, std::string("x"));
    }
    return r;
}
wave::Scene scene() {
    wave::Scene s;
    s.name = "unit";
    s.text = "name = \"unit\"\n";
    return s;
}
}  // namespace

TEST(Results, LayoutAndAttributes) {
    const fs::path p = fs::path(testing::TempDir()) / "layout.h5";
    wave::write_results(p.string(), scene(), sample());
    ASSERT_TRUE(fs::exists(p));
    EXPECT_TRUE(fs::exists(fs::path(p).replace_extension(".xdmf")));
    hid_t f = H5Fopen(p.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    for (const char* a : {"method", "scene", "scene_toml", "version", "dt", "n_unknowns", "numerics_version"})
        EXPECT_GT(H5Aexists(f, a), 0) << a;
    for (const char* d : {"/receivers/A/t", "/receivers/A/u1", "/receivers/A/u3", "/snapshots/x1",
                          "/snapshots/0/u1"})
        EXPECT_GT(H5Lexists(f, d, H5P_DEFAULT) >= 0 ? H5Oexists_by_name(f, d, H5P_DEFAULT) : 0, 0) << d;
    double u3[3] = {};
    hid_t ds = H5Dopen2(f, "/receivers/A/u3", H5P_DEFAULT);
    H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, u3);
    EXPECT_EQ(u3[2], 3.0);
    H5Dclose(ds);
    H5Fclose(f);
    fs::remove(p);
}

TEST(Results, MissingRequiredAttributeWritesNothing) {
    const fs::path p = fs::path(testing::TempDir()) / "incomplete.h5";
    fs::remove(p);
    wave::Results r = sample();
    r.attributes.erase(r.attributes.begin());
    EXPECT_THROW(wave::write_results(p.string(), scene(), r), std::logic_error);
    EXPECT_FALSE(fs::exists(p));
}

TEST(Results, UnwritablePathThrowsAndLeavesNothing) {
    EXPECT_THROW(wave::write_results("/nonexistent/dir/r.h5", scene(), sample()), std::runtime_error);
    EXPECT_THROW(wave::check_output_writable("/nonexistent/dir/r.h5"), std::runtime_error);
}

// A standard attribute of the wrong type is refused like a missing one (no file).
TEST(Results, StandardAttributeOfTheWrongTypeWritesNothing) {
    const fs::path p = fs::path(testing::TempDir()) / "mistyped.h5";
    wave::Results r = sample();
    r.set("n_steps", 3.0);  // an int attribute written as a float
    try {
        wave::write_results(p.string(), scene(), r);
        FAIL() << "no exception";
    } catch (const std::logic_error& e) {
        EXPECT_NE(std::string(e.what()).find("n_steps"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(p));
}

// A file-size limit (RLIMIT_FSIZE, SIGXFSZ ignored: write(2) fails with EFBIG, as on a full disk
// with ENOSPC) while the results are written. In a child process, so that the limit and the exit
// stay there: the child must throw ResultsWriteError naming the file and the cause, leave neither
// the file nor a temporary, and then exit normally. Before the fix HDF5 failed in H5Fflush and
// H5Fclose, and its own atexit handler closed the half-released file a second time: SIGSEGV at
// exit (issue #22), which this test sees as a signalled child.
TEST(Results, FileSizeLimitThrowsResultsWriteErrorAndExitsCleanly) {
    const fs::path dir = fs::path(testing::TempDir()) / ("fsize_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const fs::path p = dir / "r.h5";
    wave::Results r = sample();
    // Big enough to pass the limit: 40 000 samples a trace, about 1 MB.
    r.receivers[0].t.assign(40000, 1.0);
    r.receivers[0].u1.assign(40000, 2.0);
    r.receivers[0].u3.assign(40000, 3.0);
    for (const rlim_t limit : {rlim_t{0}, rlim_t{4096}, rlim_t{100000}}) {
        const pid_t child = ::fork();
        ASSERT_GE(child, 0);
        if (child == 0) {
            std::signal(SIGXFSZ, SIG_IGN);
            const rlimit lim{limit, limit};
            if (::setrlimit(RLIMIT_FSIZE, &lim) != 0) std::_Exit(10);
            int code = 11;
            try {
                wave::write_results(p.string(), scene(), r);
                code = 12;  // written in spite of the limit
            } catch (const wave::ResultsWriteError& e) {
                const std::string m = e.what();
                const bool names = m.find(p.string()) != std::string::npos &&
                                   m.find(std::strerror(EFBIG)) != std::string::npos;
                code = names ? 0 : 13;
            } catch (...) {
                code = 14;
            }
            std::exit(code);  // runs HDF5's atexit handler: where the old writer crashed
        }
        int status = 0;
        ASSERT_EQ(::waitpid(child, &status, 0), child);
        ASSERT_TRUE(WIFEXITED(status)) << "limit " << limit << ": the child died of signal "
                                       << (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
        EXPECT_EQ(WEXITSTATUS(status), 0) << "limit " << limit
                                          << " (10 setrlimit, 12 written, 13 message, 14 other exception)";
        EXPECT_TRUE(fs::is_empty(dir)) << "limit " << limit << ": a file was left behind";
    }
    // Without the limit the same results are written (and readable).
    wave::write_results(p.string(), scene(), r);
    const hid_t f = H5Fopen(p.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    EXPECT_GE(f, 0);
    if (f >= 0) H5Fclose(f);
    fs::remove_all(dir);
}
