// Sonar round-robin scheduler and echo classification (HC-SR04 style).
//
// One sensor pings at a time, `interval_us` apart (default 33 ms, enough for
// the previous burst to die out so a neighbour's echo is not taken for ours).
// The scheduler never blocks: poll() tells the glue to raise a trigger line,
// drop it >= 10 us later, and finally hands back a reading once the echo pulse
// has ended or the per-sensor timeout has passed. The echo edges are captured
// by the glue in an interrupt (EchoCapture) and passed in.
//
// A missing echo is reported with its own status, never as distance 0, and a
// near object is never reported as a clear road: an echo shorter than the
// blind zone is SONAR_TOO_CLOSE (the host reads it as a gap of 0), and an echo
// edge that the interrupt stamped after the caller read `now_us` counts as
// just begun, not as a pulse that wrapped around the clock.
//
// "Nothing heard" is kept apart from "an echo beyond range": the echo timeout
// lies past the round trip of max_mm (board_config: round trip + 1 ms) and
// before the end of the HC-SR04's ~38 ms nothing-heard pulse. A pulse that
// ends before the timeout but beyond max_mm is an echo heard (OUT_OF_RANGE);
// one still high at the timeout is NO_TARGET, which a deaf or covered
// transducer gives too. Edges at or after the timeout (a late poll) count as
// not seen by then, so a late poll cannot turn NO_TARGET into OUT_OF_RANGE.
#ifndef EEEC_SONAR_H
#define EEEC_SONAR_H

#include <stdint.h>

namespace eeec {

enum SonarStatus {
    SONAR_OK = 0,            // pulse measured, distance in [min_mm, max_mm]
    SONAR_NO_ECHO = 1,       // echo line never rose within the timeout (sensor absent/dead)
    SONAR_OUT_OF_RANGE = 2,  // an echo heard: the pulse ended before the timeout, beyond max_mm
    SONAR_TIMEOUT = 3,       // echo rose late (within max_mm of the timeout) and was still high then
    SONAR_TOO_CLOSE = 4,     // pulse shorter than min_mm: an object inside the blind zone
    SONAR_NO_TARGET = 5      // nothing heard: the line was still high at the timeout, past max_mm's
                             // round trip (an HC-SR04's ~38 ms pulse); never a clear road
};
const uint8_t SONAR_STATUS_COUNT = 6;

// Round-trip echo time -> one-way distance, rounded to the nearest mm.
// sound_speed_mps: speed of sound in m/s (343 at 20 degC).
uint32_t echo_us_to_mm(uint32_t echo_us, uint16_t sound_speed_mps);
// Inverse: the echo pulse width a target at `mm` produces.
uint32_t mm_to_echo_us(uint32_t mm, uint16_t sound_speed_mps);

struct SonarParams {
    uint32_t interval_us;      // between consecutive pings (any sensor)
    uint32_t echo_timeout_us;  // from the trigger to the end of the echo
    uint16_t min_mm;
    uint16_t max_mm;
    uint16_t sound_speed_mps;
    uint8_t enabled_mask;      // bit i = sensor i takes part in the round robin
    // derived by finish_sonar_params() (configure() calls it), so the poll path
    // compares pulse widths and never divides
    uint32_t max_pulse_us;     // echo width of a target at max_mm
};
// Fills the derived fields of `p` from the others.
void finish_sonar_params(SonarParams* p);
// 33 ms, 30 ms, 20..5000 mm (the protocol's default sonar_max_range_mm), 343 m/s, all on
SonarParams default_sonar_params();

// Echo edges of the sensor in flight, as captured by the echo interrupt.
struct EchoCapture {
    bool rose;
    bool fell;
    uint32_t rise_us;
    uint32_t fall_us;
};

struct SonarReading {
    uint8_t sensor;
    uint8_t status;        // SonarStatus
    uint16_t distance_mm;  // meaningful only when status == SONAR_OK (else 0)
    uint32_t echo_us;      // measured pulse width (0 when none was measured; at the timeout when
                           // still high then)
    uint32_t trigger_us;   // board time the ping was triggered
};

// Classifies a (possibly still open) echo at time `now_us`. Returns true and
// fills `out` (sensor and trigger_us left to the caller) when the ping is
// finished; false while it is still in progress.
bool classify_echo(const SonarParams& p, uint32_t trigger_us, const EchoCapture& cap,
                   uint32_t now_us, SonarReading* out);

class SonarScheduler {
public:
    static const uint8_t MAX_SENSORS = 4;
    static const uint32_t TRIGGER_PULSE_US = 10;
    static const uint8_t NONE = 0xFF;

    enum ActionKind {
        IDLE = 0,       // nothing to do
        TRIGGER_HIGH,   // clear sensor's EchoCapture, then raise its trigger line
        TRIGGER_LOW,    // drop the trigger line
        READING         // a reading was written to *out
    };
    struct Action {
        uint8_t kind;    // ActionKind
        uint8_t sensor;
    };

    explicit SonarScheduler(uint8_t sensor_count = 3);

    // New parameters take effect from the next ping (a ping in flight finishes
    // with the parameters it started with).
    void configure(const SonarParams& p);
    const SonarParams& params() const { return params_; }
    uint8_t sensor_count() const { return count_; }

    // Sensor whose echo is awaited (or whose trigger is high); NONE if idle.
    uint8_t active() const { return phase_ == PHASE_IDLE ? NONE : active_; }

    // Call as often as possible. `cap` is the capture of active() (ignored when idle).
    Action poll(uint32_t now_us, const EchoCapture& cap, SonarReading* out);

    // How long from `now_us` poll() has nothing to do unless an echo edge comes (the glue's
    // echo interrupt wakes it for those): 0 = poll now (a trigger is high, a ping or a timeout
    // is due); NOTHING_DUE = no sensor enabled, nothing until configure(). The glue may sleep
    // while this lies beyond its next wake-up.
    static const uint32_t NOTHING_DUE = 0xFFFFFFFFu;
    uint32_t idle_for_us(uint32_t now_us) const;

    // Readings per status since boot (diagnostics).
    uint16_t status_count(uint8_t status) const {
        return status < SONAR_STATUS_COUNT ? counts_[status] : 0;
    }
    uint32_t pings() const { return pings_; }

private:
    enum Phase { PHASE_IDLE, PHASE_TRIGGER, PHASE_WAIT };
    uint8_t next_enabled(uint8_t after) const;

    SonarParams params_;
    SonarParams flight_;  // parameters of the ping in flight
    uint8_t count_;
    uint8_t phase_;
    uint8_t active_;
    bool started_;
    uint32_t last_trigger_us_;
    uint32_t pings_;
    uint16_t counts_[SONAR_STATUS_COUNT];
};

}  // namespace eeec

#endif
