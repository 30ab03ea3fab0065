// The motor board's fear indicator (paper step 6a: the agent expresses its
// fear level to its neighbours): a PWM LED or brake-light lamp whose
// brightness follows the host's FearState.
//
//   shown                    when                                   duty (permille)
//   level                    a FearState within EEEC_FEAR_STALE_MS  fear_level_duty(level):
//                                                                   0, 100, 300, 600, 1000
//   stale                    none for longer, or none since boot    EEEC_FEAR_STALE_DUTY (100) for
//                                                                   the first half of every
//                                                                   EEEC_FEAR_BLINK_MS (1000), else 0
//   failsafe                 the board is in failsafe (braked)      1000, steady (a brake light)
//
// Failsafe comes first, then staleness. The level is kept through both: the
// board echoes it in MotorStatus.fear_level, with MotorStatus.fear_display
// saying which of the three the indicator shows. Plain C++ (no Arduino.h):
// the sketch writes the duty to the timer, the native tests and the bench's
// motor emulation (C API) run the same code.
#ifndef EEEC_FEAR_DISPLAY_H
#define EEEC_FEAR_DISPLAY_H

#include <stdint.h>

#ifndef EEEC_FEAR_STALE_MS
#define EEEC_FEAR_STALE_MS 1000  // the host sends FearState every 200 ms: five missed
#endif
#ifndef EEEC_FEAR_STALE_DUTY
#define EEEC_FEAR_STALE_DUTY 100  // permille while the stale blink is on (level 1's brightness)
#endif
#ifndef EEEC_FEAR_BLINK_MS
#define EEEC_FEAR_BLINK_MS 1000  // stale blink period (on for the first half)
#endif

namespace eeec {

// Wire values of the protocol's FearDisplay (checked where both headers meet).
enum FearShow {
    FEAR_SHOW_LEVEL = 0,
    FEAR_SHOW_STALE = 1,
    FEAR_SHOW_FAILSAFE = 2
};

static const uint8_t FEAR_LEVEL_MAX = 4;          // Very High
static const uint16_t FEAR_INTENSITY_MAX = 1000;  // permille

// Brightness of a level in permille (off at Very Low, full at Very High; roughly
// even steps for the eye); levels above 4 read as 4.
uint16_t fear_level_duty(uint8_t level);

struct FearDisplayOut {
    uint16_t duty_permille;  // 0..1000 on the indicator pin
    uint8_t show;            // FearShow
    uint8_t level;           // last level obeyed (0 if none since boot)
};

class FearDisplay {
public:
    explicit FearDisplay(uint32_t stale_ms = EEEC_FEAR_STALE_MS);

    // Start (or restart) with nothing received: stale.
    void boot(uint32_t now_ms);
    // A FearState (from the host: the link policy has been applied). Out-of-range
    // values are refused (false) and change nothing.
    bool state(uint8_t level, uint16_t intensity_permille, uint32_t now_ms);
    // What the pin shows at now_ms (`failsafe`: the board is braked on its own).
    FearDisplayOut show(uint32_t now_ms, bool failsafe) const;

    bool fresh(uint32_t now_ms) const;
    uint8_t level() const { return level_; }
    uint16_t intensity() const { return intensity_; }
    uint32_t stale_ms() const { return stale_ms_; }

private:
    uint32_t stale_ms_;
    uint32_t last_ms_;
    uint8_t level_;
    uint16_t intensity_;
    bool received_;
};

}  // namespace eeec

#endif
