// The motor board's own safety envelope (issue 21): host commands are requests
// that the board clips, whatever the host says.
//
// Inputs, all from the board itself or the thalamus (never from the host):
//   front()    every SonarReadings frame the thalamus sends on Serial1: the front
//              sensor's status, distance, age, the range in force, and whether this
//              frame carries a new front measurement (fresh_mask bit 0). A measurement
//              is known by its trigger time (arrival less age): a later frame that
//              repeats a measurement whose own frame was lost brings it in, as older.
//   encoder()  the running (signed) wheel-encoder count, every loop pass.
// Output: clip(request, applied, now) says, for the throttle the host asks for,
// whether to brake at once or how far |throttle| may go, and which rule decided.
//
// Rules (EnvelopeRule wire values; the most severe one in force is reported):
//   front_stale        no valid front reading for more than front_stale_ms, or a front
//                      measurement that failed (no_echo / timeout), while moving or asked
//                      to move -> brake
//   stopping_distance  front gap (dead-reckoned with odometry since the reading)
//                      <= stopping_distance_mm(worst plausible speed) -> brake
//   object_vanished    as stopping_distance, for a tracked object that vanished into
//                      no_echo / no_target / timeout from nearer than it could have left
//                      the beam in one front-ping interval and the median's lag (gap +
//                      vanish_leave_mm <= range_mm): a deaf or covered sensor, not a clear road; dead-
//                      reckoned as stationary until the front hears an echo again.
//                      Also a frozen reading: frozen_pings front measurements in a row reading ok at
//                      the same millimetre while the wheel turned are one measurement, not news
//                      (the thalamus's median repeats a value now and then, a frozen sensor or
//                      filter forever): the gap is dead-reckoned from the first of them until the
//                      value changes
//   creep              the thalamus says its front has heard no echo since it powered on
//                      (front_echo_age_ms 65535), or none for more than no_echo_creep_ms,
//                      or no SonarReadings since this board booted,
//                      or range_mm shorter than the stopping distance at the speed cap,
//                      or reverse (no sensor behind): |throttle| <= creep, cut at creep speed
//                      (and back only once the worst-case speed is under half of it)
//   speed_cap          worst plausible speed >= speed cap: throttle cut to 0
//   throttle_cap       |throttle| clipped to the hard throttle cap
// Front fresh (front_stale): a working sensor answered: ok, too_close, out_of_range, no_target
// (nothing heard: an HC-SR04 that hears nothing still answers its ~38 ms pulse, a lost echo
// too). no_echo (the line never rose) and timeout (stuck high) are a sensor that does not
// answer: from the first one until the next answer, front_stale brakes at once while moving or
// asked to move (no grace: the sensor is known to have failed). Heard (creep): ok, too_close,
// out_of_range (an echo beyond range_mm: nothing within it). no_target never proves a clear
// road: a clear road and a deaf transducer both give it.
//
// Speed: the worst plausible speed, never 0 for a silent encoder under drive. At each
// encoder edge the board measures an upper bound of the mean speed over the last
// window of edges (edge times are known to a loop pass); between edges, while driven,
// it grows at the platform's largest drive acceleration up to the speed cap; while not
// driven it decays with the time since the last edge (a live encoder would have ticked).
//
// Time is a parameter (ms, free-running u32: every comparison goes through elapsed()).
// Plain C++, no Arduino.h; the sketch and the bench (C API) run the same code.
#ifndef EEEC_ENVELOPE_H
#define EEEC_ENVELOPE_H

#include <stdint.h>

namespace eeec {

// The protocol's EnvelopeRule (wire values; checked by static_asserts in the C API).
enum EnvelopeRule {
    ENV_NONE = 0,
    ENV_FRONT_STALE = 1,
    ENV_STOPPING_DISTANCE = 2,
    ENV_OBJECT_VANISHED = 3,
    ENV_SPEED_CAP = 4,
    ENV_THROTTLE_CAP = 5,
    ENV_CREEP = 6,
    ENV_STALE_COMMAND = 7,
    ENV_COMMAND_RATE = 8
};

// What a SonarReadings frame says about the front sensor.
struct FrontReading {
    uint8_t status;        // protocol SonarStatus (front_status)
    uint16_t distance_mm;  // front_mm: meaningful only when status is ok
    uint16_t age_ms;       // front_age_ms: reading age at the frame's timestamp (65535 = none since boot)
    uint16_t range_mm;     // sonar_max_range_mm in force
    bool fresh;            // fresh_mask has the front bit: a new front measurement
    uint16_t echo_age_ms;  // front_echo_age_ms: since the front's newest heard echo, judged by the
                           // thalamus (65535 = none since it powered on): right after a motor
                           // board reset too
};

// Build-time limits (board_config.h EEEC_* constants; the untrusted host cannot change them).
struct EnvelopeLimits {
    uint16_t front_stale_ms;         // EEEC_FRONT_STALE_MS (<= 150)
    uint16_t median_lag_ms;          // EEEC_MEDIAN_LAG_MS
    uint16_t speed_cap_mm_s;         // EEEC_SPEED_CAP_MM_S
    uint16_t throttle_cap_permille;  // EEEC_THROTTLE_CAP_PERMILLE
    uint16_t creep_mm_s;             // EEEC_CREEP_MM_S
    uint16_t creep_permille;         // EEEC_CREEP_PERMILLE
    uint16_t brake_mm_s2;            // EEEC_BRAKE_DECEL_MM_S2: braking the envelope counts on
    uint16_t drive_accel_mm_s2;      // EEEC_DRIVE_ACCEL_MM_S2: the most the motor can accelerate
    uint16_t reaction_ms;            // EEEC_ENVELOPE_REACTION_MS
    uint16_t margin_mm;              // EEEC_ENVELOPE_MARGIN_MM
    uint32_t no_echo_creep_ms;       // EEEC_NO_ECHO_CREEP_MS
    uint16_t release_ms;             // EEEC_ENVELOPE_RELEASE_MS: a brake rule holds this long after it clears
    uint32_t um_per_tick;            // EEEC_WHEEL_UM_PER_TICK
    uint16_t stall_permille;         // EEEC_STALL_PERMILLE
    uint16_t stall_ms;               // EEEC_STALL_MS
    uint16_t min_drive_accel_mm_s2;  // EEEC_MIN_DRIVE_ACCEL_MM_S2: the least per full duty (silent-wheel bound)
    uint16_t motor_slowing_per_ks;   // EEEC_MOTOR_SLOWING_PER_KS: back-EMF slowing per speed (1/1000 s)
    uint16_t resist_decel_mm_s2;     // EEEC_RESIST_DECEL_MM_S2: rolling resistance and drag, the most
    uint16_t motor_lag_ms;           // EEEC_MOTOR_LAG_MS: the duty's lag in the bound
    uint8_t frozen_pings;            // EEEC_FROZEN_PINGS
    uint16_t vanish_noise_mm;        // EEEC_VANISH_NOISE_MM
};
// From board_config.h (defined in board_config.cpp).
EnvelopeLimits default_envelope_limits();

// How near the range's edge a tracked object must have been to leave the beam before the next
// front reading: what it opens at up to the speed cap over front_stale_ms plus the median's lag.
inline uint32_t vanish_leave_mm(const EnvelopeLimits& l) {
    return static_cast<uint32_t>(l.speed_cap_mm_s) * (static_cast<uint32_t>(l.front_stale_ms) + l.median_lag_ms) / 1000u;
}

// The most a tracked object's gap can have grown by the next front report, given its opening
// speed (signed mm/s, the gap's change between its last two echoes; < 0: it closes in): over the
// window W = front_stale_ms + the median's lag, opening x W, plus what it gains if it speeds up at
// the platform's largest drive acceleration (a W^2 / 2), plus the front's noise; never more than
// vanish_leave_mm (a leader pulling away at the speed cap). Negative when even that closes in: an
// object that vanishes from gap + this <= range_mm cannot have left the beam by its range.
inline int32_t vanish_opening_mm(const EnvelopeLimits& l, int32_t opening_mm_s) {
    const int32_t w = static_cast<int32_t>(l.front_stale_ms) + static_cast<int32_t>(l.median_lag_ms);
    const int32_t v = opening_mm_s > static_cast<int32_t>(l.speed_cap_mm_s) ? static_cast<int32_t>(l.speed_cap_mm_s)
                      : (opening_mm_s < -65535 ? -65535 : opening_mm_s);
    const int32_t gain = static_cast<int32_t>(l.drive_accel_mm_s2) * w / 1000 * w / 2000;
    const int32_t grown = v * w / 1000 + gain + static_cast<int32_t>(l.vanish_noise_mm);
    const int32_t cap = static_cast<int32_t>(vanish_leave_mm(l));
    return grown < cap ? grown : cap;
}

struct EnvelopeVerdict {
    uint8_t rule;            // EnvelopeRule that decided (ENV_NONE: the request passes)
    bool brake;              // brake at once (PWM 0, full brake), whatever the ramp
    uint16_t limit_permille; // otherwise |throttle| may not exceed this (1000: no limit)
};

class Envelope {
public:
    static const uint16_t NONE = 0xFFFFu;   // gap / age "unknown or none"

    explicit Envelope(const EnvelopeLimits& l = default_envelope_limits());

    void set_limits(const EnvelopeLimits& l) { lim_ = l; }
    const EnvelopeLimits& limits() const { return lim_; }

    // Power-on: nothing heard, no front reading, speed from the next edges.
    void boot(uint32_t now_ms);
    // A SonarReadings frame from the thalamus, received at now_ms.
    void front(const FrontReading& r, uint32_t now_ms);
    // The running signed encoder count (every loop pass).
    void encoder(int32_t ticks, uint32_t now_ms);

    // The verdict for a request (signed permille the host asks for, 0 for brake/stop)
    // given the duty applied now. Updates the rule reported by rule().
    EnvelopeVerdict clip(int16_t request, int16_t applied, uint32_t now_ms);
    // Forget a brake rule's release hold (the board is braked on its own: nothing to hold).
    void reset_hold() { held_rule_ = ENV_NONE; }
    // Throttle above stall_permille for stall_ms (summed) with no encoder edge, or a wheel driven
    // at 0.5 m/s or more (a lower bound at its last edge) whose next edge is overdue: it cannot
    // slow faster than the brake does (3 ticks at that speed), or a wheel driven (any duty, one
    // direction, since its last edge) whose lower bound of motion has covered 3 ticks: from the
    // speed bound at the edge, the weakest drive the duty gives (lagged) less the strongest
    // slowing (back-EMF, rolling, drag). Undriven, the wheel may stop: no bound. Call every step.
    bool stalled(int16_t applied, uint32_t now_ms);

    // Reaction + braking distance + margin at a speed (mm, mm/s).
    uint32_t stopping_distance_mm(uint32_t speed_mm_s) const;
    // The worst plausible speed now (mm/s, >= 0; the speed cap when unknown).
    uint32_t speed_mm_s(uint32_t now_ms) const;
    // The front gap the envelope works with now (dead-reckoned), NONE if unknown/nothing in range.
    uint16_t gap_mm(uint32_t now_ms) const;
    // Age of the newest valid front reading (saturating), NONE if none since boot.
    uint16_t front_age_ms(uint32_t now_ms) const;
    // The rule of the last clip().
    uint8_t rule() const { return rule_; }
    // Whether any encoder edge arrived since boot, and when the last one did.
    bool ticked() const { return edges_ > 0; }

private:
    enum Track { TRACK_NONE = 0, TRACK_OBJECT = 1, TRACK_VANISHED = 2 };
    static const uint8_t RING = 16;        // encoder edge events kept for the speed window

    uint32_t travelled_mm() const;         // since the tracked reading, rounded up a tick
    bool deaf(uint32_t now_ms) const;      // no echo heard since the thalamus booted, or too long ago
    uint32_t measured_mm_s(uint32_t now_ms) const;
    // The most a wheel driven in one direction slows at a speed (mm/s^2): back-EMF, rolling, drag.
    uint32_t driven_slowing_mm_s2(uint32_t mm_s) const;
    // Steps the lower bound of the driven wheel's motion by dt ms; true once it covered SILENT_TICKS.
    bool bound_moved(uint16_t duty, uint32_t dt);
    uint8_t brake_rule(int16_t request, int16_t applied, uint32_t now_ms);

    EnvelopeLimits lim_;
    // front sensor
    bool have_answer_;       // a reading from a working front sensor since boot
    uint32_t answer_ms_;     // newest of them (ok, too_close, out_of_range, no_target)
    bool failed_;            // the newest front measurement is no_echo / timeout: the sensor failed
    bool have_trigger_;      // a front measurement taken since boot
    uint32_t trigger_ms_;    // its trigger time on our clock (frame arrival less its age)
    uint8_t taken_status_;   // its status and distance (a duplicated fresh frame is no news)
    uint16_t taken_mm_;
    uint16_t echo_age_ms_;   // front_echo_age_ms of the newest frame (NONE: none heard, or no frame)
    uint32_t echo_rx_ms_;    // when that frame arrived
    bool have_range_;
    uint16_t range_mm_;
    uint8_t track_;          // Track
    uint16_t track_gap_mm_;  // gap of the tracked object at its reading
    int32_t track_ticks_;    // encoder count at that reading
    bool have_opening_;      // the object's opening speed is known: its last two front measurements were ok
    int32_t opening_mm_s_;   // the gap's change between them (mm/s, signed; < 0: closing in)
    bool last_ok_;           // the newest front measurement read ok (echo_ms_, echo_mm_ are its time and gap)
    uint32_t echo_ms_;
    uint16_t echo_mm_;
    uint8_t same_count_;     // front measurements in a row reading ok at same_mm_ (0: the last was not ok)
    uint16_t same_mm_;
    uint16_t same_gap_mm_;   // the gap and encoder count at the first of them
    int32_t same_ticks_;
    // encoder
    bool have_ticks_;
    int32_t ticks_;
    uint32_t edges_;         // edge events since boot (saturating)
    uint32_t edge_ms_[RING];
    int32_t edge_ticks_[RING];
    uint8_t edge_head_;
    uint32_t last_edge_ms_;  // boot time until the first edge
    uint32_t meas_mm_s_;     // upper bound of the speed at the last edge
    uint32_t growth_um_s_;   // worst-case speed gain since the last edge while driven (um/s)
    uint16_t peak_applied_;  // largest |duty| since the last edge
    bool driven_;            // the duty was not 0 at the last clip()
    uint32_t drive_end_ms_;  // when it last went to 0
    // stall
    bool above_;             // stalled() was called before (above_ms_ is its time)
    uint32_t above_ms_;
    uint32_t stall_sum_ms_;  // time above stall_permille since the last edge
    uint32_t low_mm_s_;      // lower bound of the speed at the last edge
    bool driven_since_edge_; // the duty was not 0 (nor reversed) at any stalled() call since the last edge
    int8_t drive_sign_;      // the sign of the duty at the last stalled() call
    int8_t drive_dir_;       // the sign of the last duty that was not 0
    uint32_t bound_duty_;    // the lagged |duty| of the motion bound (1/1000 permille)
    uint32_t bound_um_s_;    // the lower bound of the wheel's speed now (um/s)
    uint32_t bound_um_;      // the lower bound of its travel since the last edge (um)
    // verdicts
    bool stepped_;
    uint32_t last_clip_ms_;
    uint8_t rule_;
    uint8_t held_rule_;      // brake rule held through release_ms
    uint32_t held_ms_;       // when it last applied
    bool creep_cut_;         // creep: the drive is cut (creep speed reached) until under half of it
};

}  // namespace eeec

#endif
