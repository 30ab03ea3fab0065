#include "ramp.h"

namespace eeec {

const int16_t RampLimiter::LIMIT;
const uint32_t RampLimiter::MAX_STEP_MS;

namespace {
int16_t clamp_permille(int32_t v) {
    if (v > RampLimiter::LIMIT) { return RampLimiter::LIMIT; }
    if (v < -RampLimiter::LIMIT) { return -RampLimiter::LIMIT; }
    return static_cast<int16_t>(v);
}
int32_t abs32(int32_t v) { return v < 0 ? -v : v; }
}  // namespace

RampLimiter::RampLimiter(uint16_t up, uint16_t down) : up_(up), down_(down), value_(0) {}

void RampLimiter::set_rates(uint16_t up, uint16_t down) {
    up_ = up;
    down_ = down;
}

void RampLimiter::reset(int16_t value) { value_ = static_cast<int32_t>(clamp_permille(value)) * 1000; }

int16_t RampLimiter::output() const {
    // round half away from zero so that a finished ramp reports the target exactly
    const int32_t q = (abs32(value_) + 500) / 1000;
    return static_cast<int16_t>(value_ < 0 ? -q : q);
}

int16_t RampLimiter::step(int16_t target_permille, uint32_t dt_ms) {
    if (dt_ms > MAX_STEP_MS) { dt_ms = MAX_STEP_MS; }
    const int32_t target = static_cast<int32_t>(clamp_permille(target_permille)) * 1000;
    // permille/s * ms = micro-units
    const int32_t up_step = static_cast<int32_t>(up_) * static_cast<int32_t>(dt_ms);
    const int32_t down_step = static_cast<int32_t>(down_) * static_cast<int32_t>(dt_ms);

    const bool crossing = (value_ > 0 && target < 0) || (value_ < 0 && target > 0);
    if (crossing) {
        // shrink toward 0 first; whatever budget is left is not carried
        // over into the other direction (the motor must pass through 0)
        const int32_t mag = abs32(value_);
        const int32_t left = mag > down_step ? mag - down_step : 0;
        value_ = value_ < 0 ? -left : left;
        return output();
    }
    const int32_t mag = abs32(value_);
    const int32_t tmag = abs32(target);
    const int32_t sign = (target != 0) ? (target < 0 ? -1 : 1) : (value_ < 0 ? -1 : 1);
    int32_t next;
    if (tmag > mag) {
        next = (tmag - mag > up_step) ? mag + up_step : tmag;
    } else {
        next = (mag - tmag > down_step) ? mag - down_step : tmag;
    }
    value_ = sign * next;
    return output();
}

}  // namespace eeec
