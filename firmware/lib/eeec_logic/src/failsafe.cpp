#include "failsafe.h"

#include "eeec_time.h"

namespace eeec {

Failsafe::Failsafe(uint16_t command_timeout_ms, uint8_t rearm_min_commands)
    : timeout_ms_(command_timeout_ms ? command_timeout_ms : 1),
      min_commands_(rearm_min_commands ? rearm_min_commands : 1),
      reason_(FS_BOOT),
      last_reason_(FS_BOOT),
      streak_(0),
      have_command_(false),
      last_command_ms_(0),
      tripped_ms_(0),
      trips_(0) {}

void Failsafe::boot(uint32_t now_ms, uint8_t reason) {
    if (reason == FS_NONE) { reason = FS_BOOT; }
    reason_ = reason;
    last_reason_ = reason;
    streak_ = 0;
    have_command_ = false;
    tripped_ms_ = now_ms;
}

void Failsafe::trip(uint32_t now_ms, uint8_t reason) {
    reason_ = reason;
    last_reason_ = reason;
    // commands from before the trip do not count toward re-arming
    streak_ = 0;
    have_command_ = false;
    tripped_ms_ = now_ms;
    if (trips_ != 0xFFFFu) { ++trips_; }
}

void Failsafe::on_command(uint32_t now_ms) {
    if (have_command_ && elapsed(now_ms, last_command_ms_) < timeout_ms_) {
        if (streak_ != 0xFFu) { ++streak_; }
    } else {
        streak_ = 1;  // a gap restarts the stream
    }
    have_command_ = true;
    last_command_ms_ = now_ms;
}

void Failsafe::request(uint32_t now_ms) {
    if (armed()) { trip(now_ms, FS_HOST_REQUEST); }
}

void Failsafe::fault(uint32_t now_ms, uint8_t reason) {
    if (armed()) { trip(now_ms, reason == FS_NONE ? static_cast<uint8_t>(FS_BOOT) : reason); }
}

uint8_t Failsafe::arm(uint32_t now_ms) {
    if (armed()) { return ARM_ALREADY_ARMED; }
    if (!have_command_ || streak_ < min_commands_ ||
        elapsed(now_ms, last_command_ms_) >= timeout_ms_) {
        return ARM_NO_COMMAND_STREAM;
    }
    reason_ = FS_NONE;
    return ARM_OK;
}

bool Failsafe::update(uint32_t now_ms) {
    if (!armed()) {
        // keep the streak honest while waiting for arm()
        if (have_command_ && elapsed(now_ms, last_command_ms_) >= timeout_ms_) { streak_ = 0; }
        return false;
    }
    if (!have_command_ || elapsed(now_ms, last_command_ms_) >= timeout_ms_) {
        trip(now_ms, FS_COMMAND_TIMEOUT);
        return true;
    }
    return false;
}

uint32_t Failsafe::command_age(uint32_t now_ms) const {
    return have_command_ ? elapsed(now_ms, last_command_ms_) : 0xFFFFFFFFu;
}

}  // namespace eeec
