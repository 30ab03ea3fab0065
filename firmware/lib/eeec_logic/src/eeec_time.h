// Wrap-safe time arithmetic for free-running 32-bit clocks.
//
// Arduino's micros() wraps every ~71.6 minutes and millis() every ~49.7 days;
// all comparisons go through an unsigned difference so a wrap never makes a
// deadline look infinitely far away (or long past).
#ifndef EEEC_TIME_H
#define EEEC_TIME_H

#include <stdint.h>

namespace eeec {

// Time elapsed from `since` to `now`, correct across one wrap of the clock.
inline uint32_t elapsed(uint32_t now, uint32_t since) { return now - since; }

// True once `now` has reached or passed `deadline` (valid while the two are
// less than half the clock range apart).
inline bool reached(uint32_t now, uint32_t deadline) {
    return static_cast<int32_t>(now - deadline) >= 0;
}

// A fixed-rate tick source: due() fires once per period and keeps the phase
// (no drift when the caller is late), but skips missed periods rather than
// bursting to catch up.
class Periodic {
public:
    explicit Periodic(uint32_t period = 1000) : period_(period), next_(0), started_(false) {}

    void set_period(uint32_t period) { period_ = period ? period : 1; }
    uint32_t period() const { return period_; }

    // Restart so that the first due() happens at `now` (+ `phase`).
    void restart(uint32_t now, uint32_t phase = 0) { next_ = now + phase; started_ = true; }

    bool due(uint32_t now) {
        if (!started_) { restart(now); }
        if (!reached(now, next_)) { return false; }
        next_ += period_;
        // more than a full period late (e.g. a long blocking call): resync
        if (reached(now, next_)) { next_ = now + period_; }
        return true;
    }

private:
    uint32_t period_;
    uint32_t next_;
    bool started_;
};

}  // namespace eeec

#endif
