// Checkpoint and restart (--checkpoint FILE --checkpoint-every S, --restart FILE): the state of a
// run at a time level, the time loop's (the step, the histories recorded so far, the blow-up
// monitor) and the solver's (its fields), written so that a run continued from it ends with the
// same results bit for bit as one that was never stopped.
//
// File: one per process (process 0: FILE, process r > 0: FILE.rank<r>), each written to a
// temporary, flushed to the disk and renamed over the previous one only when every process has
// written its part, so a crash or a full disk while writing leaves the previous checkpoint whole.
// Layout (little-endian): "WAVECKPT" + u32 format version; then records of [u32 name length][name]
// [u8 kind: 0 text, 1 f64, 2 i64][u64 count][payload]; then the FNV-1a 64 hash of everything before
// it, which the reader checks first (a truncated or damaged file is refused, never half-read).
//
// Identity: a checkpoint names the run it belongs to (method, numerics version, the scene text and
// the run-changing options, spacing, dt, the step count, the number of processes); --restart
// refuses one of another run, naming what differs.
#pragma once

#include <cstdint>
#include <map>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace wave {

// Refused input of --restart (another run's checkpoint, a damaged file): the front end exits 2.
class CheckpointError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

// The run stopped on SIGTERM (or --stop-at-step) after writing its checkpoint: exit 75.
class Preempted : public std::runtime_error {
public:
    Preempted(std::int64_t step, std::int64_t n_steps, std::string path);
    std::int64_t step, n_steps;
    std::string path;
};

// What the command line asks of checkpoints (RunContext::checkpoint).
struct CheckpointSettings {
    std::string path;               // --checkpoint: where to write ("" none)
    double every_s = 0.0;           // --checkpoint-every: wall seconds between checkpoints (0: only on SIGTERM)
    std::string restart;            // --restart: continue from this checkpoint ("" none)
    std::int64_t stop_at_step = -1; // --stop-at-step: write the checkpoint at this step and stop (tests)
    // Identity of the run, set by the front end: the text fields a checkpoint must match.
    std::map<std::string, std::string> identity;
};

class StateWriter {
public:
    void text(const std::string& name, const std::string& value);
    void f64(const std::string& name, std::span<const double> values);
    void i64(const std::string& name, std::span<const std::int64_t> values);
    void f64(const std::string& name, double value) { f64(name, std::span(&value, 1)); }
    void i64(const std::string& name, std::int64_t value) { i64(name, std::span(&value, 1)); }
    // The bytes of the file, hash included.
    [[nodiscard]] std::vector<unsigned char> bytes() const;

private:
    void record(const std::string& name, unsigned char kind, std::uint64_t count, const void* data,
                std::size_t size);
    std::vector<unsigned char> buf_;
};

class StateReader {
public:
    // Reads and checks the whole file (magic, version, hash); throws CheckpointError naming it.
    explicit StateReader(const std::string& path);
    [[nodiscard]] bool has(const std::string& name) const { return records_.count(name) != 0; }
    [[nodiscard]] std::string text(const std::string& name) const;
    [[nodiscard]] std::vector<double> f64(const std::string& name) const;
    [[nodiscard]] std::vector<std::int64_t> i64(const std::string& name) const;
    // Into a field of the size the run has allocated: throws CheckpointError on another size.
    void f64_into(const std::string& name, std::span<double> out) const;
    [[nodiscard]] double f64_scalar(const std::string& name) const;
    [[nodiscard]] std::int64_t i64_scalar(const std::string& name) const;
    [[nodiscard]] const std::string& path() const { return path_; }

private:
    struct Record {
        unsigned char kind;
        std::uint64_t count;
        std::size_t offset;
    };
    const Record& find(const std::string& name, unsigned char kind) const;
    std::string path_;
    std::vector<unsigned char> data_;
    std::map<std::string, Record> records_;
};

// The file of this process: path itself on process 0, path.rank<r> on the others.
[[nodiscard]] std::string checkpoint_part_path(const std::string& path, int rank);

// Writes `bytes` to a temporary beside `path`, flushed to the disk (fsync); returns the temporary's
// name. Throws std::runtime_error naming the file and the cause (and removes the temporary).
[[nodiscard]] std::string write_checkpoint_temporary(const std::string& path, const std::vector<unsigned char>& bytes);
// Renames the temporary over `path` (the previous checkpoint) and flushes the directory.
void commit_checkpoint(const std::string& temporary, const std::string& path);

}  // namespace wave
