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

// ---- the motor board's safety envelope (envelope.h) ----
// Build-time on purpose: the untrusted host cannot loosen them (no ConfigKey).
// Platform: the 1-3 m/s prototype of sim_bench/vehicle.py (5 kg, 20 N stall force,
// tyre limit 0.8 g = 7.85 m/s^2 on a dry floor, brake lag 30 ms, dead time 5 ms).
#ifndef EEEC_FRONT_STALE_MS
// the front is pinged every 3 sonar intervals (99 ms at the default 33 ms): one lost
// front reading brakes; 150 leaves the next ping 51 ms of jitter (issue 21: <= 150)
#define EEEC_FRONT_STALE_MS 150
#endif
#ifndef EEEC_MEDIAN_LAG_MS
// the thalamus's median of 3 reports the middle of its last three readings: one front revisit
// (99 ms) behind the newest. A leader seen at the range's edge by the raw reading is that much
// nearer in the filtered one, so the vanish test allows for it (bench: leaders opening at
// 1.5 m/s were last reported 0.15 m short of where they left the beam)
#define EEEC_MEDIAN_LAG_MS 100
#endif
#ifndef EEEC_VANISH_NOISE_MM
// the front's noise on one reading (bench: 5 mm + 0.2 % of the range, sigma; 3 sigma at 5 m) in the
// vanish test of a tracked object whose opening speed is known: it may be that much farther
#define EEEC_VANISH_NOISE_MM 50
#endif
#ifndef EEEC_SPEED_CAP_MM_S
// a limit, not a set point: 10 % above the 3 m/s the host drives at (paper: 1-3 m/s), because the
// board's speed is an upper bound (edges timed at 1 ms passes, plus what full throttle can add
// since the last edge: +0.15 m/s at 3 m/s). At 3000 the cap cut normal driving at a true
// 2.85 m/s, and a leader at 3 m/s was lost (bench leader_calm)
#define EEEC_SPEED_CAP_MM_S 3300
#endif
#ifndef EEEC_THROTTLE_CAP_PERMILLE
// 80 % holds 3 m/s, 90 % 3.4 m/s: room to reach the speed cap, not the 3.8 m/s of 100 %
#define EEEC_THROTTLE_CAP_PERMILLE 900
#endif
#ifndef EEEC_CREEP_MM_S
// creep: an impact at 0.3 m/s is a bump for a 5 kg car; its stopping distance is ~0.22 m
#define EEEC_CREEP_MM_S 300
#endif
#ifndef EEEC_CREEP_PERMILLE
#define EEEC_CREEP_PERMILLE 150  // steady 0.45 m/s: clear of the 3.7 % dead band; cut at EEEC_CREEP_MM_S
#endif
#ifndef EEEC_BRAKE_DECEL_MM_S2
// the braking the envelope counts on: 75 % of the dry tyre limit (7.85 m/s^2) for a worn
// brake or a dusty floor; a wet floor (0.5 g = 4.9 m/s^2) needs a build with less
#define EEEC_BRAKE_DECEL_MM_S2 6000
#endif
#ifndef EEEC_DRIVE_ACCEL_MM_S2
// the most the motor can accelerate the car: 20 N / 5 kg = 4 m/s^2 at full duty from
// standstill, +25 %; a silent encoder's worst plausible speed grows at this x duty
#define EEEC_DRIVE_ACCEL_MM_S2 5000
#endif
#ifndef EEEC_ENVELOPE_REACTION_MS
// from the echo to the brake: echo flight + frame on the 115200 Bd link (<= 35 ms), the
// median filter's one reading of lag (99 ms), loop, dead time and brake lag (<= 40 ms):
// 174 ms, rounded up. At 3 m/s: 0.6 m + 0.75 m braking + margin = 1.5 m.
#define EEEC_ENVELOPE_REACTION_MS 200
#endif
#ifndef EEEC_ENVELOPE_MARGIN_MM
#define EEEC_ENVELOPE_MARGIN_MM 150  // sonar noise, beam geometry, encoder rounding
#endif
#ifndef EEEC_NO_ECHO_CREEP_MS
// The arming check a pilot makes before take-off: the thalamus's front_echo_age_ms says
// when its front last heard an echo (65535: never since it powered on -> creep until it
// does). A front that has heard nothing for this long limits to creep. 10 s, not less: an
// open road (nothing within the 5 m range) gives no echo, and the shipped scenarios have
// open stretches of up to 7.3 s; at 1 s the car would crawl on every open road.
// The price, said plainly: a front sonar that goes deaf while nothing is in range is
// undetectable for up to this long (30 m at the 3 m/s cap); an object entering the range
// meanwhile is not seen. With three HC-SR04s nothing closes that; a second front sensor of
// another kind would (a ToF lidar or an IR distance sensor that always sees the floor, or
// a downward-angled sonar whose floor echo is a proof of life). An object that vanishes
// while tracked is kept (object_vanished), so only a sensor deaf on an empty road is blind.
#define EEEC_NO_ECHO_CREEP_MS 10000
#endif
#ifndef EEEC_COMMAND_AGE_GUARD_MS
// The failsafe trips this much before command_timeout_ms by the board's own clock, so the
// PWM is off by the timeout as the wire measures it (from the last byte of the last command):
// the sketch stamps a command when a loop pass decodes it (up to a pass after its last byte),
// millis() moves in 1.024 ms steps, and the trip is seen at the next pass. Without it the
// motor ELF in simavr drove on until 253-254 ms after the last command at a 250 ms timeout.
#define EEEC_COMMAND_AGE_GUARD_MS 4
#endif
#ifndef EEEC_FROZEN_PINGS
// A front reading that stays the same to the millimetre over this many measurements in a row is
// not trusted (a frozen sensor or filter): the gap is dead-reckoned from the first of them, as
// for a vanished object (stationary: the worst case), until the value changes. Real echoes carry
// millimetres of noise, but the thalamus's median of 3 repeats its middle value: on the bench's
// noise model (5 mm + 0.2 %, 1 mm steps) 37 % of its outputs repeat the one before at a constant
// gap, and runs of 11-12 come up in 200,000 pings (a leader at our speed); on an approaching
// object (10 mm per ping) runs of up to 6. Dead-reckoning costs nothing while the gap is larger
// than the stopping distance plus what the run travels, so a short run is cheap: see
// docs/daemon-safety.md, "A frozen front reading", for the measured choice. The daemon's
// safety.frozen_pings is the same number (a test checks it).
#define EEEC_FROZEN_PINGS 4
#endif
#ifndef EEEC_ENVELOPE_RELEASE_MS
#define EEEC_ENVELOPE_RELEASE_MS 100  // a brake rule holds this long after it clears (no chatter)
#endif
#ifndef EEEC_ENVELOPE_REPORT_MS
#define EEEC_ENVELOPE_REPORT_MS 200  // a clip stays reported this long (bounds Event(envelope_clip))
#endif
#ifndef EEEC_STALL_PERMILLE
// from standstill a step to 200 permille gives the first tick after 240 ms on the platform
// (150: 283 ms, too close to EEEC_STALL_MS); below it a silent encoder is handled as the
// worst plausible speed instead
#define EEEC_STALL_PERMILLE 200
#endif
#ifndef EEEC_STALL_MS
#define EEEC_STALL_MS 300
#endif
// The weakest the platform can be while driven (brake released), for the silent-wheel bound: a
// lower bound of the wheel's motion since its last edge; when it has covered 3 ticks with no
// edge the encoder is silent (sim_bench/vehicle.py: 20 N stall force, 4 m/s no-load speed, 5 kg,
// c_rr 0.015, drag 0.0192 N/(m/s)^2, motor lag 50 ms + 5 ms dead time)
#ifndef EEEC_MIN_DRIVE_ACCEL_MM_S2
// the least the motor accelerates the car per full duty at standstill: 20 N / 5 kg = 4 m/s^2, -25 %
#define EEEC_MIN_DRIVE_ACCEL_MM_S2 3000
#endif
#ifndef EEEC_MOTOR_SLOWING_PER_KS
// the motor's back-EMF: its force falls by 20 N per 4 m/s, 1 m/s^2 per m/s on 5 kg, +25 %
// (per 1000 s: 1250 = 1.25 /s)
#define EEEC_MOTOR_SLOWING_PER_KS 1250
#endif
#ifndef EEEC_RESIST_DECEL_MM_S2
// rolling resistance (0.147 m/s^2) and drag at the speed cap (0.042 m/s^2), +5 %
#define EEEC_RESIST_DECEL_MM_S2 200
#endif
#ifndef EEEC_MOTOR_LAG_MS
// the duty's first-order lag in the bound: the motor's 50 ms and its 5 ms dead time, doubled
#define EEEC_MOTOR_LAG_MS 100
#endif
#ifndef EEEC_MIN_COMMAND_INTERVAL_MS
// a DRIVE this soon after the last obeyed command is refused (brake, emergency_stop and
// rearm never are). The daemon sends one DRIVE per SonarReadings frame, and a frame comes
// when its echo ends: a short echo right after a ping that ran to the echo timeout arrives
// 33 - 30.2 ms = ~3 ms after the one before (5 ms seen in the neighbours scenario). 2 ms
// passes that and bounds a host to 500 commands/s.
#define EEEC_MIN_COMMAND_INTERVAL_MS 2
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
