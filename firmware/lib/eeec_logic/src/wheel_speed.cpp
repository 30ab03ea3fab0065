#include "wheel_speed.h"

#include "eeec_time.h"

namespace eeec {

int32_t WheelSpeed::update(int32_t ticks, uint32_t now_us) {
    if (!started_) {
        started_ = true;
        last_ticks_ = ticks;
        last_us_ = now_us;
        speed_mm_s_ = 0;
        return 0;
    }
    const uint32_t dt = elapsed(now_us, last_us_);
    if (dt == 0) { return speed_mm_s_; }
    // unsigned difference: correct across a wrap of the tick counter
    const int32_t dticks = static_cast<int32_t>(static_cast<uint32_t>(ticks) -
                                                static_cast<uint32_t>(last_ticks_));
    // um/us = m/s; * 1000 -> mm/s
    const int64_t num = static_cast<int64_t>(dticks) * um_per_tick_ * 1000;
    speed_mm_s_ = static_cast<int32_t>(num / static_cast<int64_t>(dt));
    last_ticks_ = ticks;
    last_us_ = now_us;
    return speed_mm_s_;
}

int32_t WheelSpeed::distance_mm(int32_t ticks) const {
    return static_cast<int32_t>(static_cast<int64_t>(ticks) * um_per_tick_ / 1000);
}

}  // namespace eeec
