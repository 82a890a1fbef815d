// A STREAM-like triad, a[i] = b[i] + s c[i], for the benchmarks' bandwidth bound: run it in the
// same process as the kernel it bounds. Counts 24 bytes per element (STREAM's convention; the
// write-allocate read is not counted), best of `repeats`.
#pragma once

#include <cstddef>

namespace wave {

struct TriadResult {
    double bytes_per_s = 0.0;
    int threads = 1;
    std::size_t elements = 0;
};

// threads <= 0: OpenMP's default.
[[nodiscard]] TriadResult measure_triad_bandwidth(std::size_t elements = std::size_t{1} << 25,
                                                  int threads = 0, int repeats = 7);

}  // namespace wave
