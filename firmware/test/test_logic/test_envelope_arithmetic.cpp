// The envelope's speed and gap bounds to the millimetre (per second), for any limits the board
// may be built with: written to kill mutants of envelope.cpp that survived the native suite
// because the build's limits hid them (docs/safety-mutation.md). Each bound is stated the way
// the envelope rounds it; a constant 0.1 % off or a reset value 1 off changes the result.
#include <initializer_list>

#include "doctest_include.h"
#include "envelope.h"
#include "sonar.h"

using namespace eeec;

namespace {

// round numbers, so that every product below is exact and every test can state its value
EnvelopeLimits limits(uint32_t um_per_tick = 10000, uint16_t accel = 3000) {
    EnvelopeLimits l = default_envelope_limits();
    l.um_per_tick = um_per_tick;
    l.drive_accel_mm_s2 = accel;
    l.speed_cap_mm_s = 5000;
    l.throttle_cap_permille = 1000;
    return l;
}

FrontReading echo(uint16_t mm, bool fresh, uint16_t age_ms) {
    FrontReading r = {SONAR_OK, mm, age_ms, 5000, fresh, 0};
    return r;
}

}  // namespace

TEST_CASE("standstill is less than one tick in a quarter second (mm/s rounded down), for any wheel") {
    // moving (so a missing front answer brakes even with no request) above um_per_tick * 4 / 1000
    for (uint32_t um : {1000u, 999u, 10210u}) {
        const EnvelopeLimits l = limits(um);
        const uint32_t still_max = um * 4u / 1000u;
        bool saw_still = false, saw_moving = false;
        for (uint32_t t = 1; t <= 3000; ++t) {
            Envelope e(l);
            e.boot(0);
            const uint32_t v = e.speed_mm_s(t);   // the bound decays as um_per_tick / t
            const bool stale = e.clip(0, 0, t).rule == ENV_FRONT_STALE;
            CHECK_MESSAGE(stale == (v > still_max), "um_per_tick ", um, " t ", t, " v ", v);
            saw_still = saw_still || v == still_max;
            saw_moving = saw_moving || v == still_max + 1;
        }
        CHECK(saw_still);    // the boundary itself was tried, on both sides
        CHECK(saw_moving);
    }
}

TEST_CASE("a reading repeated with its age is nearer by the worst-case speed times that age") {
    // um_per_tick 9990, 5 ms after boot: the speed bound is 9990 / 5 = 1998 mm/s
    Envelope e(limits(9990));
    e.boot(0);
    REQUIRE(e.speed_mm_s(5) == 1998);
    e.front(echo(3000, false, 500), 5);
    const uint32_t closed = 1998u * 500u / 1000u + 1u;   // 999 mm, one more for the rounding
    const uint32_t tick = (9990u + 999u) / 1000u;        // one tick of travel the wheel may hide
    CHECK(e.gap_mm(5) == 3000u - closed - tick);
}

TEST_CASE("the speed bound at an edge adds what the peak duty could accelerate over half the span") {
    // first sample at 0, an edge of 2 ticks 2000 ms later: mean 2 x 10000 um / 1999 ms = 10 mm/s;
    // the drive allowance is accel x peak / 1000 x dt / 2000
    for (int16_t peak : {int16_t(1000), int16_t(1), int16_t(0)}) {
        Envelope e(limits());
        e.boot(0);
        e.encoder(0, 0);
        if (peak) { e.clip(peak, peak, 1); }
        e.encoder(2, 2000);
        const uint32_t allowance = 3000u * static_cast<uint32_t>(peak) / 1000u * 2000u / 2000u;
        CHECK_MESSAGE(e.speed_mm_s(2000) == 10u + allowance, "peak ", peak);
    }
}

TEST_CASE("an edge with no drive since the last one adds no drive allowance") {
    Envelope e(limits());
    e.boot(0);
    e.encoder(0, 0);
    e.encoder(2, 2000);
    CHECK(e.speed_mm_s(2000) == 10);   // no duty since boot: none carried from before it
    e.clip(1000, 1000, 2500);
    e.clip(0, 0, 2600);                // a drive, ended before the next edge
    e.encoder(4, 3000);
    e.encoder(6, 5000);                // an edge with no drive since the previous one
    CHECK(e.speed_mm_s(5000) == 10);
}

TEST_CASE("a silent encoder under drive gains accel x duty x time of speed, counted from zero") {
    // accel 1999 mm/s^2 at full duty: 1999 um/s per ms, i.e. 1 mm/s after 1 ms (rounded down);
    // a gain carried from before (boot, the last edge, the end of the last drive) would make it 2
    Envelope e(limits(10000, 1999));
    e.boot(0);
    e.encoder(0, 0);
    e.encoder(1, 9990);                          // one tick in 9990 ms: 1 mm/s
    const uint32_t base = e.speed_mm_s(10000);
    REQUIRE(base == 1);
    e.clip(1000, 1000, 10000);
    CHECK(e.speed_mm_s(10000) == base);          // the first clip after boot counts no time
    e.clip(1000, 1000, 10001);
    CHECK(e.speed_mm_s(10001) == base + 1);

    SUBCASE("after an edge") {
        e.encoder(2, 10002);                     // the next tick, 12 ms later
        const uint32_t at_edge = e.speed_mm_s(10002);
        e.clip(1000, 1000, 10002);               // 1 ms after the last clip
        CHECK(e.speed_mm_s(10002) == at_edge + 1);
    }
    SUBCASE("after the drive stopped") {
        e.clip(0, 0, 10002);
        const uint32_t coasting = e.speed_mm_s(10002);
        e.clip(1000, 1000, 10002);
        e.clip(1000, 1000, 10003);
        CHECK(e.speed_mm_s(10003) == coasting + 1);
    }
}

namespace {
// booted with a silent encoder (no edge since boot: an edge would reset the gain): how much the
// worst-case speed grows over one 1 ms clip at `duty`, from 10 s on, at `accel` mm/s^2 of drive
uint32_t growth_over_1ms(uint32_t accel, int16_t duty) {
    Envelope e(limits(10000, accel));
    e.boot(0);
    e.encoder(0, 0);
    const uint32_t base = e.speed_mm_s(10000);   // 10000 um / 10000 ms
    REQUIRE(base == 1);
    e.clip(duty, duty, 10000);
    e.clip(duty, duty, 10001);
    return e.speed_mm_s(10001) - base;
}
}  // namespace

TEST_CASE("right after boot a silent encoder under drive gains from zero") {
    CHECK(growth_over_1ms(1999, 1000) == 1);   // 1999 um/s after 1 ms is 1 mm/s
}

TEST_CASE("the worst-case gain rounds down: 666 permille for 1 ms is 1.998 mm/s") {
    CHECK(growth_over_1ms(3000, 666) == 1);
}

TEST_CASE("one clip counts at most one second of drive growth") {
    // 3000 mm/s^2 at full duty: 3000 mm/s per second, under the 5000 mm/s cap
    for (uint32_t gap : {1000u, 1001u, 5000u}) {
        Envelope e(limits(10000, 3000));
        e.boot(0);
        e.encoder(0, 0);
        const uint32_t base = e.speed_mm_s(10000);
        e.clip(1000, 1000, 10000);
        e.clip(1000, 1000, 10000 + gap);
        CHECK_MESSAGE(e.speed_mm_s(10000 + gap) == base + 3000u, "gap ", gap);
    }
}

TEST_CASE("a reboot's first clip counts no drive time from before the reboot") {
    Envelope e(limits(10000, 3000));
    e.boot(0);
    e.encoder(0, 0);
    e.clip(1000, 1000, 100);
    e.boot(5000);                      // a watchdog reset: the old clip time means nothing now
    e.encoder(0, 5000);
    const uint32_t base = e.speed_mm_s(15000);
    e.clip(1000, 1000, 15000);
    CHECK(e.speed_mm_s(15000) == base);
}

TEST_CASE("1 ms after an edge the speed bound is already one tick per ms") {
    // a wheel that does not tick again within 1 ms turns at most um_per_tick / 1 ms
    Envelope e(limits(1000));
    e.boot(0);
    CHECK(e.speed_mm_s(0) == 5000);    // unknown at boot: the cap
    CHECK(e.speed_mm_s(1) == 1000);    // 1000 um in 1 ms
    CHECK(e.speed_mm_s(2) == 500);
}
