#include "fear_display.h"

namespace eeec {

namespace {
const uint16_t LEVEL_DUTY[FEAR_LEVEL_MAX + 1] = {0, 100, 300, 600, 1000};
}

uint16_t fear_level_duty(uint8_t level) {
    return LEVEL_DUTY[level > FEAR_LEVEL_MAX ? FEAR_LEVEL_MAX : level];
}

FearDisplay::FearDisplay(uint32_t stale_ms)
    : stale_ms_(stale_ms), last_ms_(0), level_(0), intensity_(0), received_(false) {}

void FearDisplay::boot(uint32_t now_ms) {
    last_ms_ = now_ms;
    level_ = 0;
    intensity_ = 0;
    received_ = false;
}

bool FearDisplay::state(uint8_t level, uint16_t intensity_permille, uint32_t now_ms) {
    if (level > FEAR_LEVEL_MAX || intensity_permille > FEAR_INTENSITY_MAX) { return false; }
    level_ = level;
    intensity_ = intensity_permille;
    last_ms_ = now_ms;
    received_ = true;
    return true;
}

bool FearDisplay::fresh(uint32_t now_ms) const {
    // unsigned difference: right across the millis() wrap
    return received_ && static_cast<uint32_t>(now_ms - last_ms_) <= stale_ms_;
}

FearDisplayOut FearDisplay::show(uint32_t now_ms, bool failsafe) const {
    FearDisplayOut o;
    o.level = level_;
    if (failsafe) {
        o.show = FEAR_SHOW_FAILSAFE;
        o.duty_permille = 1000;
    } else if (!fresh(now_ms)) {
        o.show = FEAR_SHOW_STALE;
        const uint32_t period = EEEC_FEAR_BLINK_MS ? EEEC_FEAR_BLINK_MS : 1;
        o.duty_permille = (now_ms % period) < period / 2 ? EEEC_FEAR_STALE_DUTY : 0;
    } else {
        o.show = FEAR_SHOW_LEVEL;
        o.duty_permille = fear_level_duty(level_);
    }
    return o;
}

}  // namespace eeec
