#include "sonar.h"

#include "eeec_time.h"

namespace eeec {

const uint8_t SonarScheduler::MAX_SENSORS;
const uint32_t SonarScheduler::TRIGGER_PULSE_US;
const uint8_t SonarScheduler::NONE;
const uint32_t SonarScheduler::NOTHING_DUE;

uint32_t echo_us_to_mm(uint32_t echo_us, uint16_t sound_speed_mps) {
    // mm = us * (m/s) / 2000 (round trip); 64-bit so a 1 s pulse cannot overflow
    uint64_t num = static_cast<uint64_t>(echo_us) * sound_speed_mps + 1000u;
    return static_cast<uint32_t>(num / 2000u);
}

uint32_t mm_to_echo_us(uint32_t mm, uint16_t sound_speed_mps) {
    if (sound_speed_mps == 0) { return 0xFFFFFFFFu; }
    uint64_t num = static_cast<uint64_t>(mm) * 2000u + sound_speed_mps / 2u;
    return static_cast<uint32_t>(num / sound_speed_mps);
}

void finish_sonar_params(SonarParams* p) {
    p->max_pulse_us = mm_to_echo_us(p->max_mm, p->sound_speed_mps);
}

SonarParams default_sonar_params() {
    SonarParams p;
    p.interval_us = 33000u;
    p.echo_timeout_us = 30000u;
    p.min_mm = 20u;
    p.max_mm = 5000u;
    p.sound_speed_mps = 343u;
    p.enabled_mask = 0x07u;
    finish_sonar_params(&p);
    return p;
}

namespace {
// Time from `since` to `now`; 0 if `since` is later (an edge the interrupt stamped
// after the caller read the clock), never a wrapped-around ~71 minutes.
uint32_t age_us(uint32_t now, uint32_t since) {
    const uint32_t d = elapsed(now, since);
    return d >= 0x80000000u ? 0u : d;
}
}  // namespace

bool classify_echo(const SonarParams& p, uint32_t trigger_us, const EchoCapture& cap,
                   uint32_t now_us, SonarReading* out) {
    const uint32_t timeout = p.echo_timeout_us;
    const bool timed_out = age_us(now_us, trigger_us) >= timeout;
    out->distance_mm = 0;
    out->echo_us = 0;
    // an edge at or after the timeout came after the ping was over (seen by a late poll)
    const bool rose = cap.rose && elapsed(cap.rise_us, trigger_us) < timeout;
    const bool fell = rose && cap.fell && elapsed(cap.fall_us, trigger_us) < timeout;
    if (fell) {
        const uint32_t width = elapsed(cap.fall_us, cap.rise_us);
        out->echo_us = width;
        if (width > p.max_pulse_us) {
            out->status = SONAR_OUT_OF_RANGE;    // an echo heard, from beyond the range
            return true;
        }
        // once per ping, at its end: the one division of a reading
        const uint32_t mm = echo_us_to_mm(width, p.sound_speed_mps);
        if (mm < p.min_mm) {
            out->status = SONAR_TOO_CLOSE;       // a near object, never a clear road
        } else if (mm > p.max_mm) {
            out->status = SONAR_OUT_OF_RANGE;    // rounding at the far limit
        } else {
            out->status = SONAR_OK;
            out->distance_mm = static_cast<uint16_t>(mm);
        }
        return true;
    }
    if (!timed_out) { return false; }
    if (!rose) {
        out->status = SONAR_NO_ECHO;
        return true;
    }
    // the line was still high at the timeout: its width then (rise_us is before the timeout)
    const uint32_t high_us = timeout - elapsed(cap.rise_us, trigger_us);
    out->echo_us = high_us;
    // wider than the farthest accepted echo: nothing heard within range (HC-SR04: its ~38 ms
    // nothing-heard pulse); narrower: it rose too late to be measured
    out->status = high_us > p.max_pulse_us ? SONAR_NO_TARGET : SONAR_TIMEOUT;
    return true;
}

SonarScheduler::SonarScheduler(uint8_t sensor_count)
    : params_(default_sonar_params()),
      flight_(params_),
      count_(sensor_count > MAX_SENSORS ? MAX_SENSORS : sensor_count),
      phase_(PHASE_IDLE),
      active_(0),
      started_(false),
      last_trigger_us_(0),
      pings_(0) {
    for (uint8_t i = 0; i < SONAR_STATUS_COUNT; ++i) { counts_[i] = 0; }
    // so that the first ping goes to sensor 0
    active_ = count_ ? static_cast<uint8_t>(count_ - 1) : 0;
}

void SonarScheduler::configure(const SonarParams& p) {
    params_ = p;
    finish_sonar_params(&params_);
}

uint8_t SonarScheduler::next_enabled(uint8_t after) const {
    for (uint8_t k = 1; k <= count_; ++k) {
        const uint8_t i = static_cast<uint8_t>((after + k) % count_);
        if (params_.enabled_mask & (1u << i)) { return i; }
    }
    return NONE;
}

SonarScheduler::Action SonarScheduler::poll(uint32_t now_us, const EchoCapture& cap,
                                            SonarReading* out) {
    Action a;
    a.kind = IDLE;
    a.sensor = active_;
    if (phase_ == PHASE_TRIGGER) {
        if (elapsed(now_us, last_trigger_us_) >= TRIGGER_PULSE_US) {
            phase_ = PHASE_WAIT;
            a.kind = TRIGGER_LOW;
        }
        return a;
    }
    if (phase_ == PHASE_WAIT) {
        if (classify_echo(flight_, last_trigger_us_, cap, now_us, out)) {
            out->sensor = active_;
            out->trigger_us = last_trigger_us_;
            if (out->status < SONAR_STATUS_COUNT && counts_[out->status] != 0xFFFFu) {
                ++counts_[out->status];
            }
            phase_ = PHASE_IDLE;
            a.kind = READING;
        }
        return a;
    }
    // idle: is the next ping due?
    if (started_ && elapsed(now_us, last_trigger_us_) < params_.interval_us) { return a; }
    if (count_ == 0) { return a; }
    const uint8_t next = next_enabled(active_);
    if (next == NONE) { return a; }
    // Late polls (a long serial burst) start the ping now rather than
    // catching up: pings never come closer together than the interval.
    started_ = true;
    last_trigger_us_ = now_us;
    active_ = next;
    flight_ = params_;
    phase_ = PHASE_TRIGGER;
    ++pings_;
    a.kind = TRIGGER_HIGH;
    a.sensor = next;
    return a;
}

uint32_t SonarScheduler::idle_for_us(uint32_t now_us) const {
    if (phase_ == PHASE_TRIGGER) { return 0; }
    // as poll() reckons: a wait ends at the ping's timeout (classify_echo; the echo's end comes
    // with the capture), an idle scheduler's at the next ping
    uint32_t gone;
    uint32_t span;
    if (phase_ == PHASE_WAIT) {
        gone = age_us(now_us, last_trigger_us_);
        span = flight_.echo_timeout_us;
    } else {
        if (count_ == 0 || next_enabled(active_) == NONE) { return NOTHING_DUE; }
        if (!started_) { return 0; }
        gone = elapsed(now_us, last_trigger_us_);
        span = params_.interval_us;
    }
    return gone >= span ? 0u : span - gone;
}

}  // namespace eeec
