// The C ABI the bench loads through ctypes behaves like the C++ classes.
#include "doctest_include.h"
#include "eeec_logic_capi.h"
#include "link_policy.h"

#include <string.h>

TEST_CASE("capi: motor failsafe trips after the command timeout and stays braked") {
    eeec_motor* m = eeec_motor_create();
    REQUIRE(m != 0);
    eeec_motor_set_envelope(m, 0);  // the failsafe alone (the envelope: test_envelope.cpp)
    const int setting = eeec_motor_config_get(m, eeec_config_key_lookup(EEEC_BOARD_MOTOR, "command_timeout_ms"));
    // the board trips its guard before the setting, so the PWM is off by the setting on the wire
    const int timeout = eeec_motor_command_timeout_ms(m);
    REQUIRE(timeout > 0);
    CHECK(timeout < setting);
    eeec_motor_output o;
    eeec_motor_step(m, 0, &o);
    CHECK(o.armed == 0);
    CHECK(o.failsafe_reason == EEEC_FS_BOOT);
    CHECK(o.brake == 1);
    CHECK(eeec_motor_command(m, 0, EEEC_MODE_BRAKE, 0, 0, 1) == EEEC_CMD_APPLIED);
    CHECK(eeec_motor_command(m, 20, EEEC_MODE_BRAKE, 0, 0, 2) == EEEC_CMD_APPLIED);
    CHECK(eeec_motor_command(m, 40, EEEC_MODE_REARM, 0, 0, 3) == EEEC_CMD_ARMED);
    uint32_t t = 60;
    uint16_t seq = 3;
    for (; t <= 3060; t += 20) {
        eeec_motor_command(m, t, EEEC_MODE_DRIVE, 500, 0, ++seq);
        eeec_motor_step(m, t, &o);
    }
    const uint32_t last = t - 20;
    CHECK(o.armed == 1);
    CHECK(o.pwm_permille == 500);
    CHECK(o.applied_permille == 500);
    eeec_motor_step(m, last + static_cast<uint32_t>(timeout) - 1, &o);
    CHECK(o.armed == 1);
    eeec_motor_step(m, last + static_cast<uint32_t>(timeout), &o);
    CHECK(o.armed == 0);
    CHECK(o.failsafe_reason == EEEC_FS_COMMAND_TIMEOUT);
    CHECK(o.pwm_permille == 0);
    CHECK(o.brake == 1);
    CHECK(o.trips == 1);
    eeec_motor_destroy(m);
}

TEST_CASE("capi: config keys are the protocol's, per board") {
    CHECK(eeec_config_key_count(EEEC_BOARD_MOTOR) == 4);
    CHECK(eeec_config_key_count(EEEC_BOARD_THALAMUS) == 3);
    CHECK(eeec_config_key_count(7) == 0);
    CHECK(eeec_config_key_at(EEEC_BOARD_MOTOR, 4) == -1);
    const int k = eeec_config_key_lookup(EEEC_BOARD_MOTOR, "command_timeout_ms");
    REQUIRE(k >= 0);
    CHECK(strcmp(eeec_config_key_name(EEEC_BOARD_MOTOR, k), "command_timeout_ms") == 0);
    CHECK(eeec_config_key_name(EEEC_BOARD_THALAMUS, k) == 0);
    CHECK(eeec_config_key_lookup(EEEC_BOARD_MOTOR, "median_window") == -1);
    CHECK(eeec_config_key_lookup(EEEC_BOARD_THALAMUS, "median_window") >= 0);
    int32_t lo, hi, def;
    REQUIRE(eeec_config_key_spec(EEEC_BOARD_MOTOR, k, &lo, &hi, &def) == 0);
    CHECK(lo <= def);
    CHECK(def <= hi);
    eeec_motor* m = eeec_motor_create();
    CHECK(eeec_motor_config_get(m, k) == def);
    CHECK(eeec_motor_config_set(m, k, hi + 1) == EEEC_CFG_OUT_OF_RANGE);
    CHECK(eeec_motor_config_set(m, k, lo) == EEEC_CFG_OK);
    CHECK(eeec_motor_config_get(m, k) == lo);
    CHECK(eeec_motor_config_set(m, -1, 1) == EEEC_CFG_UNKNOWN_KEY);
    CHECK(strcmp(eeec_config_result_name(EEEC_CFG_OUT_OF_RANGE), "out of range") == 0);
    eeec_motor_destroy(m);
}

TEST_CASE("capi: sonar conversions and classification") {
    CHECK(eeec_sonar_echo_us_to_mm(5831, 343) == 1000u);
    CHECK(eeec_sonar_mm_to_echo_us(1000, 343) == 5831u);
    eeec_sonar_reading r;
    CHECK(eeec_sonar_classify(0, 0, 0, 0, 0, 29999, 30000, 20, 4000, 343, &r) == 0);
    CHECK(eeec_sonar_classify(0, 0, 0, 0, 0, 30000, 30000, 20, 4000, 343, &r) == 1);
    CHECK(r.status == EEEC_SONAR_NO_ECHO);
    CHECK(eeec_sonar_classify(0, 1, 500, 1, 500 + 5831, 7000, 30000, 20, 4000, 343, &r) == 1);
    CHECK(r.status == EEEC_SONAR_OK);
    CHECK(r.distance_mm == 1000);
}

TEST_CASE("capi: thalamus scheduler round robin at the configured interval") {
    eeec_thalamus* t = eeec_thalamus_create();
    REQUIRE(t != 0);
    const int win = eeec_config_key_lookup(EEEC_BOARD_THALAMUS, "median_window");
    const int ivl = eeec_config_key_lookup(EEEC_BOARD_THALAMUS, "sonar_interval_ms");
    REQUIRE(eeec_thalamus_config_set(t, win, 1) == EEEC_CFG_OK);
    REQUIRE(eeec_thalamus_config_set(t, ivl, 33) == EEEC_CFG_OK);
    uint32_t interval_us = 0, timeout_us = 0;
    eeec_thalamus_params(t, &interval_us, &timeout_us, 0, 0, 0);
    CHECK(interval_us == 33000u);
    CHECK(timeout_us <= interval_us);
    uint8_t sensor = 0xFF;
    eeec_sonar_reading r;
    CHECK(eeec_thalamus_front_echo_age_ms(t, 0) == 0xFFFFu);  // nothing heard since create
    CHECK(eeec_thalamus_poll(t, 0, 0, 0, 0, 0, &sensor, &r) == EEEC_SONAR_ACT_TRIGGER_HIGH);
    CHECK(sensor == 0);
    CHECK(eeec_thalamus_poll(t, 10, 0, 0, 0, 0, &sensor, &r) == EEEC_SONAR_ACT_TRIGGER_LOW);
    CHECK(eeec_thalamus_poll(t, 3000, 1, 500, 1, 2249, &sensor, &r) == EEEC_SONAR_ACT_READING);
    CHECK(r.sensor == 0);
    CHECK(r.status == EEEC_SONAR_OK);
    CHECK(r.distance_mm == 300);
    CHECK(eeec_thalamus_front_echo_age_ms(t, r.trigger_us + 33000u) == 33);  // the front heard it
    CHECK(eeec_thalamus_poll(t, 32999, 0, 0, 0, 0, &sensor, &r) == EEEC_SONAR_ACT_IDLE);
    CHECK(eeec_thalamus_poll(t, 33000, 0, 0, 0, 0, &sensor, &r) == EEEC_SONAR_ACT_TRIGGER_HIGH);
    CHECK(sensor == 1);
    CHECK(eeec_thalamus_config_set(t, win, 0) == EEEC_CFG_OUT_OF_RANGE);
    eeec_thalamus_destroy(t);
}

TEST_CASE("capi: wheel speed") {
    CHECK(eeec_wheel_speed_mm_s(5, 50000, 10000) == 1000);
    CHECK(eeec_wheel_speed_mm_s(5, 0, 10000) == 0);
    CHECK(eeec_capi_version() == EEEC_CAPI_VERSION);
}

TEST_CASE("capi: the thalamus's settings lock while the motor board's status says armed") {
    const int rng = eeec_config_key_lookup(EEEC_BOARD_THALAMUS, "sonar_max_range_mm");
    CHECK(eeec_thalamus_config_policy(rng, 1) == EEEC_POLICY_LOCKED);
    CHECK(eeec_thalamus_config_policy(rng, 0) == EEEC_POLICY_OK);
    eeec_thalamus* t = eeec_thalamus_create();
    REQUIRE(t != 0);
    CHECK(eeec_thalamus_vehicle_armed(t, 0) == 0);              // nothing heard: a lone thalamus
    eeec_thalamus_motor_status(t, 1, 100);
    CHECK(eeec_thalamus_vehicle_armed(t, 100) == 1);
    eeec_thalamus_motor_status(t, 0, 150);
    CHECK(eeec_thalamus_vehicle_armed(t, 150) == 0);
    CHECK(eeec_thalamus_vehicle_armed(t, 150 + EEEC_MOTOR_STATUS_SILENCE_MS) == 1);   // silent: locked
    eeec_thalamus_destroy(t);
    CHECK(EEEC_SONAR_NO_TARGET == 5);
}
