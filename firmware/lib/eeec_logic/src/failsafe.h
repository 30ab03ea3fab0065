// Failsafe state machine of the motor module.
//
//   power-on ──> FAILSAFE(boot | watchdog_reset)
//   FAILSAFE ──arm() with a fresh command stream──> ARMED
//   ARMED ──no valid command for command_timeout_ms──> FAILSAFE(command_timeout)
//   ARMED ──host request (emergency_stop)──> FAILSAFE(host_request)
//   ARMED ──the board's own check (fault())──> FAILSAFE(encoder_stall)
//
// While in FAILSAFE the motor is braked; nothing but an explicit arm() leaves
// it, and arm() is accepted only when at least `rearm_min_commands` valid
// commands arrived after the trip, each within command_timeout_ms of the one
// before, the newest within command_timeout_ms of now. So a host that just
// came back must first prove its command stream is alive before the wheels
// can turn again.
#ifndef EEEC_FAILSAFE_H
#define EEEC_FAILSAFE_H

#include <stdint.h>

namespace eeec {

// Numbers are the wire values of the protocol's FailsafeReason (checked by
// static_asserts where both headers meet: the C API and the native tests).
enum FailsafeReason {
    FS_NONE = 0,             // armed
    FS_COMMAND_TIMEOUT = 1,  // no valid command within the command timeout
    FS_HOST_REQUEST = 2,     // the host asked for it (MotorCommand mode emergency_stop)
    FS_BOOT = 3,             // power-on / external / brown-out reset: never armed yet
    FS_WATCHDOG_RESET = 4,   // the hardware watchdog reset the board
    FS_ENCODER_STALL = 5     // throttle with no encoder edge for EEEC_STALL_MS (the board's own check)
};

enum ArmResult {
    ARM_OK = 0,              // armed now
    ARM_ALREADY_ARMED = 1,   // nothing changed
    ARM_NO_COMMAND_STREAM = 2  // refused: too few or stale commands since the trip
};

class Failsafe {
public:
    Failsafe(uint16_t command_timeout_ms = 250, uint8_t rearm_min_commands = 3);

    void set_command_timeout(uint16_t ms) { timeout_ms_ = ms ? ms : 1; }
    void set_rearm_min_commands(uint8_t n) { min_commands_ = n ? n : 1; }
    uint16_t command_timeout() const { return timeout_ms_; }
    uint8_t rearm_min_commands() const { return min_commands_; }

    // Start (or restart) in FAILSAFE with the reset cause.
    void boot(uint32_t now_ms, uint8_t reason = FS_BOOT);

    // A valid command was received.
    void on_command(uint32_t now_ms);
    // The host asks for failsafe (no-op when already in failsafe).
    void request(uint32_t now_ms);
    // The board's own check found a fault (e.g. FS_ENCODER_STALL); no-op when in failsafe.
    void fault(uint32_t now_ms, uint8_t reason);
    // Explicit re-arm request.
    uint8_t arm(uint32_t now_ms);
    // Checks the command timeout. Returns true when it tripped in this call.
    bool update(uint32_t now_ms);

    bool armed() const { return reason_ == FS_NONE; }
    uint8_t reason() const { return reason_; }
    // Reason of the most recent trip (kept after re-arming, for status reports).
    uint8_t last_reason() const { return last_reason_; }
    uint16_t trips() const { return trips_; }
    uint32_t tripped_at() const { return tripped_ms_; }
    uint8_t streak() const { return streak_; }
    // ms since the last valid command; 0xFFFFFFFF when none since the trip/boot.
    uint32_t command_age(uint32_t now_ms) const;

private:
    void trip(uint32_t now_ms, uint8_t reason);

    uint16_t timeout_ms_;
    uint8_t min_commands_;
    uint8_t reason_;
    uint8_t last_reason_;
    uint8_t streak_;
    bool have_command_;
    uint32_t last_command_ms_;
    uint32_t tripped_ms_;
    uint16_t trips_;
};

}  // namespace eeec

#endif
