// Wheel speed from encoder ticks.
//
// The sketch counts the rising edges of encoder channel A in an interrupt
// (attachInterrupt RISING). With a quadrature encoder, channel B's level at
// that moment gives the direction (quadrature_step); with a single-channel
// encoder the direction is taken from the commanded direction. A "tick" is
// one rising edge, one slot of the disk, so um_per_tick = wheel circumference
// / slots (EEEC_WHEEL_UM_PER_TICK: pi * 65 mm / 20).
#ifndef EEEC_WHEEL_SPEED_H
#define EEEC_WHEEL_SPEED_H

#include <stdint.h>

namespace eeec {

// Direction of one channel-A edge: +1 forward, -1 backward (A != B forward).
inline int8_t quadrature_step(bool a, bool b) { return a != b ? 1 : -1; }

class WheelSpeed {
public:
    explicit WheelSpeed(uint32_t um_per_tick = 10000) : um_per_tick_(um_per_tick), started_(false),
        last_ticks_(0), last_us_(0), speed_mm_s_(0) {}

    void set_um_per_tick(uint32_t um) { um_per_tick_ = um; }
    uint32_t um_per_tick() const { return um_per_tick_; }

    // Call at a steady rate with the running (signed) tick count; returns mm/s
    // averaged since the previous call. The first call only sets the origin.
    int32_t update(int32_t ticks, uint32_t now_us);
    int32_t speed_mm_s() const { return speed_mm_s_; }
    // Travel in mm for a tick count.
    int32_t distance_mm(int32_t ticks) const;

private:
    uint32_t um_per_tick_;
    bool started_;
    int32_t last_ticks_;
    uint32_t last_us_;
    int32_t speed_mm_s_;
};

}  // namespace eeec

#endif
