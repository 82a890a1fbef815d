#include "wave/progress.hpp"

#include <unistd.h>

#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace wave {

namespace {
std::atomic<int> g_signal{0};
extern "C" void on_signal(int sig) { g_signal.store(sig); }

void print_duration(char* buf, std::size_t n, double s) {
    if (s < 0 || s > 1e7) {
        std::snprintf(buf, n, "--");
    } else if (s < 60) {
        std::snprintf(buf, n, "%.1fs", s);
    } else {
        std::snprintf(buf, n, "%dm%02ds", static_cast<int>(s) / 60, static_cast<int>(s) % 60);
    }
}
}  // namespace

void install_interrupt_handler() {
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
}

bool interrupt_requested() { return g_signal.load(std::memory_order_relaxed) != 0; }
int received_signal() { return g_signal.load(std::memory_order_relaxed); }

void check_interrupt() {
    if (interrupt_requested()) throw Interrupted();
}

double progress_every_s() {
    const char* v = std::getenv("WAVE_PROGRESS_EVERY");
    if (v == nullptr || *v == '\0') return 5.0;
    char* end = nullptr;
    const double s = std::strtod(v, &end);
    if (end == v || *end != '\0' || !(s > 0.0) || !std::isfinite(s))
        throw std::invalid_argument(std::string("WAVE_PROGRESS_EVERY: '") + v +
                                    "' is not a positive number of seconds");
    return s;
}

Progress::Progress(std::string label, std::int64_t total_steps, double end_time, bool quiet)
    : label_(std::move(label)),
      total_(total_steps),
      end_time_(end_time),
      quiet_(quiet),
      tty_(::isatty(STDERR_FILENO) != 0),
      every_s_(tty_ ? 0.25 : progress_every_s()),
      start_(Clock::now()),
      last_print_(start_) {}

void Progress::update(std::int64_t step, double t) {
    if (quiet_ || (step & 15) != 0) return;
    const auto now = Clock::now();
    const double since = std::chrono::duration<double>(now - last_print_).count();
    if (since < every_s_) return;
    last_print_ = now;
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double eta = step > 0 ? elapsed * static_cast<double>(total_ - step) / step : -1.0;
    char e[32], r[32];
    print_duration(e, sizeof e, elapsed);
    print_duration(r, sizeof r, eta);
    std::fprintf(stderr, "%s%s: step %lld/%lld  t = %.3f/%.3f us  elapsed %s  ETA %s%s",
                 tty_ ? "\r" : "", label_.c_str(), static_cast<long long>(step),
                 static_cast<long long>(total_), t * 1e6, end_time_ * 1e6, e, r,
                 tty_ ? "\033[K" : "\n");
    std::fflush(stderr);
    printed_ = true;
}

void Progress::finish() {
    if (quiet_) return;
    const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
    char e[32];
    print_duration(e, sizeof e, elapsed);
    std::fprintf(stderr, "%s%s: %lld steps done in %s%s\n", tty_ && printed_ ? "\r" : "",
                 label_.c_str(), static_cast<long long>(total_), e, tty_ ? "\033[K" : "");
}

}  // namespace wave
