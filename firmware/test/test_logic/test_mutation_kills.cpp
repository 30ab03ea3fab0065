// Tests written to kill the mutants that survived the native suite (docs/safety-mutation.md,
// python -m sim_bench.mutation cpp): each states a rule of failsafe, ramp, median, wheel speed or
// the fear indicator that no earlier test pinned down.
#include "doctest_include.h"
#include "failsafe.h"
#include "fear_display.h"
#include "median.h"
#include "ramp.h"
#include "wheel_speed.h"

using namespace eeec;

// ---- failsafe
TEST_CASE("boot with no reason is a plain boot") {
    Failsafe f;
    f.boot(0, FS_NONE);
    CHECK(f.reason() == FS_BOOT);
    CHECK_FALSE(f.armed());
}

TEST_CASE("a reboot forgets the command stream it had before") {
    Failsafe f(250, 3);
    f.boot(0);
    for (uint32_t t = 0; t <= 100; t += 50) { f.on_command(t); }
    REQUIRE(f.streak() == 3);
    f.boot(120);
    CHECK(f.streak() == 0);
    CHECK(f.tripped_at() == 120);
    CHECK(f.command_age(120) == 0xFFFFFFFFu);     // no command since the reboot
    CHECK(f.arm(120) == ARM_NO_COMMAND_STREAM);
}

TEST_CASE("a trip forgets the command stream: re-arming needs a new one") {
    Failsafe f(250, 1);
    f.boot(0);
    f.on_command(0);
    REQUIRE(f.arm(0) == ARM_OK);
    f.on_command(100);
    CHECK(f.update(350));                          // 250 ms without a command
    CHECK(f.tripped_at() == 350);
    CHECK(f.streak() == 0);
    CHECK(f.command_age(350) == 0xFFFFFFFFu);
    CHECK(f.arm(350) == ARM_NO_COMMAND_STREAM);
}

TEST_CASE("the trip counter saturates at 65535") {
    Failsafe f(250, 1);
    f.boot(0);
    for (uint32_t i = 0; i < 70000u; ++i) {
        f.on_command(i);
        REQUIRE(f.arm(i) == ARM_OK);
        f.request(i);
    }
    CHECK(f.trips() == 0xFFFFu);
}

TEST_CASE("a command exactly one timeout after the last restarts the streak") {
    Failsafe f(250, 3);
    f.boot(0);
    f.on_command(0);
    f.on_command(249);
    CHECK(f.streak() == 2);
    f.on_command(499);                             // 250 ms gap: a new stream
    CHECK(f.streak() == 1);
}

TEST_CASE("the command streak counts up and saturates at 255") {
    Failsafe f(250, 3);
    f.boot(0);
    for (uint32_t i = 0; i < 300; ++i) { f.on_command(i * 10); }
    CHECK(f.streak() == 255);
}

TEST_CASE("waiting to arm, a stream that stops for exactly the timeout no longer counts") {
    Failsafe f(250, 2);
    f.boot(0);
    f.on_command(0);
    f.on_command(50);
    f.update(299);
    CHECK(f.streak() == 2);
    f.update(300);                                 // 250 ms after the last command
    CHECK(f.streak() == 0);
}

// ---- ramp
TEST_CASE("a target below -1000 permille is clamped to -1000, not flipped") {
    RampLimiter r(1000, 1000);
    r.step(-1500, 1000);
    CHECK(r.output() == -1000);
}

TEST_CASE("the ramp output rounds half a permille away from zero, less than half toward it") {
    RampLimiter half(500, 1000);
    CHECK(half.step(1000, 1) == 1);                // 0.5 permille -> 1
    RampLimiter less(499, 1000);
    CHECK(less.step(1000, 1) == 0);                // 0.499 permille -> 0
    RampLimiter neg(500, 1000);
    CHECK(neg.step(-1000, 1) == -1);
}

TEST_CASE("reversing from a tiny forward value passes through 0 first") {
    RampLimiter r(1, 1000);
    r.step(1000, 1);                               // 0.001 permille forward
    CHECK(r.step(-1000, 1000) == 0);               // this step only shrinks to 0
}

TEST_CASE("ramping a reverse value down to 0 keeps its sign on the way") {
    RampLimiter r(1000, 1000);
    r.reset(-500);
    CHECK(r.step(0, 100) == -400);
}

// ---- median
namespace {
SonarReading reading(uint8_t status, uint16_t mm) {
    SonarReading s = {0, status, mm, 0, 0};
    return s;
}
}  // namespace

TEST_CASE("a new window starts empty: old readings do not vote") {
    MedianFilter f(3);
    f.push(reading(SONAR_OK, 100));
    f.push(reading(SONAR_OK, 100));
    f.push(reading(SONAR_OK, 100));
    REQUIRE(f.set_window(3));
    const SonarReading out = f.push(reading(SONAR_OK, 900));
    CHECK(out.distance_mm == 900);
}

TEST_CASE("a window of 2 reports the lower of its two readings") {
    MedianFilter f(2);
    f.push(reading(SONAR_OK, 100));
    CHECK(f.push(reading(SONAR_OK, 200)).distance_mm == 100);
}

TEST_CASE("a dropout stays a dropout unless more than half the window holds echoes") {
    MedianFilter two(2);
    two.push(reading(SONAR_OK, 100));
    CHECK(two.push(reading(SONAR_NO_ECHO, 0)).status == SONAR_NO_ECHO);   // 1 of 2: not more than half
    MedianFilter five(5);
    five.push(reading(SONAR_OK, 100));
    five.push(reading(SONAR_OK, 100));
    five.push(reading(SONAR_NO_ECHO, 0));
    five.push(reading(SONAR_NO_ECHO, 0));
    CHECK(five.push(reading(SONAR_NO_ECHO, 0)).status == SONAR_NO_ECHO);  // 2 of 5
}

TEST_CASE("after a reset, a ping that heard nothing passes through, whatever came before") {
    // the median never turns a ping that heard nothing into a distance (issue 21: unknown is
    // unknown); the reset forgets the old readings, and the new ones do not bridge the dropout
    MedianFilter f(5);
    for (int i = 0; i < 5; ++i) { f.push(reading(SONAR_OK, 300)); }
    f.reset();
    f.push(reading(SONAR_OK, 100));
    f.push(reading(SONAR_OK, 100));
    const SonarReading out = f.push(reading(SONAR_NO_ECHO, 0));   // 2 echoes of 3 readings
    CHECK(out.status == SONAR_NO_ECHO);
    CHECK(out.distance_mm == 0);
    CHECK(f.push(reading(SONAR_OK, 120)).status == SONAR_OK);     // and the next echo is news again
}

// ---- wheel speed
TEST_CASE("the first encoder reading only sets the origin, whatever the count") {
    WheelSpeed w(10000);
    CHECK(w.update(1000, 5000000u) == 0);
    CHECK(w.speed_mm_s() == 0);
    CHECK(w.update(1000, 6000000u) == 0);
}

TEST_CASE("two readings at the same time keep the speed; one microsecond apart they do not") {
    WheelSpeed w(10000);
    w.update(0, 0);
    CHECK(w.update(10, 1000000u) == 100);          // 10 ticks * 10 mm in 1 s
    CHECK(w.update(20, 1000000u) == 100);          // dt = 0: no division, speed kept
    // the ignored reading's ticks count in the next: 11 ticks = 110 mm in 1 us
    CHECK(w.update(21, 1000001u) == 110000000);
}

// ---- fear indicator
TEST_CASE("a reboot clears the intensity shown") {
    FearDisplay d;
    d.boot(0);
    REQUIRE(d.state(3, 700, 10));
    d.boot(20);
    CHECK(d.intensity() == 0);
}

TEST_CASE("the stale blink is on for the first half of its period, off for the second") {
    FearDisplay d;
    d.boot(0);
    CHECK(d.show(0, false).duty_permille == EEEC_FEAR_STALE_DUTY);
    CHECK(d.show(EEEC_FEAR_BLINK_MS / 2 - 1, false).duty_permille == EEEC_FEAR_STALE_DUTY);
    CHECK(d.show(EEEC_FEAR_BLINK_MS / 2, false).duty_permille == 0);
    CHECK(d.show(EEEC_FEAR_BLINK_MS - 1, false).duty_permille == 0);
}
