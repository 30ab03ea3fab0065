#include "doctest_include.h"
#include "eeec_protocol.h"
#include "link_policy.h"

using namespace eeec;
namespace P = eeec::proto;

namespace {
uint8_t role(P::BoardRole r) { return static_cast<uint8_t>(r); }
uint8_t key(P::ConfigKey k) { return static_cast<uint8_t>(k); }
}  // namespace

TEST_CASE("only the host commands a board or changes its settings") {
    const uint8_t commands[] = {P::MotorCommand::ID, P::ConfigSet::ID, P::FearState::ID};
    for (uint8_t id : commands) {
        CHECK(frame_policy(role(P::BoardRole::host), id) == POLICY_OK);
        CHECK(frame_policy(role(P::BoardRole::thalamus), id) == POLICY_NOT_HOST);
        CHECK(frame_policy(role(P::BoardRole::motor), id) == POLICY_NOT_HOST);
        CHECK(frame_policy(role(P::BoardRole::unknown), id) == POLICY_NOT_HOST);
        for (int s = 4; s < 256; ++s) { CHECK(frame_policy(static_cast<uint8_t>(s), id) == POLICY_NOT_HOST); }
    }
    // reads are answered for anyone
    CHECK(frame_policy(role(P::BoardRole::thalamus), P::Request::ID) == POLICY_OK);
    CHECK(frame_policy(role(P::BoardRole::unknown), P::ConfigGet::ID) == POLICY_OK);
}

TEST_CASE("the motor board's safety keys are locked while armed, the others are not") {
    const uint8_t safety[] = {key(P::ConfigKey::command_timeout_ms), key(P::ConfigKey::ramp_up_permille_per_s),
                              key(P::ConfigKey::ramp_down_permille_per_s)};
    for (uint8_t k : safety) {
        CHECK(motor_safety_key(k));
        CHECK(motor_config_policy(k, true) == POLICY_LOCKED);
        CHECK(motor_config_policy(k, false) == POLICY_OK);   // in failsafe: the host configures
    }
    CHECK_FALSE(motor_safety_key(key(P::ConfigKey::status_interval_ms)));
    CHECK(motor_config_policy(key(P::ConfigKey::status_interval_ms), true) == POLICY_OK);
}

TEST_CASE("the thalamus's sonar keys are locked while the vehicle is armed") {
    const uint8_t sonar[] = {key(P::ConfigKey::sonar_interval_ms), key(P::ConfigKey::sonar_max_range_mm),
                             key(P::ConfigKey::median_window)};
    for (uint8_t k : sonar) {
        CHECK(thalamus_safety_key(k));
        CHECK(thalamus_config_policy(k, true) == POLICY_LOCKED);
        CHECK(thalamus_config_policy(k, false) == POLICY_OK);
    }
    // a key the thalamus does not have is not locked (the store answers unknown_key)
    CHECK_FALSE(thalamus_safety_key(key(P::ConfigKey::command_timeout_ms)));
    CHECK(thalamus_config_policy(key(P::ConfigKey::command_timeout_ms), true) == POLICY_OK);
    CHECK(thalamus_config_policy(0, true) == POLICY_OK);
}

TEST_CASE("motor link watch: never heard since boot is a lone thalamus, unlocked") {
    MotorLinkWatch w;
    CHECK_FALSE(w.ever_heard());
    for (uint32_t t = 0; t < 100000u; t += 997u) { CHECK_FALSE(w.vehicle_armed(t)); }
}

TEST_CASE("motor link watch: a fresh MotorStatus says whether the vehicle is armed") {
    MotorLinkWatch w;
    w.heard(true, 1000);
    CHECK(w.ever_heard());
    CHECK(w.vehicle_armed(1000));
    CHECK(w.vehicle_armed(1000 + EEEC_MOTOR_STATUS_SILENCE_MS - 1));
    w.heard(false, 1050);   // the motor board went to failsafe: settings may change
    CHECK_FALSE(w.vehicle_armed(1050));
    CHECK_FALSE(w.vehicle_armed(1050 + EEEC_MOTOR_STATUS_SILENCE_MS - 1));
    w.heard(true, 1100);
    CHECK(w.vehicle_armed(1100));
}

TEST_CASE("motor link watch: a link silent for the bound is unknown, hence locked, until the next status") {
    MotorLinkWatch w;
    w.heard(false, 5000);
    CHECK_FALSE(w.vehicle_armed(5000 + EEEC_MOTOR_STATUS_SILENCE_MS - 1));
    CHECK(w.vehicle_armed(5000 + EEEC_MOTOR_STATUS_SILENCE_MS));    // a cut wire: locked
    // the silence latches: a clock that wraps all the way round does not make it fresh again
    CHECK(w.vehicle_armed(5000u + 0x80000000u));
    CHECK(w.vehicle_armed(5000u + 10u));   // 2^32 ms later, "10 ms" after the last status
    w.heard(false, 7000);
    CHECK_FALSE(w.vehicle_armed(7000));
    w.reset();
    CHECK_FALSE(w.ever_heard());
    CHECK_FALSE(w.vehicle_armed(7000 + 10 * EEEC_MOTOR_STATUS_SILENCE_MS));
}

TEST_CASE("motor link watch: across the millis() wrap") {
    MotorLinkWatch w;
    const uint32_t t0 = 0xFFFFFF00u;
    w.heard(false, t0);
    CHECK_FALSE(w.vehicle_armed(t0 + EEEC_MOTOR_STATUS_SILENCE_MS - 1));   // past the wrap: still fresh
    CHECK(w.vehicle_armed(t0 + EEEC_MOTOR_STATUS_SILENCE_MS));             // then silent: locked
}
