// The age of the newest echo a sonar heard: SonarReadings.front_echo_age_ms (issue 21).
//
// Heard = a raw reading (before the median) with status ok, too_close or out_of_range:
// proof that the transducer hears. no_target is not: a clear road and a deaf or covered
// transducer both give it. The consumers (the daemon, the motor board's envelope) judge
// "an echo since power-on, and not too long ago" from this age, so a consumer that starts
// or restarts after the thalamus knows what the thalamus heard before it.
//
// age_ms(): 65535 = nothing heard since power-on; else ms, saturating at 65534 and latched
// there until the next echo. Call it at least once per 71 min (the u32 micros() wrap): the
// sketch calls it for every frame, one every ping. Plain C++, time is a parameter.
#ifndef EEEC_ECHO_AGE_H
#define EEEC_ECHO_AGE_H

#include <stdint.h>

#include "eeec_time.h"
#include "sonar.h"

namespace eeec {

class EchoAge {
public:
    static const uint16_t NONE = 0xFFFFu;  // nothing heard since power-on
    static const uint16_t MAX = 0xFFFEu;   // saturated

    EchoAge() : heard_(false), saturated_(false), heard_us_(0) {}

    // A raw reading of the sensor (before any filter).
    void reading(uint8_t status, uint32_t trigger_us) {
        if (status == SONAR_OK || status == SONAR_TOO_CLOSE || status == SONAR_OUT_OF_RANGE) {
            heard_ = true;
            saturated_ = false;
            heard_us_ = trigger_us;
        }
    }

    // The age at now_us (a frame's timestamp_us, never before the newest reading).
    uint16_t age_ms(uint32_t now_us) {
        if (!heard_) { return NONE; }
        if (saturated_) { return MAX; }
        const uint32_t ms = elapsed(now_us, heard_us_) / 1000u;
        if (ms >= MAX) {
            saturated_ = true;  // latched: a later wrap of micros() must not make it young again
            return MAX;
        }
        return static_cast<uint16_t>(ms);
    }

private:
    bool heard_;
    bool saturated_;
    uint32_t heard_us_;
};

}  // namespace eeec

#endif
