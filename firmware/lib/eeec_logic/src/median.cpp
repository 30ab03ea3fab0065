#include "median.h"

namespace eeec {

const uint8_t MedianFilter::MAX_WINDOW;

MedianFilter::MedianFilter(uint8_t window) : window_(1), fill_(0), head_(0) {
    if (!set_window(window)) { reset(); }
}

bool MedianFilter::set_window(uint8_t window) {
    if (!window_ok(window)) { return false; }
    window_ = window;
    reset();
    return true;
}

void MedianFilter::reset() {
    fill_ = 0;
    head_ = 0;
    for (uint8_t i = 0; i < MAX_WINDOW; ++i) { mm_[i] = 0; valid_[i] = false; }
}

SonarReading MedianFilter::push(const SonarReading& r) {
    if (window_ == 1) { return r; }
    // a too-close echo is a distance of 0 (an object in the blind zone), not a dropout:
    // the median passes it on as soon as it is the middle value
    const bool close = r.status == SONAR_TOO_CLOSE;
    const bool ok = r.status == SONAR_OK || close;
    mm_[head_] = r.status == SONAR_OK ? r.distance_mm : 0;
    valid_[head_] = ok;
    head_ = static_cast<uint8_t>((head_ + 1) % window_);
    if (fill_ < window_) { ++fill_; }

    uint16_t v[MAX_WINDOW];
    uint8_t n = 0;
    for (uint8_t i = 0; i < fill_; ++i) {
        if (valid_[i]) {
            // insertion sort into v[0..n]
            uint8_t j = n++;
            while (j > 0 && v[j - 1] > mm_[i]) { v[j] = v[j - 1]; --j; }
            v[j] = mm_[i];
        }
    }
    SonarReading out = r;
    // only an echo heard beyond range is bridged: a ping that heard nothing (no_echo, no_target,
    // timeout) passes through as it is, never as an older distance or a clear road
    const bool bridge = r.status == SONAR_OUT_OF_RANGE && 2u * n > fill_;
    if (ok || bridge) {
        out.distance_mm = v[(n - 1) / 2];
        // OK readings are >= min_mm > 0: a median of 0 comes from too-close echoes
        out.status = out.distance_mm == 0 ? SONAR_TOO_CLOSE : SONAR_OK;
    }
    return out;
}

}  // namespace eeec
