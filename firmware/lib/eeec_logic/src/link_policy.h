// Who may tell a board what to do, and which settings may change when.
//
// The serial line is shared by whatever is plugged in: the host daemon, a
// terminal, the other board cross-wired by mistake. Every valid frame says
// who sent it (header `sender`). A board obeys commands and settings only
// from the host (MotorCommand, FearState, ConfigSet); a motor board that is
// armed keeps its safety settings (the command timeout and the ramp limits)
// as they were when it armed, so nothing can stretch the failsafe while the
// wheels may turn. Reads (Request,
// ConfigGet) are harmless and answered for anyone. Refusals are counted and
// reported by the board (LinkCounters.refused, Event frame_refused), and a
// refused ConfigSet is answered with its status.
//
// The thalamus's settings (its sonar keys) are locked while the vehicle is
// armed: a range, interval or filter changed under way would change what the
// motor board's envelope brakes on. The thalamus learns whether the vehicle is
// armed from the MotorStatus frames the motor board sends on the inter-board
// link (MotorLinkWatch); a link that falls silent is unknown, hence locked.
#ifndef EEEC_LINK_POLICY_H
#define EEEC_LINK_POLICY_H

#include <stdint.h>

namespace eeec {

enum PolicyResult {
    POLICY_OK = 0,
    POLICY_NOT_HOST = 1,   // a command or setting from a sender that is not the host
    POLICY_LOCKED = 2      // a safety setting while the motor board is armed
};

// Whether a valid frame (`sender`, `msg_id` from its header) may act on a board.
uint8_t frame_policy(uint8_t sender, uint8_t msg_id);

// Whether a motor board setting may change now (`armed`: out of failsafe).
uint8_t motor_config_policy(uint8_t key, bool armed);

// A safety key of the motor board (locked while armed).
bool motor_safety_key(uint8_t key);

// Whether a thalamus setting may change now (`vehicle_armed`: MotorLinkWatch::vehicle_armed()).
uint8_t thalamus_config_policy(uint8_t key, bool vehicle_armed);

// A key of the thalamus locked while the vehicle is armed (all its sonar keys).
bool thalamus_safety_key(uint8_t key);

#ifndef EEEC_MOTOR_STATUS_SILENCE_MS
#define EEEC_MOTOR_STATUS_SILENCE_MS 500  // the motor board reports every status_interval_ms (<= 1000)
#endif

// What the thalamus knows of the motor board's state, from the MotorStatus frames it
// receives on the inter-board link (Serial1). vehicle_armed():
//   no MotorStatus since boot                       -> false (a lone thalamus: nothing can drive,
//                                                      the motor board needs this board's frames)
//   the newest is younger than EEEC_MOTOR_STATUS_SILENCE_MS -> what it says (failsafe_state armed)
//   none for EEEC_MOTOR_STATUS_SILENCE_MS or longer -> true (a cut wire: unknown, so locked),
//                                                      until the next MotorStatus
// Times are millis(); wrap-safe. The silence latches, so a link silent for longer than the
// clock's wrap (49.7 days) stays locked: call vehicle_armed() every loop pass.
class MotorLinkWatch {
public:
    MotorLinkWatch();
    // Restart as at power-on (nothing heard).
    void reset();
    // A MotorStatus from the motor board arrived: `armed` = its failsafe_state is armed.
    void heard(bool armed, uint32_t now_ms);
    bool vehicle_armed(uint32_t now_ms);
    bool ever_heard() const { return heard_; }

private:
    bool heard_;
    bool armed_;
    bool silent_;
    uint32_t last_ms_;
};

}  // namespace eeec

#endif
