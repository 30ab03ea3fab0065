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
