// Optional per-sensor median filter over the last 1..9 readings.
//
// Invalid readings (no echo, no target, out of range, timeout) take a slot in
// the window but no part in the median. A too-close echo counts as a distance
// of 0 and comes out as SONAR_TOO_CLOSE when it is the median. The output is
// valid when the newest reading is valid, or when it is an echo heard beyond
// range (out_of_range) and valid readings are the majority of the window (one
// far spike between good echoes is bridged). A ping that heard nothing
// (no_echo, no_target, timeout) always passes through as it is: the filter
// never turns it into a distance or a clear road. The delay the filter adds
// to a step in distance is (window - 1) / 2 readings of that sensor; the
// protocol's median_window range keeps it inside the stopping budget. With an even number of valid readings the lower
// middle value is used: the closer obstacle is the safer guess.
// Window 1 passes readings through unchanged. Odd windows (3, 5) are the
// usual choice; even ones work, with the lower middle value.
#ifndef EEEC_MEDIAN_H
#define EEEC_MEDIAN_H

#include <stdint.h>

#include "sonar.h"

namespace eeec {

class MedianFilter {
public:
    static const uint8_t MAX_WINDOW = 9;

    explicit MedianFilter(uint8_t window = 1);

    // 1..MAX_WINDOW (otherwise returns false and keeps the old window).
    // Changing the window clears the history.
    bool set_window(uint8_t window);
    uint8_t window() const { return window_; }
    static bool window_ok(uint8_t window) { return window >= 1 && window <= MAX_WINDOW; }

    void reset();

    // Pushes a reading and returns the filtered one (same sensor/trigger time).
    SonarReading push(const SonarReading& r);

private:
    uint8_t window_;
    uint8_t fill_;
    uint8_t head_;
    uint16_t mm_[MAX_WINDOW];
    bool valid_[MAX_WINDOW];
};

}  // namespace eeec

#endif
