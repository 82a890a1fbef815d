#include "wave/monitor.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace wave {

namespace {
std::string message(std::int64_t step, double t, const char* what) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "the run blew up at step %lld, t = %.6g s: %s",
                  static_cast<long long>(step), t, what);
    return buf;
}
}  // namespace

BlowUp::BlowUp(std::int64_t s, double t, const char* what)
    : std::runtime_error(message(s, t, what)), step(s), time(t) {}

void BlowUpMonitor::check(std::int64_t step, double t, double energy) {
    if (!std::isfinite(energy)) throw BlowUp(step, t, "non-finite values");
    // The reference: every sample during the source and the first non-zero one after it (when
    // the step is long against the pulse, the samples during it may all fall before the energy
    // has built up; that first sample is then the pulse's energy).
    if (t <= source_end_ || !reference_complete_) {
        peak_ = std::max(peak_, energy);
        reference_complete_ = t > source_end_ && peak_ > 0.0;
        return;
    }
    if (energy > factor_ * peak_) throw BlowUp(step, t, "energy grew past 10x its peak");
}

}  // namespace wave
