// Board config schemas: keys, ranges and defaults come from the protocol definition.
#include <string.h>

#include <initializer_list>
#include <new>

#include "doctest_include.h"
#include "board_config.h"
#include "eeec_protocol.h"

using namespace eeec;
namespace P = eeec::proto;

namespace {
uint8_t key(P::ConfigKey k) { return static_cast<uint8_t>(k); }
int32_t proto_default(P::ConfigKey k) {
    P::ConfigKeyInfo info;
    REQUIRE(P::config_key_info(k, info));
    return info.default_value;
}
}  // namespace

TEST_CASE("thalamus owns the sonar keys, with the protocol's defaults") {
    ConfigStore c(THALAMUS_SCHEMA);
    CHECK(c.key_count() == 3);
    CHECK(c.has(key(P::ConfigKey::sonar_interval_ms)));
    CHECK(c.has(key(P::ConfigKey::sonar_max_range_mm)));
    CHECK(c.has(key(P::ConfigKey::median_window)));
    CHECK_FALSE(c.has(key(P::ConfigKey::command_timeout_ms)));
    const SonarParams p = thalamus_sonar_params(c);
    CHECK(p.interval_us == static_cast<uint32_t>(proto_default(P::ConfigKey::sonar_interval_ms)) * 1000u);
    CHECK(p.max_mm == proto_default(P::ConfigKey::sonar_max_range_mm));
    CHECK(thalamus_median_window(c) == proto_default(P::ConfigKey::median_window));
    CHECK(p.echo_timeout_us <= p.interval_us);
}

TEST_CASE("motor owns the drive keys, with the protocol's defaults") {
    ConfigStore c(MOTOR_SCHEMA);
    CHECK(c.key_count() == 4);
    CHECK_FALSE(c.has(key(P::ConfigKey::median_window)));
    const MotorParams p = motor_params(c);
    // the failsafe's own bound: the setting less the clock and stamp latency of the board
    CHECK(p.command_timeout_ms == proto_default(P::ConfigKey::command_timeout_ms) - EEEC_COMMAND_AGE_GUARD_MS);
    CHECK(EEEC_COMMAND_AGE_GUARD_MS >= 3);   // the motor ELF in simavr drove on to 253-254 ms at 250
    CHECK(p.ramp_up_permille_per_s == proto_default(P::ConfigKey::ramp_up_permille_per_s));
    CHECK(p.ramp_down_permille_per_s == proto_default(P::ConfigKey::ramp_down_permille_per_s));
    CHECK(motor_status_interval_ms(c) == proto_default(P::ConfigKey::status_interval_ms));
    CHECK(p.rearm_min_commands == EEEC_REARM_MIN_COMMANDS);
}

TEST_CASE("the default MotorParams agree with the protocol's defaults") {
    ConfigStore c(MOTOR_SCHEMA);
    const MotorParams a = motor_params(c);
    const MotorParams b = default_motor_params();
    CHECK(a.command_timeout_ms == b.command_timeout_ms);
    CHECK(a.ramp_up_permille_per_s == b.ramp_up_permille_per_s);
    CHECK(a.ramp_down_permille_per_s == b.ramp_down_permille_per_s);
}

TEST_CASE("every key's whole range survives the conversion into the parameter structs") {
    // catches a protocol range outgrowing a uint16 field
    ConfigStore t(THALAMUS_SCHEMA);
    for (uint8_t i = 0; i < t.key_count(); ++i) {
        ConfigKeySpec s;
        REQUIRE(t.spec(t.key_at(i), &s));
        REQUIRE(t.set(t.key_at(i), s.max) == CFG_OK);
    }
    SonarParams p = thalamus_sonar_params(t);
    CHECK(p.interval_us == static_cast<uint32_t>(t.get(key(P::ConfigKey::sonar_interval_ms))) * 1000u);
    CHECK(p.max_mm == t.get(key(P::ConfigKey::sonar_max_range_mm)));
    ConfigStore m(MOTOR_SCHEMA);
    for (uint8_t i = 0; i < m.key_count(); ++i) {
        ConfigKeySpec s;
        REQUIRE(m.spec(m.key_at(i), &s));
        REQUIRE(m.set(m.key_at(i), s.max) == CFG_OK);
    }
    MotorParams q = motor_params(m);
    CHECK(q.command_timeout_ms == m.get(key(P::ConfigKey::command_timeout_ms)) - EEEC_COMMAND_AGE_GUARD_MS);
    CHECK(q.ramp_up_permille_per_s == m.get(key(P::ConfigKey::ramp_up_permille_per_s)));
    CHECK(q.ramp_down_permille_per_s == m.get(key(P::ConfigKey::ramp_down_permille_per_s)));
    CHECK(motor_status_interval_ms(m) == m.get(key(P::ConfigKey::status_interval_ms)));
}

TEST_CASE("out-of-range values are rejected and change nothing") {
    ConfigStore c(MOTOR_SCHEMA);
    const uint8_t k = key(P::ConfigKey::command_timeout_ms);
    ConfigKeySpec s;
    REQUIRE(c.spec(k, &s));
    const int32_t before = c.get(k);
    const uint16_t gen = c.generation();
    CHECK(c.set(k, s.min - 1) == CFG_OUT_OF_RANGE);
    CHECK(c.set(k, s.max + 1) == CFG_OUT_OF_RANGE);
    CHECK(c.get(k) == before);
    CHECK(c.generation() == gen);
    CHECK(c.set(k, s.min) == CFG_OK);
    CHECK(c.get(k) == s.min);
    CHECK(c.generation() != gen);
}

TEST_CASE("keys of the other board and unknown keys are rejected") {
    ConfigStore c(THALAMUS_SCHEMA);
    CHECK(c.set(key(P::ConfigKey::command_timeout_ms), 250) == CFG_UNKNOWN_KEY);
    CHECK(c.set(0, 1) == CFG_UNKNOWN_KEY);
    CHECK(c.set(200, 1) == CFG_UNKNOWN_KEY);
    CHECK(c.get(200) == 0);
}

namespace {
ConfigKeySpec spec_of(P::ConfigKey k) {
    ConfigKeySpec s;
    ConfigStore t(THALAMUS_SCHEMA);
    REQUIRE(t.spec(key(k), &s));
    return s;
}
}  // namespace

TEST_CASE("the echo timeout is the range's round trip + margin, within the ping interval") {
    ConfigStore c(THALAMUS_SCHEMA);
    SonarParams p = thalamus_sonar_params(c);
    CHECK(p.max_mm == 5000u);
    CHECK(p.echo_timeout_us == mm_to_echo_us(5000u, EEEC_SOUND_SPEED_MPS) + EEEC_SONAR_ECHO_MARGIN_US);  // 30.2 ms
    CHECK(p.echo_timeout_us <= p.interval_us);   // the reading comes before the next ping is due
    // a shorter range: a shorter timeout (the reading comes sooner)
    REQUIRE(c.set(key(P::ConfigKey::sonar_max_range_mm), 2000) == CFG_OK);
    p = thalamus_sonar_params(c);
    CHECK(p.echo_timeout_us == mm_to_echo_us(2000u, EEEC_SOUND_SPEED_MPS) + EEEC_SONAR_ECHO_MARGIN_US);  // 12.7 ms
    // a 1.9 m echo is a distance; one from 2.05 m that ends before the timeout is out_of_range
    // (an echo heard); the HC-SR04's 38 ms nothing-heard pulse is still high at the timeout: no_target
    SonarReading r;
    EchoCapture in = {true, true, 450u, 450u + mm_to_echo_us(1900u, EEEC_SOUND_SPEED_MPS)};
    REQUIRE(classify_echo(p, 0u, in, p.echo_timeout_us, &r));
    CHECK(r.status == SONAR_OK);
    CHECK(r.distance_mm == 1900u);
    EchoCapture beyond = {true, true, 450u, 450u + mm_to_echo_us(2050u, EEEC_SOUND_SPEED_MPS)};
    REQUIRE(beyond.fall_us < p.echo_timeout_us);
    REQUIRE(classify_echo(p, 0u, beyond, p.echo_timeout_us, &r));
    CHECK(r.status == SONAR_OUT_OF_RANGE);
    EchoCapture nothing = {true, false, 450u, 0u};
    CHECK_FALSE(classify_echo(p, 0u, nothing, p.echo_timeout_us - 1u, &r));
    REQUIRE(classify_echo(p, 0u, nothing, p.echo_timeout_us, &r));
    CHECK(r.status == SONAR_NO_TARGET);
    CHECK(r.distance_mm == 0);
}

TEST_CASE("every range the protocol allows tells nothing heard from an echo beyond range on an HC-SR04") {
    // the echo timeout (round trip + margin) must end before the sensor's ~38 ms nothing-heard
    // pulse (rising ~0.45 ms after the trigger): otherwise that pulse ends inside the timeout and
    // reads as an echo (at 10 m: a distance of 6.5 m)
    const ConfigKeySpec rng = spec_of(P::ConfigKey::sonar_max_range_mm);
    for (int32_t mm = rng.min; mm <= rng.max; mm += 50) {
        ConfigStore c(THALAMUS_SCHEMA);
        REQUIRE(c.set(key(P::ConfigKey::sonar_max_range_mm), mm) == CFG_OK);
        const SonarParams p = thalamus_sonar_params(c);
        CHECK(p.echo_timeout_us < EEEC_SONAR_NO_TARGET_PULSE_US);
        SonarReading r;
        EchoCapture hc = {true, true, 450u, 450u + EEEC_SONAR_NO_TARGET_PULSE_US};
        // polled late, after the pulse already ended: still no_target, never out_of_range or a distance
        REQUIRE(classify_echo(p, 0u, hc, 450u + EEEC_SONAR_NO_TARGET_PULSE_US + 100u, &r));
        CHECK(r.status == SONAR_NO_TARGET);
    }
    // a range whose timeout would outlast that pulse is refused whatever the protocol's bounds say
    uint32_t mm = 5000;
    while (sonar_interval_needed_us(mm) < EEEC_SONAR_NO_TARGET_PULSE_US) { ++mm; }
    CHECK(mm > 6000u);   // ~6.3 m
    REQUIRE(THALAMUS_SCHEMA.allowed != 0);
    CHECK(THALAMUS_SCHEMA.allowed(key(P::ConfigKey::sonar_max_range_mm), static_cast<int32_t>(mm - 1)));
    CHECK_FALSE(THALAMUS_SCHEMA.allowed(key(P::ConfigKey::sonar_max_range_mm), static_cast<int32_t>(mm)));
}

TEST_CASE("every ping interval and range the protocol allows measures the front every 150 ms") {
    // the motor board's front-stale bound: three sensors round robin, so the front's reading
    // is at most 3 intervals + its echo timeout old when the next one comes
    const ConfigKeySpec ivl = spec_of(P::ConfigKey::sonar_interval_ms);
    const ConfigKeySpec rng = spec_of(P::ConfigKey::sonar_max_range_mm);
    CHECK(3u * static_cast<uint32_t>(ivl.max) * 1000u + sonar_interval_needed_us(static_cast<uint32_t>(rng.max)) <=
          150000u);
    // the longest interval is accepted with the longest range (no conflict)
    ConfigStore c(THALAMUS_SCHEMA);
    CHECK(c.set(key(P::ConfigKey::sonar_interval_ms), ivl.max) == CFG_OK);
    CHECK(c.set(key(P::ConfigKey::sonar_max_range_mm), rng.max) == CFG_OK);
}

TEST_CASE("a ping interval too short for the farthest echo's round trip is refused, naming the other key") {
    ConfigStore c(THALAMUS_SCHEMA);
    const uint8_t ki = key(P::ConfigKey::sonar_interval_ms), kr = key(P::ConfigKey::sonar_max_range_mm);
    uint8_t other = 0;
    // 5 m takes 29.2 ms there and back (+1 ms for the burst): 20 ms pings cannot hear it
    CHECK(c.set(ki, 20, &other) == CFG_CONFLICT);
    CHECK(other == kr);
    CHECK(c.get(ki) == 33);
    // with 2 m (11.7 + 1 ms) they can; then 5 m is refused, naming the interval
    REQUIRE(c.set(kr, 2000) == CFG_OK);
    REQUIRE(c.set(ki, 20) == CFG_OK);
    other = 0;
    CHECK(c.set(kr, 5000, &other) == CFG_CONFLICT);
    CHECK(other == ki);
    CHECK(c.get(kr) == 2000);
    // the boundary: exactly the round trip + margin is accepted, one millisecond less is not
    const uint32_t need = sonar_interval_needed_us(5000u);
    CHECK(need == mm_to_echo_us(5000u, EEEC_SOUND_SPEED_MPS) + EEEC_SONAR_ECHO_MARGIN_US);
    const int32_t ok_ms = static_cast<int32_t>((need + 999u) / 1000u);   // 31
    REQUIRE(c.set(ki, ok_ms) == CFG_OK);
    CHECK(c.set(kr, 5000) == CFG_OK);
    CHECK(c.set(ki, ok_ms - 1) == CFG_CONFLICT);
    // the defaults are consistent with each other
    ConfigStore d(THALAMUS_SCHEMA);
    CHECK(d.check(ki, 33) == CFG_OK);
    CHECK(d.check(kr, 5000) == CFG_OK);
}

TEST_CASE("config results map to the protocol's ConfigStatus") {
    CHECK(config_status(CFG_OK) == static_cast<uint8_t>(P::ConfigStatus::ok));
    CHECK(config_status(CFG_UNKNOWN_KEY) == static_cast<uint8_t>(P::ConfigStatus::unknown_key));
    CHECK(config_status(CFG_OUT_OF_RANGE) == static_cast<uint8_t>(P::ConfigStatus::out_of_range));
    CHECK(config_status(CFG_NOT_ALLOWED) == static_cast<uint8_t>(P::ConfigStatus::out_of_range));
    CHECK(config_status(CFG_CONFLICT) == static_cast<uint8_t>(P::ConfigStatus::conflict));
    CHECK(config_status(CFG_NOT_PERMITTED) == static_cast<uint8_t>(P::ConfigStatus::not_permitted));
    CHECK(config_status(CFG_LOCKED) == static_cast<uint8_t>(P::ConfigStatus::locked));
}

TEST_CASE("for every pair of interval and range the board accepts, the reading comes before the next ping") {
    const ConfigKeySpec ivl = spec_of(P::ConfigKey::sonar_interval_ms);
    const ConfigKeySpec rng = spec_of(P::ConfigKey::sonar_max_range_mm);
    int accepted = 0;
    for (int32_t ms = ivl.min; ms <= ivl.max; ++ms) {
        for (int32_t mm = rng.min; mm <= rng.max; mm += 100) {
            ConfigStore c(THALAMUS_SCHEMA);
            // from the smallest range (any interval fits it), then the range asked for
            REQUIRE(c.set(key(P::ConfigKey::sonar_max_range_mm), rng.min) == CFG_OK);
            REQUIRE(c.set(key(P::ConfigKey::sonar_interval_ms), ms) == CFG_OK);
            if (c.set(key(P::ConfigKey::sonar_max_range_mm), mm) != CFG_OK) { continue; }
            ++accepted;
            const SonarParams p = thalamus_sonar_params(c);
            CHECK(p.echo_timeout_us == sonar_interval_needed_us(static_cast<uint32_t>(mm)));
            CHECK(p.echo_timeout_us <= p.interval_us);
            // an echo from the far limit, rising 0.45 ms after the trigger, ends inside the timeout
            CHECK(450u + mm_to_echo_us(static_cast<uint32_t>(mm), EEEC_SOUND_SPEED_MPS) < p.echo_timeout_us);
        }
    }
    CHECK(accepted > 100);
}

namespace {
// A schema with every rule kind, to test the store itself.
uint8_t test_key_at(uint8_t i) { return static_cast<uint8_t>(10 + i); }  // keys 10, 11
void test_spec(uint8_t, ConfigKeySpec* s) { s->min = 0; s->max = 100; s->def = 5; }
bool test_allowed(uint8_t, int32_t v) { return v % 2 == 1; }
bool test_consistent(const ConfigStore& c, uint8_t k, int32_t v, uint8_t* other) {
    const int32_t lo = k == 10 ? v : c.get(10);
    const int32_t hi = k == 11 ? v : c.get(11);
    if (lo > hi) { *other = k == 10 ? 11 : 10; return false; }
    return true;
}
const ConfigSchema TEST_SCHEMA = {2, test_key_at, test_spec, test_allowed, test_consistent};
}  // namespace

TEST_CASE("store: per-value rules and cross-key conflicts name the other key") {
    ConfigStore c(TEST_SCHEMA);
    CHECK(c.get(10) == 5);
    CHECK(c.index_of(11) == 1);
    CHECK(c.index_of(12) == ConfigStore::NOT_FOUND);
    CHECK(c.set(11, 4) == CFG_NOT_ALLOWED);
    uint8_t other = 0;
    CHECK(c.set(10, 7, &other) == CFG_CONFLICT);
    CHECK(other == 11);
    CHECK(c.set(11, 9) == CFG_OK);
    CHECK(c.set(10, 7) == CFG_OK);
    CHECK(c.set(11, 3, &other) == CFG_CONFLICT);
    CHECK(other == 10);
    CHECK(c.get(11) == 9);
}

TEST_CASE("failsafe reasons and motor modes are the protocol's wire values") {
    CHECK(static_cast<int>(P::FailsafeReason::none) == FS_NONE);
    CHECK(static_cast<int>(P::FailsafeReason::command_timeout) == FS_COMMAND_TIMEOUT);
    CHECK(static_cast<int>(P::FailsafeReason::host_request) == FS_HOST_REQUEST);
    CHECK(static_cast<int>(P::FailsafeReason::boot) == FS_BOOT);
    CHECK(static_cast<int>(P::FailsafeReason::watchdog_reset) == FS_WATCHDOG_RESET);
    CHECK(static_cast<int>(P::MotorMode::drive) == MODE_DRIVE);
    CHECK(static_cast<int>(P::MotorMode::brake) == MODE_BRAKE);
    CHECK(static_cast<int>(P::MotorMode::emergency_stop) == MODE_EMERGENCY_STOP);
    CHECK(static_cast<int>(P::MotorMode::rearm) == MODE_REARM);
    CHECK(static_cast<int>(P::SonarStatus::ok) == SONAR_OK);
    CHECK(static_cast<int>(P::SonarStatus::no_echo) == SONAR_NO_ECHO);
    CHECK(static_cast<int>(P::SonarStatus::out_of_range) == SONAR_OUT_OF_RANGE);
    CHECK(static_cast<int>(P::SonarStatus::timeout) == SONAR_TIMEOUT);
}

TEST_CASE("the boards list their keys in protocol order") {
    const ConfigStore t(THALAMUS_SCHEMA);
    CHECK(t.key_at(0) == key(P::ConfigKey::sonar_interval_ms));
    CHECK(t.key_at(1) == key(P::ConfigKey::sonar_max_range_mm));
    CHECK(t.key_at(2) == key(P::ConfigKey::median_window));
    const ConfigStore m(MOTOR_SCHEMA);
    CHECK(m.key_at(0) == key(P::ConfigKey::ramp_up_permille_per_s));
    CHECK(m.key_at(1) == key(P::ConfigKey::ramp_down_permille_per_s));
    CHECK(m.key_at(2) == key(P::ConfigKey::command_timeout_ms));
    CHECK(m.key_at(3) == key(P::ConfigKey::status_interval_ms));
}

TEST_CASE("a ping interval that just holds the echo timeout of the range is taken; one mm more range is a conflict") {
    // 3430 mm: a round trip of exactly 20 ms, + 1 ms margin = the 21 ms interval
    REQUIRE(sonar_interval_needed_us(3430) == 21000u);
    REQUIRE(sonar_interval_needed_us(3431) > 21000u);
    REQUIRE(sonar_interval_needed_us(3431) < 21021u);
    ConfigStore c(THALAMUS_SCHEMA);
    REQUIRE(c.set(key(P::ConfigKey::sonar_max_range_mm), 3430) == CFG_OK);
    CHECK(c.set(key(P::ConfigKey::sonar_interval_ms), 21) == CFG_OK);
    uint8_t other = 0;
    CHECK(c.set(key(P::ConfigKey::sonar_max_range_mm), 3431, &other) == CFG_CONFLICT);
    CHECK(other == key(P::ConfigKey::sonar_interval_ms));
    CHECK(c.get(key(P::ConfigKey::sonar_max_range_mm)) == 3430);
}

TEST_CASE("the generation never returns to one seen before: every change is applied") {
    ConfigStore c(MOTOR_SCHEMA);
    const uint8_t k = key(P::ConfigKey::command_timeout_ms);
    const uint16_t g0 = c.generation();
    REQUIRE(c.set(k, 100) == CFG_OK);
    const uint16_t g1 = c.generation();
    REQUIRE(c.set(k, 120) == CFG_OK);
    const uint16_t g2 = c.generation();
    c.reset_defaults();
    const uint16_t g3 = c.generation();
    CHECK(g1 != g0);
    CHECK(g2 != g1);
    CHECK(g2 != g0);
    CHECK(g3 != g2);
    CHECK(g3 != g1);   // a consumer that applied g1 sees the reset
    CHECK(g3 != g0);
    CHECK(c.get(k) == proto_default(P::ConfigKey::command_timeout_ms));
}

TEST_CASE("the build-time settings without a key are the board_config.h constants") {
    const MotorParams p = default_motor_params();
    CHECK(p.max_throttle_permille == EEEC_MAX_THROTTLE_PERMILLE);
    CHECK(p.min_command_interval_ms == EEEC_MIN_COMMAND_INTERVAL_MS);
    CHECK(p.report_hold_ms == EEEC_ENVELOPE_REPORT_MS);
    CHECK(p.rearm_min_commands == EEEC_REARM_MIN_COMMANDS);
    const EnvelopeLimits l = default_envelope_limits();
    CHECK(l.creep_permille == EEEC_CREEP_PERMILLE);
    CHECK(l.stall_permille == EEEC_STALL_PERMILLE);
    CHECK(l.stall_ms == EEEC_STALL_MS);
    CHECK(l.creep_mm_s == EEEC_CREEP_MM_S);
}

TEST_CASE("every envelope limit the board runs with is its board_config.h constant, whatever was in memory") {
    // the limits are built into stale stack memory (a placement copy of the returned value): a
    // limit the function leaves unset would keep the filler, never the build's constant
    for (int fill : {0x00, 0xA5, 0xFF}) {
        CAPTURE(fill);
        alignas(EnvelopeLimits) unsigned char buf[sizeof(EnvelopeLimits)];
        memset(buf, fill, sizeof buf);
        const EnvelopeLimits& l = *new (buf) EnvelopeLimits(default_envelope_limits());
        CHECK(l.front_stale_ms == EEEC_FRONT_STALE_MS);
        CHECK(l.median_lag_ms == EEEC_MEDIAN_LAG_MS);
        CHECK(l.speed_cap_mm_s == EEEC_SPEED_CAP_MM_S);
        CHECK(l.throttle_cap_permille == EEEC_THROTTLE_CAP_PERMILLE);
        CHECK(l.creep_mm_s == EEEC_CREEP_MM_S);
        CHECK(l.creep_permille == EEEC_CREEP_PERMILLE);
        CHECK(l.brake_mm_s2 == EEEC_BRAKE_DECEL_MM_S2);
        CHECK(l.drive_accel_mm_s2 == EEEC_DRIVE_ACCEL_MM_S2);
        CHECK(l.reaction_ms == EEEC_ENVELOPE_REACTION_MS);
        CHECK(l.margin_mm == EEEC_ENVELOPE_MARGIN_MM);
        CHECK(l.no_echo_creep_ms == EEEC_NO_ECHO_CREEP_MS);
        CHECK(l.release_ms == EEEC_ENVELOPE_RELEASE_MS);
        CHECK(l.um_per_tick == EEEC_WHEEL_UM_PER_TICK);
        CHECK(l.stall_permille == EEEC_STALL_PERMILLE);
        CHECK(l.stall_ms == EEEC_STALL_MS);
        CHECK(l.min_drive_accel_mm_s2 == EEEC_MIN_DRIVE_ACCEL_MM_S2);
        CHECK(l.motor_slowing_per_ks == EEEC_MOTOR_SLOWING_PER_KS);
        CHECK(l.resist_decel_mm_s2 == EEEC_RESIST_DECEL_MM_S2);
        CHECK(l.motor_lag_ms == EEEC_MOTOR_LAG_MS);
        CHECK(l.frozen_pings == EEEC_FROZEN_PINGS);
        CHECK(l.vanish_noise_mm == EEEC_VANISH_NOISE_MM);
    }
}

TEST_CASE("the sonar scheduler's defaults before configure() are the thalamus's") {
    const SonarParams d = default_sonar_params();
    const SonarParams t = thalamus_sonar_params(ConfigStore(THALAMUS_SCHEMA));
    CHECK(d.min_mm == t.min_mm);
    CHECK(d.max_mm == t.max_mm);
    CHECK(d.sound_speed_mps == t.sound_speed_mps);
    CHECK(d.max_pulse_us == t.max_pulse_us);
    CHECK(d.min_mm == EEEC_SONAR_MIN_RANGE_MM);
}
