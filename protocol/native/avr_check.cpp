// Compiled with avr-g++ -mmcu=atmega2560 by `make -C protocol avr-check`: the
// generated header must build for the firmware with the same warnings as natively.
#define EEEC_LOCAL_ROLE 1
#include "eeec_protocol.h"

using namespace eeec::proto;

static FrameDecoder decoder;
static uint8_t tx[MAX_ENCODED];

extern "C" uint8_t eeec_avr_check(uint8_t b, uint8_t seq) {
    SonarReadings s = SonarReadings();
    s.front_status = SonarStatus::ok;
    s.fresh_mask = SonarMask::front;
    size_t n = encode_sonar_readings(s, seq, tx, sizeof tx);
    if (decoder.feed(b)) {
        MotorCommand c;
        if (decoder.get(c)) return static_cast<uint8_t>(c.brake_level + n);
    }
    return static_cast<uint8_t>(n);
}
