// Helpers shared by the GoogleTest suites that drive the real executables.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <string>

namespace wave::testing_support {

struct CommandResult {
    int code;            // exit code, -1 if the process did not exit normally
    std::string output;  // stdout and stderr together
};

inline CommandResult run_command(const std::string& cmd) {
    std::string out;
    FILE* p = popen((cmd + " 2>&1").c_str(), "r");
    char buf[4096];
    while (p && fgets(buf, sizeof buf, p)) out += buf;
    const int status = p ? pclose(p) : -1;
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

inline std::filesystem::path source_dir() { return WAVE_SOURCE_DIR; }
inline std::filesystem::path scene_path(const std::string& name) {
    return source_dir() / "scenes" / name;
}
inline std::string executable(const std::string& name) {
    return std::string(WAVE_BIN_DIR) + "/" + name;
}

}  // namespace wave::testing_support
