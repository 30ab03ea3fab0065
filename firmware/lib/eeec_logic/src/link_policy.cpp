#include "link_policy.h"

#include "eeec_protocol.h"
#include "eeec_time.h"

namespace eeec {

namespace P = proto;

uint8_t frame_policy(uint8_t sender, uint8_t msg_id) {
    // FearState drives the motor board's fear indicator: a command like the others
    const bool commands = msg_id == P::MotorCommand::ID || msg_id == P::ConfigSet::ID || msg_id == P::FearState::ID;
    if (commands && sender != static_cast<uint8_t>(P::BoardRole::host)) { return POLICY_NOT_HOST; }
    return POLICY_OK;
}

bool motor_safety_key(uint8_t key) {
    return key == static_cast<uint8_t>(P::ConfigKey::command_timeout_ms) ||
           key == static_cast<uint8_t>(P::ConfigKey::ramp_up_permille_per_s) ||
           key == static_cast<uint8_t>(P::ConfigKey::ramp_down_permille_per_s);
}

uint8_t motor_config_policy(uint8_t key, bool armed) {
    return armed && motor_safety_key(key) ? POLICY_LOCKED : POLICY_OK;
}

bool thalamus_safety_key(uint8_t key) {
    return key == static_cast<uint8_t>(P::ConfigKey::sonar_interval_ms) ||
           key == static_cast<uint8_t>(P::ConfigKey::sonar_max_range_mm) ||
           key == static_cast<uint8_t>(P::ConfigKey::median_window);
}

uint8_t thalamus_config_policy(uint8_t key, bool vehicle_armed) {
    return vehicle_armed && thalamus_safety_key(key) ? POLICY_LOCKED : POLICY_OK;
}

MotorLinkWatch::MotorLinkWatch() { reset(); }

void MotorLinkWatch::reset() {
    heard_ = false;
    armed_ = false;
    silent_ = false;
    last_ms_ = 0;
}

void MotorLinkWatch::heard(bool armed, uint32_t now_ms) {
    heard_ = true;
    armed_ = armed;
    silent_ = false;
    last_ms_ = now_ms;
}

bool MotorLinkWatch::vehicle_armed(uint32_t now_ms) {
    if (!heard_) { return false; }
    if (!silent_ && elapsed(now_ms, last_ms_) >= EEEC_MOTOR_STATUS_SILENCE_MS) { silent_ = true; }
    return silent_ || armed_;
}

}  // namespace eeec
