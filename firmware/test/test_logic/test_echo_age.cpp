// SonarReadings.front_echo_age_ms (echo_age.h): what the consumers judge "heard since
// power-on, and not too long ago" from.
#include <initializer_list>

#include "doctest_include.h"
#include "echo_age.h"

using namespace eeec;

TEST_CASE("echo age: 65535 until an echo is heard; no_target, no_echo, timeout are not one") {
    EchoAge a;
    CHECK(a.age_ms(1000) == EchoAge::NONE);
    a.reading(SONAR_NO_TARGET, 0);
    a.reading(SONAR_NO_ECHO, 0);
    a.reading(SONAR_TIMEOUT, 0);
    CHECK(a.age_ms(1000) == EchoAge::NONE);
    for (uint8_t heard : {SONAR_OK, SONAR_TOO_CLOSE, SONAR_OUT_OF_RANGE}) {
        EchoAge b;
        b.reading(heard, 5000);
        CHECK(b.age_ms(5000) == 0);
        CHECK(b.age_ms(5000 + 2999) == 2);
        b.reading(SONAR_NO_TARGET, 9000000);  // nothing heard later: the age keeps growing
        CHECK(b.age_ms(9000000) == 8995);
    }
}

TEST_CASE("echo age: saturates at 65534 and stays there across the micros() wrap until an echo") {
    const uint32_t t0 = 0xFFFF0000u;
    EchoAge a;
    a.reading(SONAR_OK, t0);
    CHECK(a.age_ms(t0 + 65533999u) == 65533);
    CHECK(a.age_ms(t0 + 65534000u) == EchoAge::MAX);
    // one u32 wrap later the raw difference is small again: the latch keeps it old
    CHECK(a.age_ms(t0 + 1000u) == EchoAge::MAX);
    a.reading(SONAR_OUT_OF_RANGE, t0 + 2000u);
    CHECK(a.age_ms(t0 + 2000u) == 0);
}
