#include "doctest_include.h"
#include "ramp.h"

using eeec::RampLimiter;

TEST_CASE("ramp up is limited to the up rate") {
    RampLimiter r(500, 1000);  // 0 -> 1000 takes 2 s
    CHECK(r.step(1000, 100) == 50);
    CHECK(r.step(1000, 900) == 500);
    CHECK(r.step(1000, 1000) == 1000);
    CHECK(r.step(1000, 1000) == 1000);
}

TEST_CASE("ramp down is limited to the down rate") {
    RampLimiter r(500, 1000);
    r.reset(800);
    CHECK(r.step(0, 100) == 700);
    CHECK(r.step(0, 700) == 0);
    CHECK(r.step(0, 100) == 0);
}

TEST_CASE("1 ms steps do not round the motion away") {
    RampLimiter r(500, 1000);  // 0.5 permille per ms
    int16_t v = 0;
    for (int i = 0; i < 1000; ++i) { v = r.step(1000, 1); }
    CHECK(v == 500);
}

TEST_CASE("reaching the target exactly, no overshoot") {
    RampLimiter r(500, 1000);
    for (int i = 0; i < 3000; ++i) { r.step(333, 1); }
    CHECK(r.output() == 333);
    for (int i = 0; i < 3000; ++i) { r.step(-333, 7); }
    CHECK(r.output() == -333);
}

TEST_CASE("reversing ramps down through zero, then up") {
    RampLimiter r(500, 1000);
    r.reset(200);
    CHECK(r.step(-1000, 100) == 100);
    CHECK(r.step(-1000, 150) == 0);  // the leftover budget is not used to go backwards
    CHECK(r.step(-1000, 100) == -50);
}

TEST_CASE("emergency stop zeroes at once") {
    RampLimiter r(500, 1000);
    r.reset(900);
    r.emergency_stop();
    CHECK(r.output() == 0);
}

TEST_CASE("targets are clamped to +-1000 and long steps to 1 s") {
    RampLimiter r(20000, 20000);
    CHECK(r.step(5000, 1) == 20);
    CHECK(r.step(5000, 100000) == 1000);
    RampLimiter s(100, 100);
    CHECK(s.step(1000, 0xFFFFFFFFu) == 100);  // a stalled loop is not a jump
}

TEST_CASE("configured rates take effect") {
    RampLimiter r(500, 1000);
    r.set_rates(100, 200);
    CHECK(r.up_rate() == 100);
    CHECK(r.step(1000, 1000) == 100);
    CHECK(r.step(0, 250) == 50);
}

TEST_CASE("after an emergency stop the ramp starts again from exactly 0, either way") {
    // 499 permille/s for 1 ms is 0.499 permille: rounds to 0 from 0, to 1 from anything above 0
    RampLimiter r(499, 1000);
    r.reset(800);
    r.emergency_stop();
    CHECK(r.output() == 0);
    CHECK(r.step(1000, 1) == 0);
    RampLimiter back(500, 1000);
    back.reset(800);
    back.emergency_stop();
    CHECK(back.step(-1000, 1) == -1);   // reverse at once: nothing forward left to shrink first
}
