/* C ABI of the eeec firmware logic, for host programs (ctypes, C harnesses).
 *
 * Built as firmware/build/native/libeeec_fw_logic.so by `make -C firmware
 * native-lib`. It wraps the very C++ classes the Arduino sketches run, so an
 * emulated board behaves like the real one (same failsafe, same ramps, same
 * sonar round robin, classification and median filter, same config
 * validation) without a hand-kept copy of the logic.
 *
 * Conventions
 *   - Times are plain uint32 clocks supplied by the caller (ms for the motor,
 *     us for the sonar), free-running; wrap-around is handled.
 *   - Throttle is signed permille: -1000 full reverse .. +1000 full forward.
 *   - Handles come from *_create() and must be released with *_destroy().
 *     The library keeps no global state; handles are independent but not
 *     thread-safe (use each from one thread).
 *   - All enum values below are the protocol's wire values
 *     (protocol/messages.toml); the library's build checks them against the
 *     generated header, so they cannot drift.
 *   - Config keys are the protocol's ConfigKey numbers (sparse). A board has
 *     eeec_config_key_count(board) keys; eeec_config_key_at(board, i) lists them.
 *
 * Motor board, typical use (Python ctypes):
 *   m = lib.eeec_motor_create()                  # failsafe(boot) at t = 0
 *   for t in (0, 20, 40):                        # a fresh command stream ...
 *       lib.eeec_motor_command(m, t, EEEC_MODE_BRAKE, 0, 0)
 *   lib.eeec_motor_command(m, 60, EEEC_MODE_REARM, 0, 0)   # ... then rearm
 *   lib.eeec_motor_command(m, 80, EEEC_MODE_DRIVE, 400, 0) # every <= timeout
 *   lib.eeec_motor_step(m, 81, byref(out))       # every loop tick: the pins
 *   lib.eeec_motor_destroy(m)
 */
#ifndef EEEC_LOGIC_CAPI_H
#define EEEC_LOGIC_CAPI_H

#include <stdint.h>

#if defined(__GNUC__)
#define EEEC_API __attribute__((visibility("default")))
#else
#define EEEC_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* Bumped whenever a signature, struct or meaning below changes.
 * 2: protocol MotorMode commands, sparse protocol config keys, wire enum values.
 * 3: SONAR_TOO_CLOSE, the link policy (sender, locked keys), wire config status.
 * 4: the motor board's fear indicator (eeec_motor_fear_*, EEEC_FEAR_SHOW_*).
 * 5: EEEC_SONAR_NO_TARGET; the thalamus's settings lock (eeec_thalamus_config_policy,
 *    eeec_thalamus_motor_status, eeec_thalamus_vehicle_armed).
 * 6: the safety envelope (eeec_motor_front/encoder/set_envelope, EEEC_ENV_*), command seq,
 *    refused commands, EEEC_FS_ENCODER_STALL, envelope fields in the output.
 * 7: SonarReadings.front_echo_age_ms: eeec_motor_front takes it, eeec_thalamus_front_echo_age_ms
 *    gives it.
 * 8: eeec_motor_command_timeout_ms (the failsafe's own bound: the setting less
 *    EEEC_COMMAND_AGE_GUARD_MS). */
#define EEEC_CAPI_VERSION 8
EEEC_API int eeec_capi_version(void);

/* ---- enums (wire values) ---- */
/* FailsafeReason */
#define EEEC_FS_NONE 0            /* armed */
#define EEEC_FS_COMMAND_TIMEOUT 1 /* no valid command within command_timeout_ms */
#define EEEC_FS_HOST_REQUEST 2    /* MotorCommand mode emergency_stop */
#define EEEC_FS_BOOT 3            /* the board starts in failsafe and waits for rearm */
#define EEEC_FS_WATCHDOG_RESET 4  /* the board restarted after a watchdog reset */
#define EEEC_FS_ENCODER_STALL 5   /* throttle above EEEC_STALL_PERMILLE for EEEC_STALL_MS, no encoder edge */
/* MotorMode */
#define EEEC_MODE_DRIVE 0          /* throttle through the ramps; brake_level > 0 acts as brake */
#define EEEC_MODE_BRAKE 1          /* ramp to 0, then brake (if brake_level > 0) */
#define EEEC_MODE_EMERGENCY_STOP 2 /* PWM 0 + brake at once, failsafe(host_request) */
#define EEEC_MODE_REARM 3          /* leave failsafe if the command stream is fresh; stays stopped */
/* what eeec_motor_command() did */
#define EEEC_CMD_APPLIED 0
#define EEEC_CMD_ARMED 1            /* rearm accepted */
#define EEEC_CMD_ARM_REFUSED 2      /* rearm refused: too few/stale commands since the trip */
#define EEEC_CMD_FAILSAFE_ENTERED 3 /* emergency_stop while armed */
#define EEEC_CMD_INVALID 4          /* unknown mode: ignored */
#define EEEC_CMD_REFUSED_STALE 5    /* seq not newer than the last obeyed: ignored */
#define EEEC_CMD_REFUSED_RATE 6     /* closer than EEEC_MIN_COMMAND_INTERVAL_MS to the last obeyed: ignored */
/* EnvelopeRule: which safety-envelope rule clips the host now (envelope.h) */
#define EEEC_ENV_NONE 0
#define EEEC_ENV_FRONT_STALE 1
#define EEEC_ENV_STOPPING_DISTANCE 2
#define EEEC_ENV_OBJECT_VANISHED 3
#define EEEC_ENV_SPEED_CAP 4
#define EEEC_ENV_THROTTLE_CAP 5
#define EEEC_ENV_CREEP 6
#define EEEC_ENV_STALE_COMMAND 7
#define EEEC_ENV_COMMAND_RATE 8
/* SonarStatus */
#define EEEC_SONAR_OK 0
#define EEEC_SONAR_NO_ECHO 1
#define EEEC_SONAR_OUT_OF_RANGE 2
#define EEEC_SONAR_TIMEOUT 3
#define EEEC_SONAR_TOO_CLOSE 4    /* an echo shorter than the blind zone: a near object */
#define EEEC_SONAR_NO_TARGET 5    /* nothing heard: still high at the echo timeout (never a clear road) */
/* config result; the board maps it to the protocol's ConfigStatus with
 * eeec_config_status() */
#define EEEC_CFG_OK 0
#define EEEC_CFG_UNKNOWN_KEY 1
#define EEEC_CFG_OUT_OF_RANGE 2
#define EEEC_CFG_NOT_ALLOWED 3
#define EEEC_CFG_CONFLICT 4
#define EEEC_CFG_NOT_PERMITTED 5  /* link policy: the sender is not the host */
#define EEEC_CFG_LOCKED 6         /* link policy: a safety key while armed */
/* link policy results */
#define EEEC_POLICY_OK 0
#define EEEC_POLICY_NOT_HOST 1
#define EEEC_POLICY_LOCKED 2
/* FearDisplay: what the motor board's fear indicator shows (fear_display.h) */
#define EEEC_FEAR_SHOW_LEVEL 0    /* a fresh FearState: brightness by level */
#define EEEC_FEAR_SHOW_STALE 1    /* none for EEEC_FEAR_STALE_MS, or none since boot: dim blink */
#define EEEC_FEAR_SHOW_FAILSAFE 2 /* the board is in failsafe: steady full */
/* boards, for the config functions */
#define EEEC_BOARD_THALAMUS 0
#define EEEC_BOARD_MOTOR 1

/* ---- configuration schema (both boards) ---- */
/* Number of keys `board` has (0 for an unknown board). */
EEEC_API int eeec_config_key_count(int board);
/* Key number (protocol ConfigKey) of the index-th key of `board`, -1 if out of range. */
EEEC_API int eeec_config_key_at(int board, int index);
/* Protocol name of a key ("command_timeout_ms"...), NULL when `board` has no such key. */
EEEC_API const char* eeec_config_key_name(int board, int key);
/* Key number for a name, -1 when `board` has no such key. */
EEEC_API int eeec_config_key_lookup(int board, const char* name);
/* Range and default of a key; returns 0, or -1 when `board` has no such key. */
EEEC_API int eeec_config_key_spec(int board, int key, int32_t* min, int32_t* max, int32_t* def);
/* Human-readable name of an EEEC_CFG_* result. Static storage. */
EEEC_API const char* eeec_config_result_name(int result);
/* The protocol ConfigStatus a board answers for an EEEC_CFG_* result. */
EEEC_API int eeec_config_status(int result);

/* ---- link policy (who may command a board; link_policy.h) ---- */
/* EEEC_POLICY_*: may a valid frame from `sender` with `msg_id` act on a board? */
EEEC_API int eeec_frame_policy(int sender, int msg_id);
/* EEEC_POLICY_*: may the motor board's `key` change now (`armed` != 0: out of failsafe)? */
EEEC_API int eeec_motor_config_policy(int key, int armed);
/* EEEC_POLICY_*: may the thalamus's `key` change now (`vehicle_armed` != 0: see
 * eeec_thalamus_vehicle_armed)? */
EEEC_API int eeec_thalamus_config_policy(int key, int vehicle_armed);

/* ---- motor board: failsafe + comfort ramp ---- */
typedef struct eeec_motor eeec_motor;

typedef struct eeec_motor_output {
    int16_t applied_permille; /* signed duty applied now (negative = reverse) */
    uint16_t pwm_permille;    /* 0..1000 duty on the PWM pin */
    uint8_t reverse;          /* direction pin level (kept at standstill) */
    uint8_t brake;            /* brake pin level (active high) */
    uint8_t brake_level;      /* 0 released, the commanded level, 255 in failsafe/emergency/hold */
    uint8_t armed;            /* 1 = armed, 0 = in failsafe */
    uint8_t failsafe_reason;  /* EEEC_FS_*; EEEC_FS_NONE when armed */
    uint8_t last_reason;      /* reason of the most recent trip (kept after re-arm) */
    uint8_t mode;             /* EEEC_MODE_* of the command in force */
    int16_t target_permille;  /* ramp target after caps (0 when braking/stopped) */
    uint16_t trips;           /* failsafe trips since boot (boot itself not counted) */
    uint32_t command_age_ms;  /* ms since the last valid command, 0xFFFFFFFF if none since the trip */
    uint8_t envelope_rule;    /* EEEC_ENV_*: MotorStatus.envelope_rule */
    uint16_t envelope_gap_mm; /* MotorStatus.envelope_gap_mm (65535: unknown or nothing in range) */
    uint16_t front_age_ms;    /* MotorStatus.front_age_ms (65535: no valid front reading since boot) */
    uint16_t last_command_seq;/* MotorStatus.last_command_seq: newest seq obeyed */
    uint32_t envelope_speed_mm_s; /* the worst plausible speed the envelope works with */
} eeec_motor_output;

/* Default configuration, in failsafe(boot) at time 0. NULL when out of memory. */
EEEC_API eeec_motor* eeec_motor_create(void);
EEEC_API void eeec_motor_destroy(eeec_motor* m);
/* Restart in failsafe with a reset cause (EEEC_FS_BOOT or EEEC_FS_WATCHDOG_RESET). */
EEEC_API void eeec_motor_boot(eeec_motor* m, uint32_t now_ms, uint8_t reason);
/* Set a motor config key: EEEC_CFG_* (on EEEC_CFG_OK it applies at once). */
EEEC_API int eeec_motor_config_set(eeec_motor* m, int key, int32_t value);
/* Value of a motor config key (0 for an unknown key). */
EEEC_API int32_t eeec_motor_config_get(const eeec_motor* m, int key);
/* The command age at which the failsafe trips: command_timeout_ms less EEEC_COMMAND_AGE_GUARD_MS. */
EEEC_API uint16_t eeec_motor_command_timeout_ms(const eeec_motor* m);
/* A valid MotorCommand arrived (mode EEEC_MODE_*, brake_level 0..255, its command_seq): EEEC_CMD_*. */
EEEC_API int eeec_motor_command(eeec_motor* m, uint32_t now_ms, int mode, int16_t throttle_permille,
                       int brake_level, uint16_t seq);
/* A SonarReadings frame from the thalamus (status EEEC_SONAR_*, its front_mm, front_age_ms,
 * range_mm, front_echo_age_ms; fresh != 0 when fresh_mask has the front bit). */
EEEC_API void eeec_motor_front(eeec_motor* m, uint32_t now_ms, int status, uint16_t distance_mm,
                       uint16_t age_ms, uint16_t range_mm, int fresh, uint16_t echo_age_ms);
/* The running signed wheel-encoder count (every loop pass, before eeec_motor_step). */
EEEC_API void eeec_motor_encoder(eeec_motor* m, uint32_t now_ms, int32_t ticks);
/* The newest command seq obeyed (MotorStatus.last_command_seq), now (no step needed). */
EEEC_API uint16_t eeec_motor_last_command_seq(const eeec_motor* m);
/* Bench only: 0 = the host alone (no envelope, no stall check), 1 = the board's envelope (default). */
EEEC_API void eeec_motor_set_envelope(eeec_motor* m, int on);
/* Advance to now_ms (checks the command timeout and the envelope, moves the ramp) and fill *out. */
EEEC_API void eeec_motor_step(eeec_motor* m, uint32_t now_ms, eeec_motor_output* out);
/* The envelope's stopping distance (reaction + braking + margin, mm) at a speed, build limits. */
EEEC_API uint32_t eeec_envelope_stopping_distance_mm(uint32_t speed_mm_s);

/* ---- motor board: fear indicator (fear_display.h; part of the motor handle) ---- */
typedef struct eeec_fear_output {
    uint16_t duty_permille; /* 0..1000 on the indicator pin */
    uint8_t show;           /* EEEC_FEAR_SHOW_* */
    uint8_t level;          /* last level obeyed (0 if none since boot), MotorStatus.fear_level */
} eeec_fear_output;

/* A FearState (from the host) arrived: 1 obeyed, 0 refused (level > 4 or intensity > 1000).
 * eeec_motor_boot() forgets it (stale again). */
EEEC_API int eeec_motor_fear_state(eeec_motor* m, uint32_t now_ms, int level, int intensity_permille);
/* What the indicator shows at now_ms, given the failsafe state of the last eeec_motor_step(). */
EEEC_API void eeec_motor_fear_show(const eeec_motor* m, uint32_t now_ms, eeec_fear_output* out);
/* Brightness of a fear level in permille (the map of fear_display.h). */
EEEC_API int eeec_fear_level_duty(int level);

/* ---- wheel speed ---- */
/* mm/s for `ticks` counted over `dt_us` with `um_per_tick` (0 when dt_us is 0).
 * A tick is one period of encoder channel A (one rising edge). */
EEEC_API int32_t eeec_wheel_speed_mm_s(int32_t ticks, uint32_t dt_us, uint32_t um_per_tick);

/* ---- sonar ---- */
/* Round-trip echo pulse width -> one-way distance in mm (rounded). */
EEEC_API uint32_t eeec_sonar_echo_us_to_mm(uint32_t echo_us, uint16_t sound_speed_mps);
/* Distance -> echo pulse width in us (rounded). */
EEEC_API uint32_t eeec_sonar_mm_to_echo_us(uint32_t mm, uint16_t sound_speed_mps);

typedef struct eeec_sonar_reading {
    uint8_t sensor;       /* 0 front, 1 left, 2 right */
    uint8_t status;       /* EEEC_SONAR_* */
    uint16_t distance_mm; /* valid only when status == EEEC_SONAR_OK, else 0 */
    uint32_t echo_us;     /* measured (or so far) pulse width, 0 when none */
    uint32_t trigger_us;  /* when the ping was triggered */
} eeec_sonar_reading;

/* Classify a finished or ongoing echo. rose/fell: 0/1 with their edge times.
 * Returns 1 and fills *out (sensor = 0) when the ping is over, 0 while waiting. */
EEEC_API int eeec_sonar_classify(uint32_t trigger_us, int rose, uint32_t rise_us, int fell,
                        uint32_t fall_us, uint32_t now_us, uint32_t echo_timeout_us,
                        uint16_t min_mm, uint16_t max_mm, uint16_t sound_speed_mps,
                        eeec_sonar_reading* out);

/* Thalamus round robin + median filters, as the sonar board runs them. */
typedef struct eeec_thalamus eeec_thalamus;
/* poll() action kinds */
#define EEEC_SONAR_ACT_IDLE 0
#define EEEC_SONAR_ACT_TRIGGER_HIGH 1 /* clear the sensor's echo capture, raise its trigger */
#define EEEC_SONAR_ACT_TRIGGER_LOW 2
#define EEEC_SONAR_ACT_READING 3      /* *out holds a (median-filtered) reading */

EEEC_API eeec_thalamus* eeec_thalamus_create(void);  /* 3 sensors, default config */
EEEC_API void eeec_thalamus_destroy(eeec_thalamus* t);
EEEC_API int eeec_thalamus_config_set(eeec_thalamus* t, int key, int32_t value); /* EEEC_CFG_* */
EEEC_API int32_t eeec_thalamus_config_get(const eeec_thalamus* t, int key);
/* Effective sonar parameters (after the config): ping interval, echo timeout, range. */
EEEC_API void eeec_thalamus_params(const eeec_thalamus* t, uint32_t* interval_us, uint32_t* echo_timeout_us,
                          uint16_t* min_mm, uint16_t* max_mm, uint16_t* sound_speed_mps);
/* A MotorStatus from the motor board arrived on the inter-board link at now_ms
 * (`armed` != 0: its failsafe_state is armed). The thalamus's MotorLinkWatch. */
EEEC_API void eeec_thalamus_motor_status(eeec_thalamus* t, int armed, uint32_t now_ms);
/* 1 when the thalamus must take the vehicle as armed at now_ms (its settings locked): the
 * newest MotorStatus, younger than EEEC_MOTOR_STATUS_SILENCE_MS, says armed, or one was heard
 * since boot and none for that long; 0 when none since boot or the fresh one says failsafe. */
EEEC_API int eeec_thalamus_vehicle_armed(eeec_thalamus* t, uint32_t now_ms);
/* One scheduler step at now_us given the echo capture of the sensor in flight.
 * Returns EEEC_SONAR_ACT_*; *sensor gets the sensor concerned. */
EEEC_API int eeec_thalamus_poll(eeec_thalamus* t, uint32_t now_us, int rose, uint32_t rise_us, int fell,
                       uint32_t fall_us, uint8_t* sensor, eeec_sonar_reading* out);
/* SonarReadings.front_echo_age_ms at now_us (a frame's timestamp_us): from the front's newest
 * raw reading that heard an echo (ok, too_close, out_of_range); 65535 = none since create. */
EEEC_API uint16_t eeec_thalamus_front_echo_age_ms(eeec_thalamus* t, uint32_t now_us);

#ifdef __cplusplus
}
#endif

#endif
