// Progress of a long run on stderr: one line updated in place on a terminal, a line every few
// seconds otherwise (WAVE_PROGRESS_EVERY seconds, default 5), nothing with --quiet. Also the
// SIGINT flag the time loops poll.
#pragma once

#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace wave {

// The seconds between progress lines when stderr is not a terminal: the environment's
// WAVE_PROGRESS_EVERY (a positive number; a log of a cluster job may want fewer, a test sooner
// ones), else 5. Throws std::invalid_argument naming the variable for anything else.
[[nodiscard]] double progress_every_s();

class Progress {
public:
    Progress(std::string label, std::int64_t total_steps, double end_time, bool quiet);
    // Cheap: looks at the clock only every few steps.
    void update(std::int64_t step, double t);
    void finish();

private:
    using Clock = std::chrono::steady_clock;
    std::string label_;
    std::int64_t total_;
    double end_time_;
    bool quiet_;
    bool tty_;
    double every_s_;
    Clock::time_point start_;
    Clock::time_point last_print_;
    bool printed_ = false;
};

// Thrown by a time loop that saw SIGINT/SIGTERM; the front end exits 130 without writing results.
class Interrupted : public std::runtime_error {
public:
    Interrupted() : std::runtime_error("interrupted") {}
};

void install_interrupt_handler();
[[nodiscard]] bool interrupt_requested();
// The signal that arrived (SIGINT, SIGTERM), 0 if none.
[[nodiscard]] int received_signal();
// Throws Interrupted if a signal arrived.
void check_interrupt();

}  // namespace wave
