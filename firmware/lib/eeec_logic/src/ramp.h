// Throttle ramp limiter: the passenger comfort limits of the motor module.
//
// Throttle is signed permille (-1000 = full reverse, +1000 = full forward).
// The output moves toward the target at most `up` permille/s while its
// magnitude grows and at most `down` permille/s while it shrinks; a change of
// direction first ramps down to 0, then up. emergency_stop() zeroes the
// output at once (the one exception to the comfort limits).
// Internally the value is kept in micro-units (permille * 1000) so that fast
// loops with 1 ms steps do not round the motion away.
#ifndef EEEC_RAMP_H
#define EEEC_RAMP_H

#include <stdint.h>

namespace eeec {

class RampLimiter {
public:
    static const int16_t LIMIT = 1000;
    // Steps longer than this are treated as this long (a stalled loop must not
    // turn into a jump; it also bounds the arithmetic).
    static const uint32_t MAX_STEP_MS = 1000;

    RampLimiter(uint16_t up_permille_per_s = 500, uint16_t down_permille_per_s = 1000);

    void set_rates(uint16_t up_permille_per_s, uint16_t down_permille_per_s);
    uint16_t up_rate() const { return up_; }
    uint16_t down_rate() const { return down_; }

    // Advances the output `dt_ms` toward `target` (clamped to +-LIMIT) and returns it.
    int16_t step(int16_t target, uint32_t dt_ms);
    // Output 0 at once.
    void emergency_stop() { value_ = 0; }
    // Forces the output (e.g. 0 after a failsafe) without ramping.
    void reset(int16_t value = 0);

    int16_t output() const;

private:
    uint16_t up_;
    uint16_t down_;
    int32_t value_;  // permille * 1000
};

}  // namespace eeec

#endif
