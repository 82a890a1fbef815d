// Blow-up detection shared by the solvers (formulation.md §5): a non-finite value, or energy
// growing past 10x its peak during the source, stops the run naming the step and time (exit 3).
#pragma once

#include <cstdint>
#include <stdexcept>

namespace wave {

class BlowUp : public std::runtime_error {
public:
    BlowUp(std::int64_t step, double t, const char* what);
    std::int64_t step;
    double time;
};

class BlowUpMonitor {
public:
    // The reference is the largest energy sampled up to source_end and at the first non-zero
    // sample after it; after that sample, energy above factor x the reference is a blow-up.
    explicit BlowUpMonitor(double source_end, double factor = 10.0)
        : source_end_(source_end), factor_(factor) {}
    // Throws BlowUp. `energy` may be any positive norm-like measure of the state.
    void check(std::int64_t step, double t, double energy);
    // Its state, for a checkpoint: the reference so far and whether it is complete.
    [[nodiscard]] double peak() const { return peak_; }
    [[nodiscard]] bool reference_complete() const { return reference_complete_; }
    void restore(double peak, bool reference_complete) { peak_ = peak, reference_complete_ = reference_complete; }

private:
    double source_end_;
    double factor_;
    double peak_ = 0.0;
    bool reference_complete_ = false;
};

}  // namespace wave
