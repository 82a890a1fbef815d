// The results file of ../shared/spec/scenes_and_contract.md §4, the same layout for all three
// methods. Written to a temporary name and renamed at the end, so a failed or interrupted run
// leaves no results file; an XDMF file beside it lets ParaView open the snapshots.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace wave {

struct Scene;

using AttributeValue = std::variant<double, std::int64_t, std::string>;

struct ReceiverTrace {
    std::string name;
    std::vector<double> t;
    std::vector<double> u1;
    std::vector<double> u3;
};

struct Snapshot {
    double t = 0.0;
    std::vector<double> u1;  // [n3][n1], row-major (x1 fastest)
    std::vector<double> u3;
};

struct EnergyHistory {
    std::vector<double> t;
    std::vector<double> kinetic;
    std::vector<double> strain;
};

struct Results {
    std::string method;  // "mps" | "efit" | "fem"
    // Root attributes beyond method, scene, scene_toml and version (which the writer adds).
    // The standard ones (common/standard_attributes.tsv) are required with their types: the
    // writer refuses a file without them. The time loop (wave/time_loop.hpp) sets most of them.
    std::vector<std::pair<std::string, AttributeValue>> attributes;
    std::vector<ReceiverTrace> receivers;
    std::vector<double> snapshot_x1;
    std::vector<double> snapshot_x3;
    std::vector<Snapshot> snapshots;
    EnergyHistory energy;  // empty unless the scene asked for it

    void set(const std::string& key, AttributeValue value);
};

// The version string baked in at configure time (git describe).
[[nodiscard]] const char* suite_version();

// The results could not be stored: the disk is full, a quota or file-size limit is reached, an
// I/O error, the folder went away. what() is one line naming the file and the cause, e.g.
// "cannot write out.h5: No space left on device". The front end exits exit_cannot_write (4).
class ResultsWriteError : public std::runtime_error {
public:
    ResultsWriteError(const std::string& path, const std::string& cause)
        : std::runtime_error("cannot write " + path + ": " + cause) {}
};

// Write `results` for `scene` to `path` (+ `path` with .xdmf when there are snapshots).
// HDF5 builds the file in memory (its core driver, no file behind it); the bytes then go to a
// temporary name with write(2) and fsync(2), every call checked, and are renamed at the end.
// Throws ResultsWriteError when the system refuses them, std::runtime_error when HDF5 cannot
// build the file; on any failure neither file nor a temporary is left behind.
void write_results(const std::string& path, const Scene& scene, const Results& results);

// Throws std::runtime_error naming the path if it cannot be created (checked before any work).
void check_output_writable(const std::string& path);

}  // namespace wave
