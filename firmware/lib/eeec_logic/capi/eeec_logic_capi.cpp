// Host-only C ABI over the firmware logic (see ../eeec_logic_capi.h).
// Not part of the AVR builds: the only heap use in the project lives here.
#include "../eeec_logic_capi.h"

#include <new>
#include <string.h>

#include "board_config.h"
#include "envelope.h"
#include "eeec_protocol.h"
#include "fear_display.h"
#include "link_policy.h"
#include "echo_age.h"
#include "median.h"
#include "motor_logic.h"
#include "sonar.h"
#include "wheel_speed.h"

using namespace eeec;
namespace P = eeec::proto;

// The C constants are wire values: lock them to the generated protocol and to the C++ enums.
#define SAME(c, e) (static_cast<int>(c) == static_cast<int>(e))
static_assert(SAME(EEEC_FS_NONE, P::FailsafeReason::none) && SAME(EEEC_FS_NONE, FS_NONE) &&
              SAME(EEEC_FS_COMMAND_TIMEOUT, P::FailsafeReason::command_timeout) &&
              SAME(EEEC_FS_COMMAND_TIMEOUT, FS_COMMAND_TIMEOUT) &&
              SAME(EEEC_FS_HOST_REQUEST, P::FailsafeReason::host_request) &&
              SAME(EEEC_FS_HOST_REQUEST, FS_HOST_REQUEST) &&
              SAME(EEEC_FS_BOOT, P::FailsafeReason::boot) && SAME(EEEC_FS_BOOT, FS_BOOT) &&
              SAME(EEEC_FS_WATCHDOG_RESET, P::FailsafeReason::watchdog_reset) &&
              SAME(EEEC_FS_WATCHDOG_RESET, FS_WATCHDOG_RESET) &&
              SAME(EEEC_FS_ENCODER_STALL, P::FailsafeReason::encoder_stall) &&
              SAME(EEEC_FS_ENCODER_STALL, FS_ENCODER_STALL),
              "FailsafeReason");
static_assert(SAME(EEEC_ENV_NONE, P::EnvelopeRule::none) && SAME(EEEC_ENV_NONE, ENV_NONE) &&
              SAME(EEEC_ENV_FRONT_STALE, P::EnvelopeRule::front_stale) && SAME(EEEC_ENV_FRONT_STALE, ENV_FRONT_STALE) &&
              SAME(EEEC_ENV_STOPPING_DISTANCE, P::EnvelopeRule::stopping_distance) &&
              SAME(EEEC_ENV_STOPPING_DISTANCE, ENV_STOPPING_DISTANCE) &&
              SAME(EEEC_ENV_OBJECT_VANISHED, P::EnvelopeRule::object_vanished) &&
              SAME(EEEC_ENV_OBJECT_VANISHED, ENV_OBJECT_VANISHED) &&
              SAME(EEEC_ENV_SPEED_CAP, P::EnvelopeRule::speed_cap) && SAME(EEEC_ENV_SPEED_CAP, ENV_SPEED_CAP) &&
              SAME(EEEC_ENV_THROTTLE_CAP, P::EnvelopeRule::throttle_cap) &&
              SAME(EEEC_ENV_THROTTLE_CAP, ENV_THROTTLE_CAP) &&
              SAME(EEEC_ENV_CREEP, P::EnvelopeRule::creep) && SAME(EEEC_ENV_CREEP, ENV_CREEP) &&
              SAME(EEEC_ENV_STALE_COMMAND, P::EnvelopeRule::stale_command) &&
              SAME(EEEC_ENV_STALE_COMMAND, ENV_STALE_COMMAND) &&
              SAME(EEEC_ENV_COMMAND_RATE, P::EnvelopeRule::command_rate) && SAME(EEEC_ENV_COMMAND_RATE, ENV_COMMAND_RATE),
              "EnvelopeRule");
static_assert(SAME(EEEC_MODE_DRIVE, P::MotorMode::drive) && SAME(EEEC_MODE_DRIVE, MODE_DRIVE) &&
              SAME(EEEC_MODE_BRAKE, P::MotorMode::brake) && SAME(EEEC_MODE_BRAKE, MODE_BRAKE) &&
              SAME(EEEC_MODE_EMERGENCY_STOP, P::MotorMode::emergency_stop) &&
              SAME(EEEC_MODE_EMERGENCY_STOP, MODE_EMERGENCY_STOP) &&
              SAME(EEEC_MODE_REARM, P::MotorMode::rearm) && SAME(EEEC_MODE_REARM, MODE_REARM),
              "MotorMode");
static_assert(SAME(EEEC_SONAR_OK, P::SonarStatus::ok) && SAME(EEEC_SONAR_OK, SONAR_OK) &&
              SAME(EEEC_SONAR_NO_ECHO, P::SonarStatus::no_echo) && SAME(EEEC_SONAR_NO_ECHO, SONAR_NO_ECHO) &&
              SAME(EEEC_SONAR_OUT_OF_RANGE, P::SonarStatus::out_of_range) &&
              SAME(EEEC_SONAR_OUT_OF_RANGE, SONAR_OUT_OF_RANGE) &&
              SAME(EEEC_SONAR_TIMEOUT, P::SonarStatus::timeout) && SAME(EEEC_SONAR_TIMEOUT, SONAR_TIMEOUT) &&
              SAME(EEEC_SONAR_TOO_CLOSE, P::SonarStatus::too_close) && SAME(EEEC_SONAR_TOO_CLOSE, SONAR_TOO_CLOSE) &&
              SAME(EEEC_SONAR_NO_TARGET, P::SonarStatus::no_target) && SAME(EEEC_SONAR_NO_TARGET, SONAR_NO_TARGET),
              "SonarStatus");
static_assert(SAME(EEEC_CMD_APPLIED, CMD_APPLIED) && SAME(EEEC_CMD_ARMED, CMD_ARMED) &&
              SAME(EEEC_CMD_ARM_REFUSED, CMD_ARM_REFUSED) &&
              SAME(EEEC_CMD_FAILSAFE_ENTERED, CMD_FAILSAFE_ENTERED) && SAME(EEEC_CMD_INVALID, CMD_INVALID) &&
              SAME(EEEC_CMD_REFUSED_STALE, CMD_REFUSED_STALE) && SAME(EEEC_CMD_REFUSED_RATE, CMD_REFUSED_RATE),
              "CommandEffect");
static_assert(SAME(EEEC_CFG_OK, CFG_OK) && SAME(EEEC_CFG_UNKNOWN_KEY, CFG_UNKNOWN_KEY) &&
              SAME(EEEC_CFG_OUT_OF_RANGE, CFG_OUT_OF_RANGE) && SAME(EEEC_CFG_NOT_ALLOWED, CFG_NOT_ALLOWED) &&
              SAME(EEEC_CFG_CONFLICT, CFG_CONFLICT) && SAME(EEEC_CFG_NOT_PERMITTED, CFG_NOT_PERMITTED) &&
              SAME(EEEC_CFG_LOCKED, CFG_LOCKED),
              "ConfigResult");
static_assert(SAME(EEEC_POLICY_OK, POLICY_OK) && SAME(EEEC_POLICY_NOT_HOST, POLICY_NOT_HOST) &&
              SAME(EEEC_POLICY_LOCKED, POLICY_LOCKED),
              "PolicyResult");
static_assert(SAME(EEEC_SONAR_ACT_IDLE, SonarScheduler::IDLE) &&
              SAME(EEEC_SONAR_ACT_TRIGGER_HIGH, SonarScheduler::TRIGGER_HIGH) &&
              SAME(EEEC_SONAR_ACT_TRIGGER_LOW, SonarScheduler::TRIGGER_LOW) &&
              SAME(EEEC_SONAR_ACT_READING, SonarScheduler::READING),
              "sonar actions");
static_assert(SAME(EEEC_FEAR_SHOW_LEVEL, P::FearDisplay::level) && SAME(EEEC_FEAR_SHOW_LEVEL, FEAR_SHOW_LEVEL) &&
              SAME(EEEC_FEAR_SHOW_STALE, P::FearDisplay::stale) && SAME(EEEC_FEAR_SHOW_STALE, FEAR_SHOW_STALE) &&
              SAME(EEEC_FEAR_SHOW_FAILSAFE, P::FearDisplay::failsafe) &&
              SAME(EEEC_FEAR_SHOW_FAILSAFE, FEAR_SHOW_FAILSAFE),
              "FearDisplay");
#undef SAME

struct eeec_motor {
    ConfigStore config;
    MotorLogic logic;
    FearDisplay fear;
    eeec_motor() : config(MOTOR_SCHEMA), logic(motor_params(config)) {
        logic.boot(0, FS_BOOT);
        fear.boot(0);
    }
};

struct eeec_thalamus {
    ConfigStore config;
    SonarScheduler sched;
    MedianFilter filters[3];
    EchoAge front_echo;  // raw front readings, before the median (echo_age.h)
    MotorLinkWatch motor_link;
    eeec_thalamus() : config(THALAMUS_SCHEMA), sched(3) { apply(); }
    void apply() {
        sched.configure(thalamus_sonar_params(config));
        for (int i = 0; i < 3; ++i) { filters[i].set_window(thalamus_median_window(config)); }
    }
};

namespace {
const ConfigSchema* schema_of(int board) {
    if (board == EEEC_BOARD_THALAMUS) { return &THALAMUS_SCHEMA; }
    if (board == EEEC_BOARD_MOTOR) { return &MOTOR_SCHEMA; }
    return 0;
}
bool board_has(int board, int key) {
    const ConfigSchema* s = schema_of(board);
    if (!s || key < 0 || key > 255) { return false; }
    for (uint8_t i = 0; i < s->key_count; ++i) {
        if (s->key_at(i) == key) { return true; }
    }
    return false;
}
void to_c(const SonarReading& r, eeec_sonar_reading* out) {
    out->sensor = r.sensor;
    out->status = r.status;
    out->distance_mm = r.distance_mm;
    out->echo_us = r.echo_us;
    out->trigger_us = r.trigger_us;
}
}  // namespace

extern "C" {

int eeec_capi_version(void) { return EEEC_CAPI_VERSION; }

int eeec_config_key_count(int board) {
    const ConfigSchema* s = schema_of(board);
    return s ? s->key_count : 0;
}

int eeec_config_key_at(int board, int index) {
    const ConfigSchema* s = schema_of(board);
    if (!s || index < 0 || index >= s->key_count) { return -1; }
    return s->key_at(static_cast<uint8_t>(index));
}

const char* eeec_config_key_name(int board, int key) {
    if (!board_has(board, key)) { return 0; }
    return P::to_string(static_cast<P::ConfigKey>(key));
}

int eeec_config_key_lookup(int board, const char* name) {
    if (!name) { return -1; }
    for (int i = 0; i < eeec_config_key_count(board); ++i) {
        const int key = eeec_config_key_at(board, i);
        const char* n = eeec_config_key_name(board, key);
        if (n && strcmp(n, name) == 0) { return key; }
    }
    return -1;
}

int eeec_config_key_spec(int board, int key, int32_t* min, int32_t* max, int32_t* def) {
    if (!board_has(board, key)) { return -1; }
    ConfigKeySpec spec;
    schema_of(board)->spec(static_cast<uint8_t>(key), &spec);
    if (min) { *min = spec.min; }
    if (max) { *max = spec.max; }
    if (def) { *def = spec.def; }
    return 0;
}

const char* eeec_config_result_name(int result) {
    switch (result) {
        case CFG_OK: return "ok";
        case CFG_UNKNOWN_KEY: return "unknown key";
        case CFG_OUT_OF_RANGE: return "out of range";
        case CFG_NOT_ALLOWED: return "not an allowed value";
        case CFG_CONFLICT: return "conflicts with another key";
        case CFG_NOT_PERMITTED: return "not permitted (the sender is not the host)";
        case CFG_LOCKED: return "locked while armed";
        default: return "unknown result";
    }
}

int eeec_config_status(int result) {
    return config_status(static_cast<uint8_t>(result < 0 || result > 255 ? 255 : result));
}

int eeec_frame_policy(int sender, int msg_id) {
    return frame_policy(static_cast<uint8_t>(sender & 0xFF), static_cast<uint8_t>(msg_id & 0xFF));
}

int eeec_motor_config_policy(int key, int armed) {
    return motor_config_policy(static_cast<uint8_t>(key & 0xFF), armed != 0);
}

int eeec_thalamus_config_policy(int key, int vehicle_armed) {
    return thalamus_config_policy(static_cast<uint8_t>(key & 0xFF), vehicle_armed != 0);
}

eeec_motor* eeec_motor_create(void) { return new (std::nothrow) eeec_motor(); }
void eeec_motor_destroy(eeec_motor* m) { delete m; }

void eeec_motor_boot(eeec_motor* m, uint32_t now_ms, uint8_t reason) {
    m->logic.boot(now_ms, reason);
    m->fear.boot(now_ms);
}

int eeec_motor_fear_state(eeec_motor* m, uint32_t now_ms, int level, int intensity_permille) {
    if (level < 0 || level > 255 || intensity_permille < 0 || intensity_permille > 0xFFFF) { return 0; }
    return m->fear.state(static_cast<uint8_t>(level), static_cast<uint16_t>(intensity_permille), now_ms) ? 1 : 0;
}

void eeec_motor_fear_show(const eeec_motor* m, uint32_t now_ms, eeec_fear_output* out) {
    if (!out) { return; }
    const FearDisplayOut o = m->fear.show(now_ms, !m->logic.failsafe().armed());
    out->duty_permille = o.duty_permille;
    out->show = o.show;
    out->level = o.level;
}

int eeec_fear_level_duty(int level) {
    return fear_level_duty(static_cast<uint8_t>(level < 0 ? 0 : (level > 255 ? 255 : level)));
}

int eeec_motor_config_set(eeec_motor* m, int key, int32_t value) {
    if (key < 0 || key > 255) { return CFG_UNKNOWN_KEY; }
    const uint8_t r = m->config.set(static_cast<uint8_t>(key), value);
    if (r == CFG_OK) { m->logic.configure(motor_params(m->config)); }
    return r;
}

int32_t eeec_motor_config_get(const eeec_motor* m, int key) {
    return (key < 0 || key > 255) ? 0 : m->config.get(static_cast<uint8_t>(key));
}

uint16_t eeec_motor_command_timeout_ms(const eeec_motor* m) { return m->logic.failsafe().command_timeout(); }

int eeec_motor_command(eeec_motor* m, uint32_t now_ms, int mode, int16_t throttle_permille,
                       int brake_level, uint16_t seq) {
    if (mode < 0 || mode > 255) { return CMD_INVALID; }
    MotorCommandIn c;
    c.mode = static_cast<uint8_t>(mode);
    c.throttle_permille = throttle_permille;
    c.brake_level = static_cast<uint8_t>(brake_level < 0 ? 0 : (brake_level > 255 ? 255 : brake_level));
    c.seq = seq;
    return m->logic.command(c, now_ms);
}

void eeec_motor_front(eeec_motor* m, uint32_t now_ms, int status, uint16_t distance_mm, uint16_t age_ms,
                      uint16_t range_mm, int fresh, uint16_t echo_age_ms) {
    FrontReading r;
    r.status = static_cast<uint8_t>(status < 0 || status > 255 ? 255 : status);
    r.distance_mm = distance_mm;
    r.age_ms = age_ms;
    r.range_mm = range_mm;
    r.fresh = fresh != 0;
    r.echo_age_ms = echo_age_ms;
    m->logic.front(r, now_ms);
}

void eeec_motor_encoder(eeec_motor* m, uint32_t now_ms, int32_t ticks) { m->logic.encoder(ticks, now_ms); }

uint16_t eeec_motor_last_command_seq(const eeec_motor* m) { return m->logic.last_command_seq(); }

void eeec_motor_set_envelope(eeec_motor* m, int on) { m->logic.set_envelope(on != 0); }

uint32_t eeec_envelope_stopping_distance_mm(uint32_t speed_mm_s) {
    const Envelope e(default_envelope_limits());
    return e.stopping_distance_mm(speed_mm_s);
}

void eeec_motor_step(eeec_motor* m, uint32_t now_ms, eeec_motor_output* out) {
    const MotorOutput o = m->logic.step(now_ms);
    if (!out) { return; }
    const Failsafe& fs = m->logic.failsafe();
    out->applied_permille = m->logic.applied();
    out->pwm_permille = o.pwm_permille;
    out->reverse = o.reverse;
    out->brake = o.brake;
    out->brake_level = o.brake_level;
    out->armed = fs.armed();
    out->failsafe_reason = fs.reason();
    out->last_reason = fs.last_reason();
    out->mode = m->logic.mode();
    out->target_permille = m->logic.target();
    out->trips = fs.trips();
    out->command_age_ms = fs.command_age(now_ms);
    out->envelope_rule = m->logic.envelope_rule();
    out->envelope_gap_mm = m->logic.envelope_gap_mm();
    out->front_age_ms = m->logic.front_age_ms(now_ms);
    out->last_command_seq = m->logic.last_command_seq();
    out->envelope_speed_mm_s = m->logic.envelope().speed_mm_s(now_ms);
}

int32_t eeec_wheel_speed_mm_s(int32_t ticks, uint32_t dt_us, uint32_t um_per_tick) {
    if (dt_us == 0) { return 0; }
    WheelSpeed w(um_per_tick);
    w.update(0, 0);
    return w.update(ticks, dt_us);
}

uint32_t eeec_sonar_echo_us_to_mm(uint32_t echo_us, uint16_t sound_speed_mps) {
    return echo_us_to_mm(echo_us, sound_speed_mps);
}

uint32_t eeec_sonar_mm_to_echo_us(uint32_t mm, uint16_t sound_speed_mps) {
    return mm_to_echo_us(mm, sound_speed_mps);
}

int eeec_sonar_classify(uint32_t trigger_us, int rose, uint32_t rise_us, int fell, uint32_t fall_us,
                        uint32_t now_us, uint32_t echo_timeout_us, uint16_t min_mm, uint16_t max_mm,
                        uint16_t sound_speed_mps, eeec_sonar_reading* out) {
    SonarParams p = default_sonar_params();
    p.echo_timeout_us = echo_timeout_us;
    p.min_mm = min_mm;
    p.max_mm = max_mm;
    p.sound_speed_mps = sound_speed_mps;
    EchoCapture cap;
    cap.rose = rose != 0;
    cap.fell = fell != 0;
    cap.rise_us = rise_us;
    cap.fall_us = fall_us;
    SonarReading r;
    r.sensor = 0;
    r.trigger_us = trigger_us;
    if (!classify_echo(p, trigger_us, cap, now_us, &r)) { return 0; }
    if (out) { to_c(r, out); }
    return 1;
}

eeec_thalamus* eeec_thalamus_create(void) { return new (std::nothrow) eeec_thalamus(); }
void eeec_thalamus_destroy(eeec_thalamus* t) { delete t; }

int eeec_thalamus_config_set(eeec_thalamus* t, int key, int32_t value) {
    if (key < 0 || key > 255) { return CFG_UNKNOWN_KEY; }
    const uint8_t r = t->config.set(static_cast<uint8_t>(key), value);
    if (r == CFG_OK) { t->apply(); }
    return r;
}

int32_t eeec_thalamus_config_get(const eeec_thalamus* t, int key) {
    return (key < 0 || key > 255) ? 0 : t->config.get(static_cast<uint8_t>(key));
}

void eeec_thalamus_params(const eeec_thalamus* t, uint32_t* interval_us, uint32_t* echo_timeout_us,
                          uint16_t* min_mm, uint16_t* max_mm, uint16_t* sound_speed_mps) {
    const SonarParams& p = t->sched.params();
    if (interval_us) { *interval_us = p.interval_us; }
    if (echo_timeout_us) { *echo_timeout_us = p.echo_timeout_us; }
    if (min_mm) { *min_mm = p.min_mm; }
    if (max_mm) { *max_mm = p.max_mm; }
    if (sound_speed_mps) { *sound_speed_mps = p.sound_speed_mps; }
}

void eeec_thalamus_motor_status(eeec_thalamus* t, int armed, uint32_t now_ms) {
    t->motor_link.heard(armed != 0, now_ms);
}

int eeec_thalamus_vehicle_armed(eeec_thalamus* t, uint32_t now_ms) {
    return t->motor_link.vehicle_armed(now_ms) ? 1 : 0;
}

int eeec_thalamus_poll(eeec_thalamus* t, uint32_t now_us, int rose, uint32_t rise_us, int fell,
                       uint32_t fall_us, uint8_t* sensor, eeec_sonar_reading* out) {
    EchoCapture cap;
    cap.rose = rose != 0;
    cap.fell = fell != 0;
    cap.rise_us = rise_us;
    cap.fall_us = fall_us;
    SonarReading r;
    const SonarScheduler::Action a = t->sched.poll(now_us, cap, &r);
    if (sensor) { *sensor = a.sensor; }
    if (a.kind == SonarScheduler::READING && out) {
        if (r.sensor == 0) { t->front_echo.reading(r.status, r.trigger_us); }
        const SonarReading f = r.sensor < 3 ? t->filters[r.sensor].push(r) : r;
        to_c(f, out);
    }
    return a.kind;
}

uint16_t eeec_thalamus_front_echo_age_ms(eeec_thalamus* t, uint32_t now_us) { return t->front_echo.age_ms(now_us); }

}  // extern "C"
