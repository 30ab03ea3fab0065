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

}  // namespace eeec

#endif
