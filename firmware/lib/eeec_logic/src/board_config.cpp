#include "board_config.h"

#include "eeec_protocol.h"
#include "median.h"

namespace eeec {

namespace {

typedef proto::ConfigKey K;

uint8_t k(K key) { return static_cast<uint8_t>(key); }

void spec_from_protocol(uint8_t key, ConfigKeySpec* s) {
    proto::ConfigKeyInfo info;
    if (proto::config_key_info(static_cast<K>(key), info)) {
        s->min = info.min_value;
        s->max = info.max_value;
        s->def = info.default_value;
    } else {
        s->min = s->max = s->def = 0;
    }
}

uint8_t thalamus_key_at(uint8_t i) {
    switch (i) {
        case 0: return k(K::sonar_interval_ms);
        case 1: return k(K::sonar_max_range_mm);
        default: return k(K::median_window);
    }
}

bool thalamus_allowed(uint8_t key, int32_t v) {
    if (key == k(K::median_window)) { return v >= 1 && v <= MedianFilter::MAX_WINDOW; }
    if (key == k(K::sonar_max_range_mm)) {
        // the echo timeout of the range must end before an HC-SR04's nothing-heard pulse
        return v > EEEC_SONAR_MIN_RANGE_MM &&
               sonar_interval_needed_us(static_cast<uint32_t>(v)) < EEEC_SONAR_NO_TARGET_PULSE_US;
    }
    return true;
}

// A ping interval too short for the farthest echo's round trip cannot work: the reading
// (at the echo timeout, the round trip + margin) must come before the next ping is due, or
// the echo of one ping would still be under way when the next sensor fires. Refused
// whichever of the two keys is set last.
bool thalamus_consistent(const ConfigStore& store, uint8_t key, int32_t value, uint8_t* other) {
    const uint8_t ki = k(K::sonar_interval_ms);
    const uint8_t kr = k(K::sonar_max_range_mm);
    if (key != ki && key != kr) { return true; }
    const int32_t interval_ms = key == ki ? value : store.get(ki);
    const int32_t range_mm = key == kr ? value : store.get(kr);
    if (interval_ms <= 0 || range_mm <= 0) { return true; }  // the range check refuses these
    if (static_cast<uint32_t>(interval_ms) * 1000u >= sonar_interval_needed_us(static_cast<uint32_t>(range_mm))) {
        return true;
    }
    *other = key == ki ? kr : ki;
    return false;
}

uint8_t motor_key_at(uint8_t i) {
    switch (i) {
        case 0: return k(K::ramp_up_permille_per_s);
        case 1: return k(K::ramp_down_permille_per_s);
        case 2: return k(K::command_timeout_ms);
        default: return k(K::status_interval_ms);
    }
}

}  // namespace

uint8_t config_status(uint8_t result) {
    switch (result) {
        case CFG_OK: return static_cast<uint8_t>(proto::ConfigStatus::ok);
        case CFG_UNKNOWN_KEY: return static_cast<uint8_t>(proto::ConfigStatus::unknown_key);
        case CFG_NOT_PERMITTED: return static_cast<uint8_t>(proto::ConfigStatus::not_permitted);
        case CFG_LOCKED: return static_cast<uint8_t>(proto::ConfigStatus::locked);
        case CFG_CONFLICT: return static_cast<uint8_t>(proto::ConfigStatus::conflict);
        default: return static_cast<uint8_t>(proto::ConfigStatus::out_of_range);  // range, not allowed
    }
}

uint32_t sonar_interval_needed_us(uint32_t max_mm) {
    return mm_to_echo_us(max_mm, EEEC_SOUND_SPEED_MPS) + EEEC_SONAR_ECHO_MARGIN_US;
}

const ConfigSchema THALAMUS_SCHEMA = {3, thalamus_key_at, spec_from_protocol, thalamus_allowed,
                                      thalamus_consistent};
const ConfigSchema MOTOR_SCHEMA = {4, motor_key_at, spec_from_protocol, 0, 0};

SonarParams thalamus_sonar_params(const ConfigStore& c) {
    SonarParams p;
    p.interval_us = static_cast<uint32_t>(c.get(k(K::sonar_interval_ms))) * 1000u;
    p.min_mm = EEEC_SONAR_MIN_RANGE_MM;
    p.max_mm = static_cast<uint16_t>(c.get(k(K::sonar_max_range_mm)));
    // the echo timeout: the farthest accepted echo's round trip plus the burst before the echo
    // line rises. An echo heard beyond range ends before it (out_of_range); the HC-SR04's 38 ms
    // nothing-heard pulse is still high then (no_target). The conflict rule keeps it inside the
    // ping interval, so the reading comes before the next ping is due.
    p.echo_timeout_us = sonar_interval_needed_us(p.max_mm);
    p.sound_speed_mps = EEEC_SOUND_SPEED_MPS;
    p.enabled_mask = EEEC_SONAR_ENABLED_MASK;
    finish_sonar_params(&p);
    return p;
}

uint8_t thalamus_median_window(const ConfigStore& c) {
    return static_cast<uint8_t>(c.get(k(K::median_window)));
}

MotorParams motor_params(const ConfigStore& c) {
    MotorParams p;
    // the failsafe's own bound: the setting (50-250 ms) less the board's clock and stamp latency
    p.command_timeout_ms = static_cast<uint16_t>(c.get(k(K::command_timeout_ms)) - EEEC_COMMAND_AGE_GUARD_MS);
    p.rearm_min_commands = EEEC_REARM_MIN_COMMANDS;
    p.ramp_up_permille_per_s = static_cast<uint16_t>(c.get(k(K::ramp_up_permille_per_s)));
    p.ramp_down_permille_per_s = static_cast<uint16_t>(c.get(k(K::ramp_down_permille_per_s)));
    p.max_throttle_permille = EEEC_MAX_THROTTLE_PERMILLE;
    p.min_command_interval_ms = EEEC_MIN_COMMAND_INTERVAL_MS;
    p.report_hold_ms = EEEC_ENVELOPE_REPORT_MS;
    return p;
}

static_assert(EEEC_COMMAND_AGE_GUARD_MS >= 0 && EEEC_COMMAND_AGE_GUARD_MS < 20,
              "EEEC_COMMAND_AGE_GUARD_MS must stay well below the 50 ms minimum command timeout");
// issue 21: the front must be fresher than 150 ms; the stall check is the 300 ms
static_assert(EEEC_FRONT_STALE_MS <= 150, "EEEC_FRONT_STALE_MS must be <= 150 (issue 21)");
// front_echo_age_ms 65535 (nothing heard since the thalamus powered on) and 65534 (saturated)
// must always be beyond the bound: the envelope creeps on them without a special case
static_assert(EEEC_FROZEN_PINGS >= 2 && EEEC_FROZEN_PINGS <= 255, "EEEC_FROZEN_PINGS must be 2-255");
static_assert(EEEC_NO_ECHO_CREEP_MS < 0xFFFE, "EEEC_NO_ECHO_CREEP_MS must be below 65534 ms");
static_assert(EEEC_STALL_MS <= 300, "EEEC_STALL_MS must be <= 300 (issue 21)");
static_assert(EEEC_CREEP_PERMILLE <= EEEC_THROTTLE_CAP_PERMILLE && EEEC_CREEP_MM_S <= EEEC_SPEED_CAP_MM_S,
              "creep must be below the caps");
static_assert(EEEC_SPEED_CAP_MM_S <= 0xFFFF && EEEC_BRAKE_DECEL_MM_S2 > 0, "envelope limits out of range");

EnvelopeLimits default_envelope_limits() {
    EnvelopeLimits l;
    l.front_stale_ms = EEEC_FRONT_STALE_MS;
    l.median_lag_ms = EEEC_MEDIAN_LAG_MS;
    l.speed_cap_mm_s = EEEC_SPEED_CAP_MM_S;
    l.throttle_cap_permille = EEEC_THROTTLE_CAP_PERMILLE;
    l.creep_mm_s = EEEC_CREEP_MM_S;
    l.creep_permille = EEEC_CREEP_PERMILLE;
    l.brake_mm_s2 = EEEC_BRAKE_DECEL_MM_S2;
    l.drive_accel_mm_s2 = EEEC_DRIVE_ACCEL_MM_S2;
    l.reaction_ms = EEEC_ENVELOPE_REACTION_MS;
    l.margin_mm = EEEC_ENVELOPE_MARGIN_MM;
    l.no_echo_creep_ms = EEEC_NO_ECHO_CREEP_MS;
    l.release_ms = EEEC_ENVELOPE_RELEASE_MS;
    l.um_per_tick = EEEC_WHEEL_UM_PER_TICK;
    l.stall_permille = EEEC_STALL_PERMILLE;
    l.stall_ms = EEEC_STALL_MS;
    l.min_drive_accel_mm_s2 = EEEC_MIN_DRIVE_ACCEL_MM_S2;
    l.motor_slowing_per_ks = EEEC_MOTOR_SLOWING_PER_KS;
    l.resist_decel_mm_s2 = EEEC_RESIST_DECEL_MM_S2;
    l.motor_lag_ms = EEEC_MOTOR_LAG_MS;
    l.frozen_pings = EEEC_FROZEN_PINGS;
    l.vanish_noise_mm = EEEC_VANISH_NOISE_MM;
    return l;
}

MotorParams default_motor_params() {
    const ConfigStore c(MOTOR_SCHEMA);
    return motor_params(c);
}

uint16_t motor_status_interval_ms(const ConfigStore& c) {
    return static_cast<uint16_t>(c.get(k(K::status_interval_ms)));
}

}  // namespace eeec
