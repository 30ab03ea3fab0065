// Configuration schemas of the two boards and their conversion into the
// logic modules' parameter structs.
//
// The keys, ranges and defaults come from the protocol definition
// (protocol/messages.toml -> eeec_protocol.h, ConfigKey): one source of
// truth for the firmware, the host and the bench. This file only says which
// board owns which key. Settings the protocol has no key for yet are
// build-time constants here (override with -D in the build flags).
#ifndef EEEC_BOARD_CONFIG_H
#define EEEC_BOARD_CONFIG_H

#include <stdint.h>

#include "config_store.h"
#include "motor_logic.h"
#include "sonar.h"

// ---- build-time settings without a ConfigKey (yet) ----
#ifndef EEEC_SONAR_MIN_RANGE_MM
#define EEEC_SONAR_MIN_RANGE_MM 20  // HC-SR04 blind zone
#endif
#ifndef EEEC_SOUND_SPEED_MPS
#define EEEC_SOUND_SPEED_MPS 343  // dry air at 20 degC
#endif
#ifndef EEEC_SONAR_ENABLED_MASK
#define EEEC_SONAR_ENABLED_MASK 0x07  // bit0 front, bit1 left, bit2 right
#endif
#ifndef EEEC_REARM_MIN_COMMANDS
#define EEEC_REARM_MIN_COMMANDS 3  // fresh MotorCommands (the rearm included) needed to re-arm
#endif
#ifndef EEEC_MAX_THROTTLE_PERMILLE
#define EEEC_MAX_THROTTLE_PERMILLE 1000
#endif
#ifndef EEEC_ENCODER_MODE
#define EEEC_ENCODER_MODE 1  // 0 none, 1 single channel, 2 quadrature
#endif
#ifndef EEEC_WHEEL_UM_PER_TICK
#define EEEC_WHEEL_UM_PER_TICK 10210  // 65 mm wheel, 20-slot disk: pi * 65 mm / 20
#endif
#ifndef EEEC_HEARTBEAT_MS
#define EEEC_HEARTBEAT_MS 1000
#endif

// Margin of a ping over its farthest echo's round trip: the HC-SR04 sends its burst
// (~0.45 ms) before the echo line rises. The echo timeout is the round trip of
// sonar_max_range_mm plus this margin, and sonar_interval_ms must leave that much room.
#ifndef EEEC_SONAR_ECHO_MARGIN_US
#define EEEC_SONAR_ECHO_MARGIN_US 1000
#endif
// The HC-SR04's echo pulse when it heard nothing (datasheet: ~38 ms). The echo timeout must
// end before it, or that pulse would end inside the timeout and read as an echo: a range whose
// timeout does not is refused (sonar_max_range_mm <= 6.3 m; the protocol's range stops at 5 m).
#ifndef EEEC_SONAR_NO_TARGET_PULSE_US
#define EEEC_SONAR_NO_TARGET_PULSE_US 38000
#endif

namespace eeec {

// The protocol's ConfigStatus for a ConfigResult (CFG_*).
uint8_t config_status(uint8_t result);

// The shortest ping interval (us) in which an echo from `max_mm` ends before the next ping:
// its round trip plus EEEC_SONAR_ECHO_MARGIN_US. Also the echo timeout of that range.
uint32_t sonar_interval_needed_us(uint32_t max_mm);

enum EncoderMode { ENC_NONE = 0, ENC_SINGLE = 1, ENC_QUADRATURE = 2 };

// thalamus: sonar_interval_ms, sonar_max_range_mm, median_window
extern const ConfigSchema THALAMUS_SCHEMA;
SonarParams thalamus_sonar_params(const ConfigStore& c);
uint8_t thalamus_median_window(const ConfigStore& c);

// motor: ramp_up_permille_per_s, ramp_down_permille_per_s, command_timeout_ms, status_interval_ms
extern const ConfigSchema MOTOR_SCHEMA;
MotorParams motor_params(const ConfigStore& c);
uint16_t motor_status_interval_ms(const ConfigStore& c);

}  // namespace eeec

#endif
