// The motor module's decision logic: failsafe + comfort ramp -> outputs.
//
// Pure logic with no I/O: the sketch feeds it decoded MotorCommands and the
// clock, and writes MotorOutput to the PWM timer, direction and brake pins.
// The bench's motor emulation runs the very same code through the C API.
//
// Modes (the protocol's MotorMode; numbers are the wire values):
//   drive           throttle_permille is the target, reached through the
//                   comfort ramps. brake_level > 0 makes it behave as brake
//                   (driving into an applied brake only heats the motor).
//   brake           the throttle ramps down to 0 at the down rate; then the
//                   brake output engages (if brake_level > 0) and holds.
//   emergency_stop  PWM 0 and brake at once, no ramp, and the board enters
//                   failsafe(host_request): it stays braked until rearm.
//   rearm           leave failsafe if the command stream is fresh (see
//                   failsafe.h); the motor stays stopped and braked until the
//                   next drive command, and ramps up from 0.
// In failsafe: PWM 0 and brake, whatever the commands say.
#ifndef EEEC_MOTOR_LOGIC_H
#define EEEC_MOTOR_LOGIC_H

#include <stdint.h>

#include "failsafe.h"
#include "ramp.h"

namespace eeec {

enum MotorModeIn { MODE_DRIVE = 0, MODE_BRAKE = 1, MODE_EMERGENCY_STOP = 2, MODE_REARM = 3 };

// What command() did, for the sketch's event reports.
enum CommandEffect {
    CMD_APPLIED = 0,           // taken as the new command
    CMD_ARMED = 1,             // rearm accepted: failsafe cleared
    CMD_ARM_REFUSED = 2,       // rearm refused: no fresh command stream yet
    CMD_FAILSAFE_ENTERED = 3,  // emergency_stop tripped failsafe(host_request)
    CMD_INVALID = 4            // unknown mode: ignored (does not refresh the timeout)
};

struct MotorParams {
    uint16_t command_timeout_ms;
    uint8_t rearm_min_commands;
    uint16_t ramp_up_permille_per_s;
    uint16_t ramp_down_permille_per_s;
    uint16_t max_throttle_permille;  // comfort/safety cap on |throttle|
};
// The protocol's ConfigKey defaults (plus the build-time settings of
// board_config.h for what has no key): defined in board_config.cpp.
MotorParams default_motor_params();

struct MotorCommandIn {
    uint8_t mode;  // MotorModeIn
    int16_t throttle_permille;
    uint8_t brake_level;
};

struct MotorOutput {
    uint16_t pwm_permille;  // 0..1000 duty
    bool reverse;           // direction pin level (kept at standstill)
    bool brake;             // brake pin level (active high)
    uint8_t brake_level;    // level applied now: 0 released, 255 in failsafe/emergency/hold
};

class MotorLogic {
public:
    static const uint8_t FULL_BRAKE = 255;

    explicit MotorLogic(const MotorParams& p = default_motor_params());

    void configure(const MotorParams& p);
    const MotorParams& params() const { return params_; }

    // Start (or restart) in failsafe with the reset cause (FS_BOOT, FS_WATCHDOG_RESET).
    void boot(uint32_t now_ms, uint8_t reset_reason = FS_BOOT);
    // A valid MotorCommand arrived; returns a CommandEffect.
    uint8_t command(const MotorCommandIn& c, uint32_t now_ms);

    // Advances the ramp to `now_ms` and returns what the pins should show.
    MotorOutput step(uint32_t now_ms);

    const Failsafe& failsafe() const { return failsafe_; }
    const MotorOutput& output() const { return out_; }
    // Signed duty now applied (negative = reverse).
    int16_t applied() const { return out_.reverse ? -static_cast<int16_t>(out_.pwm_permille)
                                                  : static_cast<int16_t>(out_.pwm_permille); }
    int16_t target() const { return target_; }
    uint8_t mode() const { return cmd_.mode; }

private:
    void hold(uint8_t level);

    MotorParams params_;
    Failsafe failsafe_;
    RampLimiter ramp_;
    MotorCommandIn cmd_;
    MotorOutput out_;
    int16_t target_;
    uint32_t last_step_ms_;
    bool stepped_;
};

}  // namespace eeec

#endif
