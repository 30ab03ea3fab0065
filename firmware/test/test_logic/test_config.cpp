// Board config schemas: keys, ranges and defaults come from the protocol definition.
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
    CHECK(p.command_timeout_ms == proto_default(P::ConfigKey::command_timeout_ms));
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
    CHECK(q.command_timeout_ms == m.get(key(P::ConfigKey::command_timeout_ms)));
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

TEST_CASE("the echo timeout grows with a range beyond 5 m, within the ping interval") {
    ConfigStore c(THALAMUS_SCHEMA);
    CHECK(thalamus_sonar_params(c).echo_timeout_us == EEEC_SONAR_ECHO_TIMEOUT_US);   // 5 m: unchanged
    // the interval first: 10 m with 33 ms pings cannot work (see the conflict test below)
    REQUIRE(c.set(key(P::ConfigKey::sonar_interval_ms), 60) == CFG_OK);
    REQUIRE(c.set(key(P::ConfigKey::sonar_max_range_mm), 10000) == CFG_OK);
    SonarParams p = thalamus_sonar_params(c);
    CHECK(p.max_mm == 10000u);
    CHECK(p.echo_timeout_us == mm_to_echo_us(10000u, EEEC_SOUND_SPEED_MPS) + 1000u);   // 59.3 ms
    CHECK(p.echo_timeout_us > 59000u);
    CHECK(p.echo_timeout_us < p.interval_us);
    // a 9.5 m echo classifies as a distance, not a timeout
    SonarReading r;
    EchoCapture cap = {true, true, 100u, 100u + mm_to_echo_us(9500u, EEEC_SOUND_SPEED_MPS)};
    REQUIRE(classify_echo(p, 0u, cap, 59000u, &r));
    CHECK(r.status == SONAR_OK);
    CHECK(r.distance_mm >= 9499u);
    CHECK(r.distance_mm <= 9501u);
    // nothing within 10 m: a pulse still high past the farthest echo is out_of_range, not a timeout
    EchoCapture open = {true, false, 450u, 0u};
    const uint32_t past = 450u + mm_to_echo_us(10000u, EEEC_SOUND_SPEED_MPS) + 1u;
    REQUIRE(past < p.echo_timeout_us);
    REQUIRE(classify_echo(p, 0u, open, past, &r));
    CHECK(r.status == SONAR_OUT_OF_RANGE);
    // back to the default interval: refused while the range needs 60 ms
    CHECK(c.set(key(P::ConfigKey::sonar_interval_ms), 33) == CFG_CONFLICT);
    CHECK(c.get(key(P::ConfigKey::sonar_interval_ms)) == 60);
}

TEST_CASE("a ping interval too short for the farthest echo's round trip is refused, naming the other key") {
    ConfigStore c(THALAMUS_SCHEMA);
    const uint8_t ki = key(P::ConfigKey::sonar_interval_ms), kr = key(P::ConfigKey::sonar_max_range_mm);
    uint8_t other = 0;
    // 10 m takes 58.3 ms there and back (+1 ms for the burst): 33 ms pings cannot hear it
    CHECK(c.set(kr, 10000, &other) == CFG_CONFLICT);
    CHECK(other == ki);
    CHECK(c.get(kr) == 5000);
    // 5 m (29.2 + 1 ms) does not fit 20 ms pings either
    other = 0;
    CHECK(c.set(ki, 20, &other) == CFG_CONFLICT);
    CHECK(other == kr);
    CHECK(c.get(ki) == 33);
    // the boundary: exactly the round trip + margin is accepted, one millisecond less is not
    const uint32_t need = sonar_interval_needed_us(10000u);
    CHECK(need == mm_to_echo_us(10000u, EEEC_SOUND_SPEED_MPS) + EEEC_SONAR_ECHO_MARGIN_US);
    const int32_t ok_ms = static_cast<int32_t>((need + 999u) / 1000u);
    REQUIRE(c.set(ki, ok_ms) == CFG_OK);
    CHECK(c.set(kr, 10000) == CFG_OK);
    CHECK(c.set(ki, ok_ms - 1) == CFG_CONFLICT);
    // every value the defaults allow is consistent with the other default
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

TEST_CASE("the echo timeout shrinks to a short ping interval") {
    ConfigStore c(THALAMUS_SCHEMA);
    REQUIRE(c.set(key(P::ConfigKey::sonar_max_range_mm), 3000) == CFG_OK);   // 17.5 ms round trip
    REQUIRE(c.set(key(P::ConfigKey::sonar_interval_ms), 20) == CFG_OK);
    const SonarParams p = thalamus_sonar_params(c);
    CHECK(p.interval_us == 20000u);
    CHECK(p.echo_timeout_us == 20000u);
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
