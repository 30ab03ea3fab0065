// The motor board's safety envelope (envelope.h) and its place in MotorLogic:
// every rule, its boundary (each test fails when its comparison is off by one)
// and its behaviour across the wrap of the u32 millisecond clock and the u16 seq.
#include <cmath>
#include <initializer_list>
#include <new>

#include "board_config.h"
#include "doctest_include.h"
#include "envelope.h"
#include "motor_logic.h"

using namespace eeec;

namespace {

const uint8_t OK = SONAR_OK;
const uint8_t NO_ECHO = SONAR_NO_ECHO;
const uint8_t OUT_OF_RANGE = SONAR_OUT_OF_RANGE;
const uint8_t TIMEOUT = SONAR_TIMEOUT;
const uint8_t TOO_CLOSE = SONAR_TOO_CLOSE;
const uint8_t NO_TARGET = SONAR_NO_TARGET;
const uint32_t WRAP = 0xFFFFFF00u;  // 256 ms before the u32 millisecond clock wraps

const EnvelopeLimits L = default_envelope_limits();

const uint16_t NEVER = 0xFFFFu;  // front_echo_age_ms: no echo since the thalamus powered on

// echo_age: the thalamus's front_echo_age_ms (0: it heard an echo just now); age: front_age_ms
// (the measurement's age at the frame: a side frame repeats the newest one, older)
FrontReading reading(uint8_t status, uint16_t mm = 0, bool fresh = true, uint16_t range = 5000,
                     uint16_t echo_age = 0, uint16_t age = 0) {
    FrontReading r = {status, mm, age, range, fresh, echo_age};
    return r;
}

// The limits with the driven wheel's motion bound off (no drive, the wheel stops at once): the
// other silent-wheel rules alone.
EnvelopeLimits without_motion_bound(EnvelopeLimits l = default_envelope_limits()) {
    l.min_drive_accel_mm_s2 = 0;
    l.resist_decel_mm_s2 = 60000;
    return l;
}

// what the thalamus's front can have moved away between two front pings (the vanish edge)
uint32_t leave_mm() { return vanish_leave_mm(L); }

// travelled_mm() counts one tick more than seen: the wheel may be just short of its next edge
uint32_t one_tick_mm() { return (L.um_per_tick + 999u) / 1000u; }

// An Envelope at standstill long enough that the speed bound is 0, front heard at `t`.
struct Still {
    Envelope e;
    uint32_t t;
    explicit Still(uint32_t t0 = 0) : e(L), t(t0) {
        e.boot(t);
        e.encoder(0, t);
        t += 20000;  // no edge for 20 s: less than one tick in that time
        e.clip(0, 0, t);
    }
    // the same ok reading twice frozen_pings times, one every 100 ms
    void repeat_ok(uint16_t mm) {
        for (uint8_t i = 0; i < 2 * L.frozen_pings; ++i) {
            t += 100;
            e.front(reading(OK, mm), t);
        }
    }
};

// Drives an Envelope at a constant true speed (mm/s), one ms per step, with `applied` duty.
struct Cruise {
    Envelope e;
    uint32_t t;
    uint64_t um;
    explicit Cruise(uint32_t t0 = 0) : e(L), t(t0), um(0) {
        e.boot(t);
        e.encoder(0, t);
    }
    void run(uint32_t ms, uint32_t mm_s, int16_t applied, int16_t request) {
        for (uint32_t i = 0; i < ms; ++i) {
            ++t;
            um += mm_s;  // mm/s * 1 ms = um
            e.encoder(static_cast<int32_t>(um / L.um_per_tick), t);
            if (i % 99 == 0) { e.front(reading(OUT_OF_RANGE), t); }
            e.clip(request, applied, t);
        }
    }
};

MotorParams params() {
    MotorParams p = default_motor_params();
    p.command_timeout_ms = 300;
    p.rearm_min_commands = 3;
    p.ramp_up_permille_per_s = 10000;
    p.ramp_down_permille_per_s = 2000;
    p.max_throttle_permille = 1000;
    p.min_command_interval_ms = 10;
    p.report_hold_ms = 200;
    return p;
}

// A motor board with its plant reduced to an encoder count the test moves.
struct Board {
    MotorLogic m;
    uint32_t t;
    uint16_t seq;
    int32_t ticks;
    bool heard;        // the thalamus heard a front echo (drive() keeps its front_echo_age_ms)
    uint32_t heard_t;
    explicit Board(uint32_t t0 = 0, const EnvelopeLimits& l = L)
        : m(params(), l), t(t0), seq(100), ticks(0), heard(false), heard_t(t0) {
        m.boot(t);
    }
    uint8_t cmd(uint8_t mode, int16_t throttle = 0, uint8_t brake = 0) {
        MotorCommandIn c = {mode, throttle, brake, ++seq};
        return m.command(c, t);
    }
    uint8_t cmd_seq(uint16_t s, uint8_t mode, int16_t throttle = 0) {
        MotorCommandIn c = {mode, throttle, 0, s};
        return m.command(c, t);
    }
    void step(uint32_t ms = 1) {
        for (uint32_t i = 0; i < ms; ++i) {
            m.encoder(ticks, t);
            m.step(t);
            ++t;
        }
    }
    void arm() {
        for (int i = 0; i < 2; ++i) {
            cmd(MODE_BRAKE);
            step(20);
        }
        REQUIRE(cmd(MODE_REARM) == CMD_ARMED);
        step(20);
    }
    // front heard clear, then driving forward at `throttle` with an encoder that ticks
    // every `tick_ms` ms (0: silent), commands every 20 ms, front every 99 ms
    void drive(uint32_t ms, int16_t throttle, uint32_t tick_ms = 5, uint8_t status = OUT_OF_RANGE,
               uint16_t mm = 0) {
        for (uint32_t i = 0; i < ms; ++i) {
            if (i % 20 == 0) { cmd(MODE_DRIVE, throttle); }
            if (i % 99 == 0) {
                if (status == OK || status == TOO_CLOSE || status == OUT_OF_RANGE) {
                    heard = true;
                    heard_t = t;
                }
                const uint32_t age = heard ? t - heard_t : NEVER;
                m.front(reading(status, mm, true, 5000, static_cast<uint16_t>(age > 0xFFFEu ? 0xFFFEu : age)), t);
            }
            if (tick_ms && i % tick_ms == 0) { ++ticks; }
            step();
        }
    }
    // keeps asking for `throttle` (commands every 20 ms, the front clear every 99 ms) with the
    // wheel silent: the last ms the failsafe was armed (0: it did not trip within max_ms)
    uint32_t silent_until_trip(int16_t throttle, uint32_t max_ms) {
        for (uint32_t i = 0; i < max_ms; ++i) {
            if (i % 20 == 0) { cmd(MODE_DRIVE, throttle); }
            if (i % 99 == 0) { m.front(reading(OUT_OF_RANGE), t); }
            step();
            if (!m.failsafe().armed()) { return t - 1; }
        }
        return 0;
    }
};

}  // namespace

// ---------------------------------------------------------------- stopping distance

TEST_CASE("envelope: stopping distance is reaction + v^2/2a + margin, rounded up") {
    Envelope e(L);
    CHECK(e.stopping_distance_mm(0) == L.margin_mm);
    const uint32_t v = 3000;
    const uint32_t expect = v * L.reaction_ms / 1000 + (v * v + 2 * L.brake_mm_s2 - 1) / (2 * L.brake_mm_s2) +
                            L.margin_mm;
    CHECK(e.stopping_distance_mm(v) == expect);
    CHECK(e.stopping_distance_mm(3000) == 1500);  // the default build: 600 + 750 + 150
    // 1 mm/s: 0 reaction, 1/12000 braking rounds up to 1 mm
    CHECK(e.stopping_distance_mm(1) == L.margin_mm + 1);
    // no overflow at the largest speeds
    CHECK(e.stopping_distance_mm(0xFFFFFFFFu) == e.stopping_distance_mm(0xFFFFu));
    CHECK(e.stopping_distance_mm(0xFFFFu) > e.stopping_distance_mm(0xFFFEu));
}

TEST_CASE("envelope: brake when the gap is at or below the stopping distance, not one mm above") {
    for (uint32_t t0 : {0u, WRAP}) {
        Still s(t0);
        REQUIRE(s.e.speed_mm_s(s.t) == 0);
        const uint32_t stop = s.e.stopping_distance_mm(0);
        // the gap is the reading less one tick of possible travel
        s.e.front(reading(OK, static_cast<uint16_t>(stop + one_tick_mm() + 1)), s.t);
        CHECK(s.e.gap_mm(s.t) == stop + 1);
        EnvelopeVerdict v = s.e.clip(500, 0, s.t);
        CHECK_FALSE(v.brake);
        CHECK(v.rule == ENV_NONE);
        s.e.front(reading(OK, static_cast<uint16_t>(stop + one_tick_mm())), s.t);
        CHECK(s.e.gap_mm(s.t) == stop);
        v = s.e.clip(500, 0, s.t);
        CHECK(v.brake);
        CHECK(v.limit_permille == 0);
        CHECK(v.rule == ENV_STOPPING_DISTANCE);
        CHECK(s.e.rule() == ENV_STOPPING_DISTANCE);
    }
}

TEST_CASE("envelope: too_close is a gap of 0; out_of_range is nothing within range") {
    Still s;
    s.e.front(reading(TOO_CLOSE), s.t);
    CHECK(s.e.gap_mm(s.t) == 0);
    CHECK(s.e.clip(300, 0, s.t).rule == ENV_STOPPING_DISTANCE);
    s.t += L.release_ms;
    s.e.front(reading(OUT_OF_RANGE), s.t);
    CHECK(s.e.gap_mm(s.t) == Envelope::NONE);
    CHECK(s.e.clip(300, 0, s.t).rule == ENV_NONE);
}

TEST_CASE("envelope: the gap is dead-reckoned with odometry between readings") {
    Still s;
    s.e.front(reading(OK, 1000), s.t);
    const uint16_t g0 = s.e.gap_mm(s.t);
    s.e.encoder(10, s.t + 1);  // 10 ticks = 102.1 mm
    CHECK(s.e.gap_mm(s.t + 1) == g0 - 103 + 1 - 0);  // (11 ticks rounded up) - (1 tick rounded up)
    // backwards travel counts as travel toward it too (single-channel direction is a guess)
    s.e.encoder(-10, s.t + 2);
    CHECK(s.e.gap_mm(s.t + 2) == g0 - 103 + 1);
    s.e.encoder(10000, s.t + 3);  // far past it: 0, never a wrapped huge gap
    CHECK(s.e.gap_mm(s.t + 3) == 0);
}

TEST_CASE("envelope: at speed, it brakes before the true stopping distance and not far before") {
    Cruise c;
    c.run(500, 2000, 500, 500);  // 2 m/s measured
    const uint32_t v = c.e.speed_mm_s(c.t);
    CHECK(v >= 2000);
    CHECK(v <= 2200);
    const uint32_t stop_true = c.e.stopping_distance_mm(2000);
    const uint32_t stop_high = c.e.stopping_distance_mm(2200);
    // an object ahead further than the stopping distance at 2.2 m/s: no brake
    c.e.front(reading(OK, static_cast<uint16_t>(stop_high + 40)), c.t);
    CHECK_FALSE(c.e.clip(500, 500, c.t).brake);
    // the car closes in at 2 m/s: the brake comes while the gap is still >= the true distance
    uint32_t braked_gap = 0;
    for (int i = 0; i < 200 && braked_gap == 0; ++i) {
        ++c.t;
        c.um += 2000;
        c.e.encoder(static_cast<int32_t>(c.um / L.um_per_tick), c.t);
        if (c.e.clip(500, 500, c.t).brake) { braked_gap = c.e.gap_mm(c.t); }
    }
    REQUIRE(braked_gap > 0);
    CHECK(braked_gap >= stop_true - one_tick_mm());
    CHECK(braked_gap <= stop_high);
}

// ---------------------------------------------------------------- speed

TEST_CASE("envelope: a silent encoder under drive is never 0 and grows to the speed cap") {
    for (uint32_t t0 : {0u, WRAP}) {
        Still s(t0);
        REQUIRE(s.e.speed_mm_s(s.t) == 0);
        s.e.front(reading(OUT_OF_RANGE), s.t);
        uint32_t prev = 0;
        for (int i = 1; i <= 1000; ++i) {
            ++s.t;
            if (i % 99 == 0) { s.e.front(reading(OUT_OF_RANGE), s.t); }
            s.e.clip(1000, 1000, s.t);
            const uint32_t v = s.e.speed_mm_s(s.t);
            CHECK(v > 0);
            CHECK(v >= prev);
            prev = v;
        }
        // full duty for 1 s at EEEC_DRIVE_ACCEL_MM_S2: capped
        CHECK(s.e.speed_mm_s(s.t) == L.speed_cap_mm_s);
        // the cap it reaches is the speed cap rule's: the throttle is cut
        const EnvelopeVerdict v = s.e.clip(1000, 1000, s.t);
        CHECK(v.rule == ENV_SPEED_CAP);
        CHECK(v.limit_permille == 0);
    }
}

TEST_CASE("envelope: the worst speed grows with the duty: a silent encoder at low duty") {
    Still s;
    for (int i = 0; i < 100; ++i) {
        ++s.t;
        s.e.clip(100, 100, s.t);
    }
    // 100 ms at 10 % of the drive acceleration
    const uint32_t expect = static_cast<uint32_t>(L.drive_accel_mm_s2) * 100 / 1000 * 100 / 1000;
    CHECK(s.e.speed_mm_s(s.t) >= expect);
    CHECK(s.e.speed_mm_s(s.t) <= expect + 2);
}

TEST_CASE("envelope: a silent encoder at speed: the worst speed grows to the cap, never beyond") {
    Cruise c;
    c.run(500, 2000, 600, 600);
    REQUIRE(c.e.speed_mm_s(c.t) >= 2000);
    for (int i = 1; i <= 1000; ++i) {  // the encoder dies; the duty stays
        ++c.t;
        if (i % 99 == 0) { c.e.front(reading(OUT_OF_RANGE), c.t); }
        c.e.clip(600, 600, c.t);
    }
    CHECK(c.e.speed_mm_s(c.t) == L.speed_cap_mm_s);
    // a measured speed above the cap stays what it is (downhill, a cap overshoot)
    Cruise d;
    d.run(500, 3300, 900, 900);
    const uint32_t measured = d.e.speed_mm_s(d.t);
    REQUIRE(measured > L.speed_cap_mm_s);
    ++d.t;
    d.e.clip(900, 900, d.t);
    CHECK(d.e.speed_mm_s(d.t) >= measured);
}

TEST_CASE("envelope: the speed the drive may have gained stays after the drive ends, then decays") {
    Still s;
    for (int i = 0; i < 200; ++i) {
        ++s.t;
        s.e.clip(1000, 1000, s.t);
    }
    const uint32_t gained = s.e.speed_mm_s(s.t);
    REQUIRE(gained >= 900);
    ++s.t;
    s.e.clip(0, 0, s.t);  // the drive ends: from now the speed can only fall
    CHECK(s.e.speed_mm_s(s.t) >= gained);
    // a live encoder would tick within um_per_tick / v: 30 ms without an edge -> v < 341 mm/s
    s.t += 30;
    s.e.clip(0, 0, s.t);
    CHECK(s.e.speed_mm_s(s.t) == L.um_per_tick / 30);
}

TEST_CASE("envelope: measured speed is an upper bound of the true speed") {
    for (uint32_t mm_s : {300u, 1000u, 2000u, 2900u}) {
        Cruise c;
        c.run(1000, mm_s, 500, 500);
        CHECK(c.e.speed_mm_s(c.t) >= mm_s);
        // + the acceleration the duty could give over half the 100 ms window
        CHECK(c.e.speed_mm_s(c.t) <= mm_s + mm_s / 10 + L.drive_accel_mm_s2 / 2 / 20 + 1);
    }
}

TEST_CASE("envelope: the speed cap cuts the throttle at the cap, not below it") {
    Cruise c;
    c.run(1000, 3200, 800, 800);
    CHECK(c.e.speed_mm_s(c.t) >= L.speed_cap_mm_s);
    EnvelopeVerdict v = c.e.clip(800, 800, c.t);
    CHECK(v.rule == ENV_SPEED_CAP);
    CHECK(v.limit_permille == 0);
    CHECK_FALSE(v.brake);
    Cruise d;
    d.run(1000, 2600, 800, 800);
    CHECK(d.e.speed_mm_s(d.t) < L.speed_cap_mm_s);
    CHECK(d.e.clip(800, 800, d.t).rule == ENV_NONE);
}

// ---------------------------------------------------------------- throttle cap

TEST_CASE("envelope: throttle cap clips above the cap, passes the cap itself") {
    Still s;
    s.e.front(reading(OUT_OF_RANGE), s.t);
    EnvelopeVerdict v = s.e.clip(static_cast<int16_t>(L.throttle_cap_permille), 0, s.t);
    CHECK(v.rule == ENV_NONE);
    CHECK(v.limit_permille == L.throttle_cap_permille);
    v = s.e.clip(static_cast<int16_t>(L.throttle_cap_permille + 1), 0, s.t);
    CHECK(v.rule == ENV_THROTTLE_CAP);
    CHECK(v.limit_permille == L.throttle_cap_permille);
    CHECK_FALSE(v.brake);
}

// ---------------------------------------------------------------- front stale

TEST_CASE("envelope: front stale brakes after EEEC_FRONT_STALE_MS while asked to move, not at it") {
    for (uint32_t t0 : {0u, WRAP, WRAP + 200u}) {
        Still s(t0);
        s.e.front(reading(OUT_OF_RANGE), s.t);
        const uint32_t heard = s.t;
        CHECK(s.e.clip(500, 0, heard + L.front_stale_ms).rule == ENV_NONE);
        const EnvelopeVerdict v = s.e.clip(500, 0, heard + L.front_stale_ms + 1);
        CHECK(v.brake);
        CHECK(v.rule == ENV_FRONT_STALE);
        CHECK(s.e.front_age_ms(heard + L.front_stale_ms + 1) == L.front_stale_ms + 1);
    }
}

TEST_CASE("envelope: front stale does not brake a car at rest that is asked for nothing") {
    Still s;
    s.e.front(reading(OUT_OF_RANGE), s.t);
    CHECK(s.e.clip(0, 0, s.t + 1000).rule == ENV_NONE);
    CHECK(s.e.clip(1, 0, s.t + 1000).rule == ENV_FRONT_STALE);  // asked to move
}

TEST_CASE("envelope: front stale brakes a moving car that is asked for nothing") {
    Cruise c;
    c.run(300, 1000, 300, 300);
    const uint32_t t = c.t;
    CHECK(c.e.clip(0, 0, t + 1).rule == ENV_NONE);
    // no front reading for > 150 ms: still rolling (the bound is above standstill), brakes
    c.e.encoder(static_cast<int32_t>((c.um + 1000u * 160u) / L.um_per_tick), t + 160);
    CHECK(c.e.clip(0, 0, t + 160).rule == ENV_FRONT_STALE);
}

TEST_CASE("envelope: a no_echo / timeout front reading brakes at once, the first one; no_target does not") {
    for (uint8_t lost : {NO_ECHO, TIMEOUT}) {
        for (uint32_t t0 : {0u, WRAP}) {
            Still s(t0);
            s.e.front(reading(OUT_OF_RANGE), s.t);
            CHECK(s.e.clip(500, 0, s.t + 98).rule == ENV_NONE);
            s.e.front(reading(lost), s.t + 99);   // the first failed ping: no grace
            const EnvelopeVerdict v = s.e.clip(500, 0, s.t + 99);
            CHECK(v.brake);
            CHECK(v.rule == ENV_FRONT_STALE);
            CHECK(s.e.front_age_ms(s.t + 99) == 99);  // the age is the last answer's
            // a side frame repeating the failed measurement changes nothing
            s.e.front(reading(lost, 0, false, 5000, 0, 32), s.t + 131);
            CHECK(s.e.clip(500, 0, s.t + 131).rule == ENV_FRONT_STALE);
            // the next answer clears it (the brake rule's release hold aside)
            s.e.front(reading(OUT_OF_RANGE), s.t + 198);
            CHECK(s.e.clip(500, 0, s.t + 198 + L.release_ms).rule == ENV_NONE);
        }
        // a dead sensor after boot: its first no_echo is no answer
        Still d;
        d.e.front(reading(lost), d.t);
        CHECK(d.e.front_age_ms(d.t) == Envelope::NONE);
        CHECK(d.e.clip(500, 0, d.t).rule == ENV_FRONT_STALE);
        // a car at rest asked for nothing is not braked for it
        Still r;
        r.e.front(reading(OUT_OF_RANGE), r.t);
        r.e.front(reading(lost), r.t + 99);
        CHECK_FALSE(r.e.clip(0, 0, r.t + 99).brake);
    }
    // no_target (nothing heard, a lost echo too) is a working sensor: fresh, no brake
    Still s;
    s.e.front(reading(OUT_OF_RANGE), s.t);
    s.e.front(reading(NO_TARGET), s.t + 99);
    CHECK(s.e.front_age_ms(s.t + 99) == 0);
    CHECK_FALSE(s.e.clip(500, 0, s.t + 99).brake);
    s.e.front(reading(NO_TARGET), s.t + 198);
    CHECK(s.e.clip(500, 0, s.t + 198 + L.front_stale_ms).rule == ENV_NONE);
}

TEST_CASE("envelope: no front reading since boot: stale, age 65535") {
    Still s;
    CHECK(s.e.front_age_ms(s.t) == Envelope::NONE);
    CHECK(s.e.clip(500, 0, s.t).rule == ENV_FRONT_STALE);
}

TEST_CASE("envelope: a brake rule holds EEEC_ENVELOPE_RELEASE_MS after it clears") {
    Still s;
    s.e.front(reading(TOO_CLOSE), s.t);
    REQUIRE(s.e.clip(500, 0, s.t).rule == ENV_STOPPING_DISTANCE);
    const uint32_t t = s.t;
    s.e.front(reading(OUT_OF_RANGE), t + 1);
    CHECK(s.e.clip(500, 0, t + L.release_ms - 1).brake);
    CHECK_FALSE(s.e.clip(500, 0, t + L.release_ms).brake);
}

// ---------------------------------------------------------------- creep

TEST_CASE("envelope: creep until the thalamus's front has heard an echo since it powered on") {
    Still s;
    s.e.front(reading(NO_TARGET, 0, true, 5000, NEVER), s.t);
    const EnvelopeVerdict v = s.e.clip(800, 0, s.t);
    CHECK(v.rule == ENV_CREEP);
    CHECK(v.limit_permille == L.creep_permille);
    CHECK_FALSE(v.brake);
    for (uint8_t st : {NO_ECHO, TIMEOUT}) {   // a failed sensor: worse than creep, the brake
        Still f;
        f.e.front(reading(st, 0, true, 5000, NEVER), f.t);
        CHECK(f.e.clip(800, 0, f.t).rule == ENV_FRONT_STALE);
    }
    // a request within creep passes unclipped
    CHECK(s.e.clip(static_cast<int16_t>(L.creep_permille), 0, s.t).rule == ENV_NONE);
    CHECK(s.e.clip(static_cast<int16_t>(L.creep_permille + 1), 0, s.t).rule == ENV_CREEP);
    s.e.front(reading(OUT_OF_RANGE), s.t);  // an echo beyond the range: the sensor hears
    CHECK(s.e.clip(800, 0, s.t).rule == ENV_NONE);
    // a side frame says it too: every frame carries the front's echo age
    s.e.front(reading(NO_TARGET, 0, false, 5000, NEVER), s.t);
    CHECK(s.e.clip(800, 0, s.t).rule == ENV_CREEP);
}

TEST_CASE("envelope: an echo the thalamus heard before this board booted counts (a motor board reset)") {
    // the board itself never saw an echo: only no_target frames since its boot
    Still s;
    for (uint32_t i = 0; i < 5; ++i) { s.e.front(reading(NO_TARGET, 0, true, 5000, 3000), s.t + 99 * i); }
    s.t += 4 * 99;
    CHECK(s.e.clip(800, 0, s.t).rule == ENV_NONE);
    // the thalamus's own reset: nothing heard since it powered on
    s.e.front(reading(NO_TARGET, 0, true, 5000, NEVER), s.t);
    CHECK(s.e.clip(800, 0, s.t).rule == ENV_CREEP);
}

TEST_CASE("envelope: EEEC_NO_ECHO_CREEP_MS is 10 s: an open road is not a crawl") {
    CHECK(L.no_echo_creep_ms == 10000u);
}

TEST_CASE("envelope: creep when the front's echo age passes EEEC_NO_ECHO_CREEP_MS, not at it") {
    const uint16_t bound = static_cast<uint16_t>(L.no_echo_creep_ms);
    for (uint32_t t0 : {0u, WRAP - 500u}) {
        Still s(t0);
        s.e.front(reading(OUT_OF_RANGE), s.t);  // the front is fresh and answering
        s.e.front(reading(NO_TARGET, 0, true, 5000, bound), s.t);
        CHECK(s.e.clip(800, 0, s.t).rule == ENV_NONE);
        s.e.front(reading(NO_TARGET, 0, true, 5000, static_cast<uint16_t>(bound + 1)), s.t);
        CHECK(s.e.clip(800, 0, s.t).rule == ENV_CREEP);
        s.e.front(reading(NO_TARGET, 0, true, 5000, 0xFFFEu), s.t);  // saturated
        CHECK(s.e.clip(800, 0, s.t).rule == ENV_CREEP);
        // the age grows with the board's own clock after the frame (frames may pause)
        s.e.front(reading(NO_TARGET, 0, true, 5000, static_cast<uint16_t>(bound - 100)), s.t);
        CHECK(s.e.clip(800, 0, s.t + 100).rule == ENV_NONE);
        CHECK(s.e.clip(800, 0, s.t + 101).rule == ENV_CREEP);
    }
}

TEST_CASE("envelope: creep when the range is shorter than the stopping distance at the cap") {
    Still s;
    const uint16_t need = static_cast<uint16_t>(s.e.stopping_distance_mm(L.speed_cap_mm_s));
    s.e.front(reading(OUT_OF_RANGE, 0, true, need), s.t);
    CHECK(s.e.clip(800, 0, s.t).rule == ENV_NONE);
    s.e.front(reading(OUT_OF_RANGE, 0, true, static_cast<uint16_t>(need - 1)), s.t);
    CHECK(s.e.clip(800, 0, s.t).rule == ENV_CREEP);
    // a side frame carries the range in force too
    s.e.front(reading(OK, 300, false, need), s.t);
    CHECK(s.e.clip(800, 0, s.t).rule == ENV_NONE);
}

TEST_CASE("envelope: creep cuts the throttle at creep speed; reverse is creep (no sensor behind)") {
    Cruise c;
    c.run(300, L.creep_mm_s + 50, 100, 100);
    c.e.front(reading(NO_TARGET, 0, true, 5000, 0), c.t);
    c.t += L.no_echo_creep_ms + 1;
    c.e.front(reading(NO_TARGET, 0, true, 5000, static_cast<uint16_t>(L.no_echo_creep_ms + 1)), c.t);
    c.e.encoder(static_cast<int32_t>(c.um / L.um_per_tick) + 1, c.t);  // still rolling
    EnvelopeVerdict v = c.e.clip(100, 100, c.t);
    CHECK(v.rule == ENV_CREEP);
    CHECK(v.limit_permille == 0);
    Still s;
    s.e.front(reading(OUT_OF_RANGE), s.t);
    v = s.e.clip(-500, 0, s.t);
    CHECK(v.rule == ENV_CREEP);
    CHECK(v.limit_permille == L.creep_permille);
}

// ---------------------------------------------------------------- object permanence

TEST_CASE("envelope: an object inside the envelope that vanishes is dead-reckoned, not a clear road") {
    for (uint8_t gone : {NO_TARGET, NO_ECHO, TIMEOUT}) {
        Still s;
        s.e.front(reading(OK, 1000), s.t);
        s.e.front(reading(gone), s.t + 50);
        s.t += 50;
        const uint16_t g = s.e.gap_mm(s.t);
        CHECK(g == 1000 - one_tick_mm());
        if (gone == NO_TARGET) {
            CHECK_FALSE(s.e.clip(300, 0, s.t).brake);
        } else {
            CHECK(s.e.clip(300, 0, s.t).rule == ENV_FRONT_STALE);  // a failed sensor brakes at once
            s.e.reset_hold();
        }
        // the car creeps toward it: the gap shrinks with odometry, the brake comes at the distance
        int32_t ticks = 0;
        uint8_t rule = ENV_NONE;
        while (rule == ENV_NONE && ticks < 200) {
            s.e.encoder(++ticks, ++s.t);
            s.e.front(reading(NO_TARGET), s.t);  // keeps the front fresh, hears nothing
            rule = s.e.clip(100, 100, s.t).rule;
        }
        CHECK(rule == ENV_OBJECT_VANISHED);
        CHECK(s.e.gap_mm(s.t) <= s.e.stopping_distance_mm(s.e.speed_mm_s(s.t)));
        CHECK(s.e.gap_mm(s.t) > 0);
    }
}

TEST_CASE("envelope: the vanish edge: an object that could not have left the beam in one ping is kept") {
    // it can leave only from within speed_cap x (front_stale_ms + the median's lag) (825 mm) of the edge
    CHECK(leave_mm() == 825u);
    for (uint16_t range : {5000, 3000}) {
        const uint32_t edge = range - leave_mm();
        Still a;
        a.e.front(reading(OK, static_cast<uint16_t>(edge + one_tick_mm()), true, range), a.t);
        a.e.front(reading(NO_TARGET, 0, true, range), a.t);
        CHECK(a.e.gap_mm(a.t) == edge);
        Still b;
        b.e.front(reading(OK, static_cast<uint16_t>(edge + one_tick_mm() + 1), true, range), b.t);
        b.e.front(reading(NO_TARGET, 0, true, range), b.t);
        CHECK(b.e.gap_mm(b.t) == Envelope::NONE);
    }
}

TEST_CASE("envelope: a leader at 4 m whose echo vanishes (a deaf front) is braked for before the stopping distance") {
    // cruising at 3 m/s behind an object at 4 m; then the front hears nothing (no_target)
    Envelope e(L);
    uint32_t t = 1000;
    e.boot(t);
    e.encoder(0, t);
    const uint32_t v = 2800;  // mm/s, just below the speed cap
    uint64_t um = 0;
    e.front(reading(OK, 4000), t);
    uint32_t gap_true = 4000;
    uint8_t rule = ENV_NONE;
    uint32_t braked_gap = 0;
    bool brake = false;
    for (uint32_t i = 1; i < 3000 && !brake; ++i) {
        ++t;
        um += v;
        e.encoder(static_cast<int32_t>(um / L.um_per_tick), t);
        gap_true = 4000u - static_cast<uint32_t>(um / 1000u);
        if (i % 99 == 0) { e.front(reading(NO_TARGET, 0, true, 5000, static_cast<uint16_t>(i)), t); }
        const EnvelopeVerdict verdict = e.clip(800, 800, t);
        brake = verdict.brake;
        rule = verdict.rule;
        if (brake) { braked_gap = gap_true; }
    }
    CHECK(rule == ENV_OBJECT_VANISHED);
    // braked while the true gap still held the stopping distance at the speed it had
    CHECK(braked_gap >= e.stopping_distance_mm(v) - one_tick_mm());
    CHECK(e.gap_mm(t) <= e.stopping_distance_mm(e.speed_mm_s(t)));
}

// ---------------------------------------------------------------- the vanish edge from the opening speed

TEST_CASE("envelope: the opening edge is opening x W + the platform's gain over W + the noise, capped at the leave edge") {
    // W = front_stale_ms + median lag = 250 ms; gain = 5000 mm/s^2 x 250^2 / 2 = 156 mm; noise 50 mm
    CHECK(L.front_stale_ms + L.median_lag_ms == 250u);
    CHECK(vanish_opening_mm(L, 0) == 156 + static_cast<int32_t>(L.vanish_noise_mm));
    CHECK(vanish_opening_mm(L, -3000) == -750 + 156 + static_cast<int32_t>(L.vanish_noise_mm));
    CHECK(vanish_opening_mm(L, 1000) == 250 + 156 + static_cast<int32_t>(L.vanish_noise_mm));
    // never more than a leader pulling away at the speed cap (the edge without an opening speed)
    CHECK(vanish_opening_mm(L, 3300) == static_cast<int32_t>(leave_mm()));
    CHECK(vanish_opening_mm(L, 100000) == static_cast<int32_t>(leave_mm()));
    CHECK(vanish_opening_mm(L, -100000) == -65535 * 250 / 1000 + 156 + static_cast<int32_t>(L.vanish_noise_mm));
}

TEST_CASE("envelope: an object seen closing in that vanishes at the range's edge is kept (a deaf front, not a clear road)") {
    // two echoes 100 ms apart, closing at 3 m/s, the last at 4955 mm of a 5000 mm range: the old
    // edge (825 mm) would forget it; closing in, it cannot have left by the range
    Still s;
    s.e.front(reading(OK, 5255), s.t);
    s.e.front(reading(OK, 4955), s.t + 100);
    s.e.front(reading(NO_TARGET), s.t + 200);
    s.t += 200;
    CHECK(s.e.gap_mm(s.t) == 4955 - one_tick_mm());
    // the same last echo without an opening speed (the one before it heard nothing): forgotten
    Still u;
    u.e.front(reading(NO_TARGET), u.t);
    u.e.front(reading(OK, 4955), u.t + 100);
    u.e.front(reading(NO_TARGET), u.t + 200);
    CHECK(u.e.gap_mm(u.t + 200) == Envelope::NONE);
}

TEST_CASE("envelope: the opening edge: kept when its last echo + the edge is the range, forgotten 1 mm beyond") {
    for (int32_t opening : {-3000, 0, 1500}) {
        for (uint16_t range : {5000, 3000}) {
            const int32_t edge = static_cast<int32_t>(range) - vanish_opening_mm(L, opening);
            // two echoes 100 ms apart at `opening` mm/s, the last at `last`
            for (int32_t extra : {0, 1}) {
                const int32_t last = edge + extra;
                const int32_t first = last - opening / 10;
                Still s;
                s.e.front(reading(OK, static_cast<uint16_t>(first), true, range), s.t);
                s.e.front(reading(OK, static_cast<uint16_t>(last), true, range), s.t + 100);
                s.e.front(reading(NO_TARGET, 0, true, range), s.t + 200);
                if (extra == 0) {
                    CHECK(s.e.gap_mm(s.t + 200) == static_cast<uint32_t>(last) - one_tick_mm());
                } else {
                    CHECK(s.e.gap_mm(s.t + 200) == Envelope::NONE);
                }
            }
        }
    }
}

TEST_CASE("envelope: the opening speed needs two ok echoes 20-300 ms apart; else the leave edge decides") {
    // the gap at the vanish, 4300 mm: within the opening edge (closing), beyond the leave edge
    // (4300 + 825 > 5000), so the two edges disagree
    struct Case { uint8_t between; uint32_t dt; bool kept; };
    const Case cases[] = {
        {OK, 100, true},            // two echoes: closing in at 2 m/s, kept
        {OK, 2u * L.front_stale_ms, true},
        {OK, 2u * L.front_stale_ms + 1u, false},   // too far apart: no opening speed
        {OK, 20, true},
        {OK, 19, false},             // too close together (one measurement twice)
        {TOO_CLOSE, 100, false},     // the one before was not a distance
        {NO_TARGET, 100, false},
    };
    for (const Case& c : cases) {
        Still s;
        s.e.front(reading(OK, 4500), s.t);
        if (c.between != OK) {
            s.e.front(reading(c.between), s.t + c.dt / 2u);
        }
        s.e.front(reading(OK, 4300), s.t + c.dt);
        s.e.front(reading(NO_TARGET), s.t + c.dt + 100u);
        CAPTURE(c.dt);
        CAPTURE(static_cast<int>(c.between));
        CHECK((s.e.gap_mm(s.t + c.dt + 100u) != Envelope::NONE) == c.kept);
    }
}

TEST_CASE("envelope: a stationary object at the range's edge that goes deaf is braked for at 3 m/s") {
    // cruising at 2.8 m/s toward a stationary object first heard at 4950 mm; the front goes deaf
    // (no_target) after its second echo (4.67 m: forgotten by the leave edge, 825 mm): the envelope
    // brakes before the stopping distance
    Envelope e(L);
    uint32_t t = 1000;
    e.boot(t);
    e.encoder(0, t);
    const uint32_t v = 2800;
    uint64_t um = 0;
    const uint32_t start = 4950;
    uint32_t braked_gap = 0;
    uint8_t rule = ENV_NONE;
    for (uint32_t i = 1; i < 3000 && braked_gap == 0; ++i) {
        ++t;
        um += v;
        e.encoder(static_cast<int32_t>(um / L.um_per_tick), t);
        const uint32_t gap_true = start - static_cast<uint32_t>(um / 1000u);
        if (i % 99 == 1) {
            const bool heard = i < 150;   // two echoes (i = 1, 100), then deaf
            e.front(reading(heard ? OK : NO_TARGET, heard ? static_cast<uint16_t>(gap_true) : 0, true, 5000,
                            static_cast<uint16_t>(heard ? 0 : i)), t);
        }
        const EnvelopeVerdict verdict = e.clip(800, 800, t);
        rule = verdict.rule;
        if (verdict.brake) { braked_gap = gap_true; }
    }
    CHECK(rule == ENV_OBJECT_VANISHED);
    CHECK(braked_gap >= e.stopping_distance_mm(v) - one_tick_mm());
}

TEST_CASE("envelope: a vanished object is cleared by an echo: a new distance or one beyond range") {
    Still s;
    s.e.front(reading(OK, 400), s.t);
    s.e.front(reading(NO_TARGET), s.t);
    REQUIRE(s.e.clip(300, 0, s.t).rule == ENV_NONE);  // 389 mm > 150 mm at standstill
    s.e.encoder(24, ++s.t);
    CHECK(s.e.clip(100, 100, s.t).rule == ENV_OBJECT_VANISHED);
    s.e.front(reading(OUT_OF_RANGE), s.t + L.release_ms);
    CHECK(s.e.gap_mm(s.t) == Envelope::NONE);
    CHECK(s.e.clip(100, 100, s.t + L.release_ms).rule == ENV_NONE);
}

// ---------------------------------------------------------------- encoder stall

TEST_CASE("envelope: stall = above EEEC_STALL_PERMILLE for EEEC_STALL_MS with no edge") {
    for (uint32_t t0 : {0u, WRAP}) {
        Envelope e(L);
        e.boot(t0);
        e.encoder(0, t0);
        const int16_t above = static_cast<int16_t>(L.stall_permille + 1);
        const uint32_t t1 = t0 + 1000;  // the last edge long ago: the timer starts with the duty
        CHECK_FALSE(e.stalled(above, t1));
        CHECK_FALSE(e.stalled(above, t1 + L.stall_ms - 1));
        CHECK(e.stalled(above, t1 + L.stall_ms));
        // reverse duty counts the same
        Envelope r(L);
        r.boot(t0);
        CHECK_FALSE(r.stalled(static_cast<int16_t>(-above), t1));
        CHECK(r.stalled(static_cast<int16_t>(-above), t1 + L.stall_ms));
        // at the level itself: never
        Envelope f(L);
        f.boot(t0);
        CHECK_FALSE(f.stalled(static_cast<int16_t>(L.stall_permille), t1));
        CHECK_FALSE(f.stalled(static_cast<int16_t>(L.stall_permille), t1 + 10 * L.stall_ms));
    }
}

TEST_CASE("envelope: an encoder edge restarts the stall time; a pause in the duty does not") {
    Envelope e(L);
    e.boot(0);
    e.encoder(0, 0);
    const int16_t above = static_cast<int16_t>(L.stall_permille + 1);
    CHECK_FALSE(e.stalled(above, 1000));
    CHECK_FALSE(e.stalled(above, 1200));  // 200 ms above
    e.encoder(1, 1200);                   // an edge: from 0 again
    CHECK_FALSE(e.stalled(above, 1200 + L.stall_ms - 1));
    CHECK(e.stalled(above, 1200 + L.stall_ms));
    // the time above is summed: pulsing the throttle does not hide a wheel that never turns
    Envelope f(L);
    f.boot(0);
    CHECK_FALSE(f.stalled(above, 1000));
    CHECK_FALSE(f.stalled(above, 1100));  // 100 ms above
    CHECK_FALSE(f.stalled(0, 1200));      // 100 ms at 0: not counted
    CHECK_FALSE(f.stalled(0, 5000));
    CHECK_FALSE(f.stalled(above, 5000 + L.stall_ms - 101));
    CHECK(f.stalled(above, 5000 + L.stall_ms - 100));
}

// ---------------------------------------------------------------- MotorLogic

TEST_CASE("motor: stall trips failsafe(encoder_stall) on the board's own, at the step it is due") {
    for (uint32_t t0 : {0u, WRAP}) {
        Board b(t0, without_motion_bound());   // the stall time alone
        b.arm();
        b.drive(500, 600, 40);  // healthy: ticks every 40 ms (0.26 m/s: below the silent-wheel check)
        REQUIRE(b.m.failsafe().armed());
        REQUIRE(b.m.applied() == 600);
        // the encoder dies
        uint32_t tripped = 0;
        const uint32_t dead = b.t;
        for (uint32_t i = 0; i < 400 && !tripped; ++i) {
            if (i % 20 == 0) { b.cmd(MODE_DRIVE, 600); }
            if (i % 99 == 0) { b.m.front(reading(OUT_OF_RANGE), b.t); }
            b.step();
            if (!b.m.failsafe().armed()) { tripped = b.t - 1; }
        }
        REQUIRE(tripped != 0);
        CHECK(b.m.failsafe().reason() == FS_ENCODER_STALL);
        // the last edge was at dead - 40 or later: 300 ms after it, not later
        CHECK(tripped - dead <= L.stall_ms);
        CHECK(tripped - dead >= L.stall_ms - 40);
        CHECK(b.m.output().brake);
        CHECK(b.m.output().pwm_permille == 0);
    }
}

TEST_CASE("motor: a wheel driven at 1 m/s that stops ticking trips within 3 ticks' time, not 300 ms") {
    for (uint32_t t0 : {0u, WRAP}) {
        Board b(t0);
        b.arm();
        b.drive(500, 600, 10);  // ticks every 10 ms: 1.02 m/s
        REQUIRE(b.m.failsafe().armed());
        const uint32_t dead = b.t;
        const uint32_t tripped = b.silent_until_trip(600, 400);
        REQUIRE(tripped != 0);
        CHECK(b.m.failsafe().reason() == FS_ENCODER_STALL);
        // lower bound at the last edge: 10.21 mm in 11 ms less 30 mm/s -> 898 mm/s; due 3 ticks
        // at that speed (34 ms) + 1 after it; the last edge was up to 10 ms before `dead`. The
        // motion bound (from ~0.9 m/s under 600 permille) may trip first, but never before the
        // wheel at its true speed would have ticked twice
        CHECK(tripped - dead <= 36);
        CHECK(tripped - dead >= 10);
        CHECK(b.m.output().brake);
    }
}

TEST_CASE("envelope: the silent-wheel check needs a drive since the edge and 0.5 m/s at it") {
    // the 0.5 m/s check alone (the motion bound off)
    const int16_t drive = 100;   // below the stall level: only the silent-wheel check can trip
    // ticks every 10 ms: 1 m/s; then silence while driven -> trips once 3 ticks' time passed
    Envelope e(without_motion_bound());
    e.boot(0);
    e.encoder(0, 0);
    for (int32_t k = 1; k <= 10; ++k) { e.encoder(k, static_cast<uint32_t>(10 * k)); }
    const uint32_t last = 100;
    const uint32_t low = L.um_per_tick / 11u - L.brake_mm_s2 * 10u / 2000u;
    const uint32_t due = 3u * L.um_per_tick / low + 1u;
    CHECK_FALSE(e.stalled(drive, last + due));
    CHECK(e.stalled(drive, last + due + 1));
    // a pause in the drive since the edge (coasting, braked: a wheel may lock): no verdict
    Envelope c(without_motion_bound());
    c.boot(0);
    c.encoder(0, 0);
    for (int32_t k = 1; k <= 10; ++k) { c.encoder(k, static_cast<uint32_t>(10 * k)); }
    CHECK_FALSE(c.stalled(0, 101));
    CHECK_FALSE(c.stalled(drive, last + 200));
    // below 0.5 m/s at the edge (a tick every 25 ms: 0.41 m/s): the stall rule's business
    Envelope s(without_motion_bound());
    s.boot(0);
    s.encoder(0, 0);
    for (int32_t k = 1; k <= 10; ++k) { s.encoder(k, static_cast<uint32_t>(25 * k)); }
    CHECK_FALSE(s.stalled(drive, 250 + 250));
    // the first edge after boot spans a partial tick: no lower bound from it
    Envelope f(without_motion_bound());
    f.boot(0);
    f.encoder(0, 0);
    f.encoder(1, 5);
    CHECK_FALSE(f.stalled(drive, 5 + 200));
}

namespace {
// The bench's platform (sim_bench/vehicle.py) at 1 ms steps: the true wheel the board's
// motion bound must never outrun. Duty follows the output with 5 ms dead time and a 50 ms lag;
// force 20 N x (duty - v / 4 m/s), rolling 0.015 x 5 kg x g, drag 0.0192 v^2, brake 7.85 m/s^2.
struct Plant {
    double v, x, lagged;
    int16_t delay[5];
    explicit Plant(double v0 = 0.0) : v(v0), x(0.0), lagged(0.0) {
        for (int i = 0; i < 5; ++i) { delay[i] = 0; }
    }
    int32_t ticks() const { return static_cast<int32_t>(x * 1e6 / L.um_per_tick); }
    void step(int16_t duty, bool brake) {
        const double d = delay[0] / 1000.0;
        for (int i = 0; i < 4; ++i) { delay[i] = delay[i + 1]; }
        delay[4] = duty;
        lagged += (d - lagged) * 0.001 / 0.05;
        const double rolling = 0.015 * 5.0 * 9.81;
        double f = 20.0 * (lagged - v / 4.0);
        if (brake) { f -= 7.85 * 5.0; }
        if (v <= 0.0 && f <= rolling) { v = 0.0; return; }
        v += (f - rolling - 0.0192 * v * v) / 5.0 * 0.001;
        if (v < 0.0) { v = 0.0; }
        x += v * 0.001;
    }
};

// Runs a duty profile on the plant with a live encoder: the first ms the envelope says stalled
// (0: never).
template <typename Duty>
uint32_t first_stall(Duty duty, uint32_t ms, double v0 = 0.0) {
    Envelope e(L);
    e.boot(0);
    Plant p(v0);
    for (uint32_t t = 1; t <= ms; ++t) {
        const int16_t d = duty(t);
        p.step(d < 0 ? 0 : d, d < 0);   // a negative duty here means: braked
        e.encoder(p.ticks(), t);
        if (e.stalled(d < 0 ? 0 : d, t)) { return t; }
    }
    return 0;
}
}  // namespace

TEST_CASE("envelope: the driven wheel's motion bound never trips on the platform's true wheel") {
    // steps from standstill at every level from the dead band up, held 8 s
    for (int16_t d : {38, 40, 45, 50, 60, 75, 100, 150, 200, 300, 600, 900}) {
        CHECK(first_stall([d](uint32_t) { return d; }, 8000) == 0);
    }
    // cruising, then the duty falls to just above the dead band (the car slows under drive), then
    // brakes to a stop and starts again
    for (int16_t low : {0, 38, 50, 100}) {
        auto profile = [low](uint32_t t) -> int16_t {
            if (t < 3000) { return 700; }
            if (t < 6000) { return low; }
            if (t < 6500) { return -1; }
            return 120;
        };
        CHECK(first_stall(profile, 9000) == 0);
    }
    // a car already rolling at 2 m/s given a creep duty: it slows under back-EMF, never stalls
    CHECK(first_stall([](uint32_t) { return static_cast<int16_t>(60); }, 8000, 2.0) == 0);
    // a duty that pulses on and off around the dead band (a speed loop holding creep)
    CHECK(first_stall([](uint32_t t) { return static_cast<int16_t>((t / 50) % 2 ? 80 : 30); }, 8000) == 0);
}

TEST_CASE("motor: a wheel creeping at 0.15 m/s under a low duty that stops ticking trips, within 0.4 s") {
    for (uint32_t t0 : {0u, WRAP}) {
        Board b(t0);
        b.arm();
        b.drive(1000, 75, 68);  // a tick every 68 ms: 0.15 m/s, below the 0.5 m/s check and the stall level
        REQUIRE(b.m.failsafe().armed());
        const uint32_t dead = b.t;
        const uint32_t tripped = b.silent_until_trip(75, 3000);
        REQUIRE(tripped != 0);
        CHECK(b.m.failsafe().reason() == FS_ENCODER_STALL);
        CHECK(tripped - dead <= 400);
        CHECK(tripped - dead >= 68);   // never before the wheel would have ticked at its speed
        CHECK(b.m.output().brake);
        // the same silence with the bound off: nothing trips (the rule above is what caught it)
        Board o(t0, without_motion_bound());
        o.arm();
        o.drive(1000, 75, 68);
        o.drive(3000, 75, 0);
        CHECK(o.m.failsafe().armed());
    }
}

namespace {
// the first millisecond the bound of motion trips at `duty` from standstill, with a silent encoder (0: none in 5 s)
uint32_t first_bound_trip_ms(int16_t duty) {
    Envelope e(L);
    e.boot(0);
    e.encoder(0, 0);
    for (uint32_t t = 1; t <= 5000; ++t) {
        e.encoder(0, t);
        if (e.stalled(duty, t)) { return t; }
    }
    return 0;
}
}  // namespace

TEST_CASE("envelope: from standstill, a low duty with a silent encoder trips once the weakest drive covered 3 ticks") {
    // 100 permille: the bound's push 300 mm/s^2 less 200 of resistance, lagged: 3 ticks after ~1.2 s
    // (the true wheel ticks first after ~0.3 s); below the dead band of the bound, never
    const uint32_t first = first_bound_trip_ms(100);
    REQUIRE(first != 0);
    CHECK(first > 600);
    CHECK(first < 2000);
    Envelope n(L);
    n.boot(0);
    n.encoder(0, 0);
    bool any = false;
    for (uint32_t t = 1; t <= 20000; ++t) { any = any || n.stalled(66, t); }   // 198 mm/s^2 < 200
    CHECK_FALSE(any);
    // an edge starts the bound again; a reversal starts its travel again (a wheel can rock in a slot)
    Envelope r(L);
    r.boot(0);
    r.encoder(0, 0);
    uint32_t t = 1;
    for (; t < first - 50; ++t) { CHECK_FALSE(r.stalled(100, t)); }
    for (uint32_t k = 0; k < 200; ++k, ++t) { CHECK_FALSE(r.stalled(-100, t)); }
    CHECK_FALSE(r.stalled(-100, t));
}

TEST_CASE("envelope: a reversal starts the bound's travel again: a whole bound in reverse before it trips") {
    // forward at 100 permille to 50 ms before the bound trips, then reverse: the travel starts again
    // from 0 (a wheel can rock within a slot), so the reverse drive needs as long as a drive from
    // standstill; a reversal that kept the forward travel would trip within the reverse drive's start
    const uint32_t first = first_bound_trip_ms(100);
    REQUIRE(first > 200);
    for (int16_t way = 1; way >= -1; way = static_cast<int16_t>(way - 2)) {   // forward first, then reverse first
        CAPTURE(way);
        const int16_t d = static_cast<int16_t>(100 * way);
        Envelope r(L);
        r.boot(0);
        r.encoder(0, 0);
        uint32_t t = 1;
        for (; t < first - 50; ++t) { REQUIRE_FALSE(r.stalled(d, t)); }
        const uint32_t reversed = t;
        bool tripped = false;
        for (; t < reversed + first - 100 && !tripped; ++t) { tripped = r.stalled(static_cast<int16_t>(-d), t); }
        CHECK_FALSE(tripped);
        // and the new direction's own bound still trips, about a standstill bound after the reversal
        for (; t < reversed + first + 200 && !tripped; ++t) { tripped = r.stalled(static_cast<int16_t>(-d), t); }
        CHECK(tripped);
    }
}

namespace {
// A silent encoder (its count never changes) under a duty profile: the first ms the envelope says
// stalled (0: never within `ms`).
template <typename Duty>
uint32_t silent_trip(Duty duty, uint32_t ms) {
    Envelope e(L);
    e.boot(0);
    e.encoder(0, 0);
    for (uint32_t t = 1; t <= ms; ++t) {
        e.encoder(0, t);
        if (e.stalled(duty(t), t)) { return t; }
    }
    return 0;
}

// The weakest platform the bound stands for, from standstill under a constant duty, integrated
// in small steps: the motor's first-order lag, the least drive per duty, the most slowing (rolling,
// drag, back-EMF). The ms at which it has covered 3 ticks.
double weakest_three_ticks_ms(int16_t duty) {
    const double dt = 0.01;   // ms
    const double due_mm = 3.0 * L.um_per_tick / 1000.0;
    double v = 0.0, x = 0.0;  // mm/s, mm
    for (double t = 0.0; t < 20000.0; t += dt) {
        const double lagged = duty * (1.0 - std::exp(-t / L.motor_lag_ms));
        const double a = L.min_drive_accel_mm_s2 * lagged / 1000.0 - L.resist_decel_mm_s2 -
                         v * L.motor_slowing_per_ks / 1000.0;
        const double v1 = v + a * dt / 1000.0 > 0.0 ? v + a * dt / 1000.0 : 0.0;
        x += (v + v1) / 2.0 * dt / 1000.0;
        v = v1;
        if (x >= due_mm) { return t; }
    }
    return 0.0;
}

// A wheel the test moves by hand, driven at `duty`: edges `gaps` ms apart from boot, then `tail` ms
// without one. The first ms the envelope says stalled (0: never).
uint32_t edges_trip(int16_t duty, std::initializer_list<uint32_t> gaps, uint32_t tail) {
    Envelope e(L);
    e.boot(0);
    e.encoder(0, 0);
    uint32_t t = 1, edge = 0;
    int32_t ticks = 0;
    for (uint32_t g : gaps) {
        edge += g;
        for (; t <= edge; ++t) {
            if (t == edge) { e.encoder(++ticks, t); }
            if (e.stalled(duty, t)) { return t; }
        }
    }
    for (; t <= edge + tail; ++t) {
        if (e.stalled(duty, t)) { return t; }
    }
    return 0;
}

// A wheel rolling at v0 mm/s under `duty` that slows at `share` of the most the bound allows under
// that duty (rolling, drag, back-EMF less the least drive) until it stops, and stands, the duty held
// for `ms`; a live encoder. The first ms the envelope says stalled (0: never); `stopped` when it stood.
uint32_t slowing_trip(int16_t duty, double v0, double share, uint32_t ms, uint32_t* stopped) {
    Envelope e(L);
    e.boot(0);
    e.encoder(0, 0);
    double v = v0, x = 0.0;
    *stopped = 0;
    for (uint32_t t = 1; t <= ms; ++t) {
        const double most = L.resist_decel_mm_s2 + v * L.motor_slowing_per_ks / 1000.0 -
                            L.min_drive_accel_mm_s2 * duty / 1000.0;
        v -= share * most / 1000.0;
        if (v <= 0.0) {
            v = 0.0;
            if (!*stopped) { *stopped = t; }
        }
        x += v / 1000.0;
        e.encoder(static_cast<int32_t>(x * 1000.0 / L.um_per_tick), t);
        if (e.stalled(duty, t)) { return t; }
    }
    return 0;
}
}  // namespace

TEST_CASE("envelope: a silent encoder under a low duty is flagged when the weakest platform has covered 3 ticks") {
    // the bound's travel is the mean of each step's two speeds: a silent wheel is flagged by the time
    // the weakest drive from standstill covers 3 ticks, not later (below the stall level only the bound
    // can flag it)
    // (nearer the bound's dead band the mm/s the travel is summed in round it later still)
    for (int16_t duty : {100, 150, 200}) {
        CAPTURE(duty);
        REQUIRE(duty <= static_cast<int16_t>(L.stall_permille));
        const double model = weakest_three_ticks_ms(duty);
        REQUIRE(model > 200.0);
        const uint32_t trip = silent_trip([duty](uint32_t) { return duty; }, 10000);
        CHECK(trip >= model * 0.97);
        CHECK(trip <= model * 1.03);
        const uint32_t back = silent_trip([duty](uint32_t) { return static_cast<int16_t>(-duty); }, 10000);
        CHECK(back == trip);   // reverse: the same bound
    }
}

TEST_CASE("envelope: the bound's direction: a coast keeps its travel, a reversal starts it from standstill") {
    // a silent encoder driven at 100 permille to 50 ms before the bound would flag it, then one of:
    // a 20 ms coast and on in the same direction (the travel covered since the edge still counts: it
    // trips soon after), a coast and the other way, or a reversal at once (the wheel may have rocked
    // in a slot: a whole bound from standstill), or 20 ms at 1 permille (that is drive: the bound goes on)
    const uint32_t whole = silent_trip([](uint32_t) { return static_cast<int16_t>(100); }, 5000);
    REQUIRE(whole > 500);
    const uint32_t T = whole - 50;
    for (int16_t way : {1, -1}) {
        CAPTURE(way);
        const int16_t d = static_cast<int16_t>(100 * way);
        const int16_t back = static_cast<int16_t>(-d);
        const uint32_t same = silent_trip([=](uint32_t t) -> int16_t { return t <= T ? d : t <= T + 20 ? 0 : d; }, 6000);
        REQUIRE(same > T + 20);
        CHECK(same - (T + 20) < whole / 2);
        const uint32_t other = silent_trip([=](uint32_t t) -> int16_t { return t <= T ? d : t <= T + 20 ? 0 : back; }, 6000);
        REQUIRE(other > T + 20);
        CHECK(other - (T + 20) + 2 >= whole);
        CHECK(other - (T + 20) <= whole + 2);
        const uint32_t reversed = silent_trip([=](uint32_t t) -> int16_t { return t <= T ? d : back; }, 6000);
        REQUIRE(reversed > T);
        CHECK(reversed - T + 2 >= whole);
        CHECK(reversed - T <= whole + 2);
        const int16_t least = static_cast<int16_t>(way);
        const uint32_t low = silent_trip([=](uint32_t t) -> int16_t { return t <= T ? d : t <= T + 20 ? least : d; }, 6000);
        CHECK(low > T);
        CHECK(low <= whole + 20);   // at most the 1-permille stretch later than without it
    }
}

TEST_CASE("envelope: a rebooted board's motion bound, or one built over any memory, is a power-on one") {
    // the bound's lagged duty starts from 0 at power-on: after a drive at full duty and a reboot, or
    // over stale memory, a silent encoder is flagged when a fresh board flags it, not sooner
    for (int16_t duty : {100, 1000}) {
        CAPTURE(duty);
        const uint32_t fresh = silent_trip([duty](uint32_t) { return duty; }, 10000);
        REQUIRE(fresh > 0);
        Envelope e(L);
        e.boot(0);
        e.encoder(0, 0);
        for (uint32_t t = 1; t <= 150; ++t) {
            e.encoder(0, t);
            REQUIRE_FALSE(e.stalled(1000, t));
        }
        const uint32_t T = 200;
        e.boot(T);
        e.encoder(0, T);
        uint32_t after = 0;
        for (uint32_t t = T + 1; t < T + 10000 && !after; ++t) {
            e.encoder(0, t);
            if (e.stalled(duty, t)) { after = t - T; }
        }
        CHECK(after == fresh);
        for (unsigned fill : {0x00u, 0x5Au, 0xFFu}) {
            CAPTURE(fill);
            alignas(Envelope) unsigned char eb[sizeof(Envelope)];
            for (unsigned char& b : eb) { b = static_cast<unsigned char>(fill); }
            Envelope* p = new (eb) Envelope(L);
            p->encoder(0, 0);
            uint32_t first = 0;
            for (uint32_t t = 1; t < 10000 && !first; ++t) {
                p->encoder(0, t);
                if (p->stalled(duty, t)) { first = t; }
            }
            CHECK(first == fresh);
            p->~Envelope();
        }
    }
}

TEST_CASE("envelope: a duty that falls pulls the bound's push down at once: the wheel at the lower duty is live") {
    // 3 s at 800 permille, then the platform's wheel slows to its steady crawl at 30 or 50 permille
    // (a tick every ~0.2 s or less, then none: the car stands); a bound that kept the 800 permille push
    // would run ahead of it and flag the live wheel silent
    for (int16_t low : {30, 50}) {
        CAPTURE(low);
        CHECK(first_stall([low](uint32_t t) -> int16_t { return t < 3000 ? 800 : low; }, 12000) == 0);
    }
}

TEST_CASE("envelope: under a duty below the bound's slowing the bound slows: a wheel that slows to a stop is live") {
    // rolling at 0.3-0.4 m/s under 30 or 50 permille, the wheel slows (at 80-95 % of the most the
    // bound allows) to a stop and stands with the duty held; a bound that held its speed between edges
    // would cover 3 ticks after the last one and flag the standing car's live encoder
    const struct { int16_t duty; double v0, share; } cases[] = {{30, 400.0, 0.8}, {30, 300.0, 0.95}, {50, 300.0, 0.8}};
    for (const auto& c : cases) {
        CAPTURE(c.duty);
        CAPTURE(c.v0);
        uint32_t stopped = 0;
        CHECK(slowing_trip(c.duty, c.v0, c.share, 8000, &stopped) == 0);
        CHECK(stopped > 0);
        CHECK(stopped < 4000);   // it stood for seconds, driven
    }
}

TEST_CASE("envelope: the bound at an edge starts below the measured speed: a wheel slowing under a load is live") {
    // 100 permille, a tick every 200 ms, then one 600 ms later (a load, a slope: it slows between
    // edges); the bound starts from the mean less what the wheel may have slowed by, and covers 3 ticks
    // only after the weakest drive could have from that speed
    CHECK(edges_trip(100, {200, 200, 200, 600}, 100) == 0);
    CHECK(edges_trip(100, {250, 250, 250, 550}, 100) == 0);
    // and a wheel that stops there is still flagged
    CHECK(edges_trip(100, {200, 200, 200}, 3000) != 0);
}

TEST_CASE("motor: host-only (set_envelope(false)) drives without a front and without a stall check") {
    Board b;
    b.m.set_envelope(false);
    b.arm();
    for (uint32_t i = 0; i < 1000; ++i) {
        if (i % 20 == 0) { b.cmd(MODE_DRIVE, 1000); }
        b.step();
    }
    CHECK(b.m.failsafe().armed());
    CHECK(b.m.output().pwm_permille == 1000);
    CHECK(b.m.envelope_rule() == ENV_NONE);
    // and with the envelope: no front since boot = stale, braked
    Board c;
    c.arm();
    c.cmd(MODE_DRIVE, 1000);
    c.step();
    CHECK(c.m.output().brake);
    CHECK(c.m.output().pwm_permille == 0);
    CHECK(c.m.envelope_rule() == ENV_FRONT_STALE);
}

TEST_CASE("motor: the envelope brakes at once and in full, not through the comfort ramp") {
    Board b;
    b.arm();
    b.drive(500, 700, 5);
    REQUIRE(b.m.output().pwm_permille == 700);
    b.m.front(reading(TOO_CLOSE), b.t);
    b.step();
    CHECK(b.m.output().pwm_permille == 0);
    CHECK(b.m.output().brake);
    CHECK(b.m.output().brake_level == MotorLogic::FULL_BRAKE);
    CHECK(b.m.envelope_rule() == ENV_STOPPING_DISTANCE);
    CHECK(b.m.envelope_gap_mm() == 0);
    CHECK(b.m.failsafe().armed());  // a clip, not a failsafe
}

TEST_CASE("motor: the host's brake passes unclipped; a softer one becomes full when the envelope brakes") {
    Board b;
    b.arm();
    b.drive(300, 500, 5);
    b.m.front(reading(TOO_CLOSE), b.t);
    b.cmd(MODE_BRAKE, 0, MotorLogic::FULL_BRAKE);
    b.step();
    CHECK(b.m.output().brake_level == MotorLogic::FULL_BRAKE);
    CHECK(b.m.envelope_rule() == ENV_NONE);
    b.step(20);
    b.cmd(MODE_BRAKE, 0, 100);
    b.step();
    CHECK(b.m.output().brake_level == MotorLogic::FULL_BRAKE);
    CHECK(b.m.envelope_rule() == ENV_STOPPING_DISTANCE);
}

TEST_CASE("motor: the throttle cap and creep limit apply at once, whatever the ramp") {
    Board b;
    b.arm();
    b.drive(400, 1000, 5);
    CHECK(b.m.output().pwm_permille == L.throttle_cap_permille);
    CHECK(b.m.envelope_rule() == ENV_THROTTLE_CAP);
    // the front stops hearing echoes: creep after EEEC_NO_ECHO_CREEP_MS, at once
    b.drive(L.no_echo_creep_ms, 1000, 5, NO_TARGET);
    b.drive(120, 1000, 5, NO_TARGET);
    CHECK(b.m.envelope_rule() == ENV_CREEP);
    CHECK(b.m.output().pwm_permille <= L.creep_permille);
}

TEST_CASE("motor: the reported rule stays EEEC_ENVELOPE_REPORT_MS after the clip ends") {
    Board b;
    b.arm();
    b.drive(200, static_cast<int16_t>(L.throttle_cap_permille + 50), 5);
    REQUIRE(b.m.envelope_rule() == ENV_THROTTLE_CAP);
    const uint32_t last = b.t - 1;
    b.cmd(MODE_DRIVE, 300);
    while (b.t < last + params().report_hold_ms) {
        b.m.front(reading(OUT_OF_RANGE), b.t);
        b.step();
    }
    CHECK(b.m.envelope_rule() == ENV_THROTTLE_CAP);  // at last + 199
    b.m.front(reading(OUT_OF_RANGE), b.t);
    b.step();
    CHECK(b.m.envelope_rule() == ENV_NONE);
}

TEST_CASE("motor: a command whose seq is not newer is refused; u16 wrap-around") {
    Board b;
    b.arm();
    b.drive(100, 300, 5);
    const uint16_t s = b.seq;
    b.t += 20;
    CHECK(b.cmd_seq(s, MODE_DRIVE, 500) == CMD_REFUSED_STALE);
    CHECK(b.m.last_command_seq() == s);
    CHECK(b.cmd_seq(static_cast<uint16_t>(s - 1), MODE_DRIVE, 500) == CMD_REFUSED_STALE);
    CHECK(b.cmd_seq(static_cast<uint16_t>(s + 0x8000u), MODE_DRIVE, 500) == CMD_REFUSED_STALE);
    b.ticks += 4;   // the wheel turns on (a silent one would trip the failsafe, where any seq is taken)
    b.step();
    CHECK(b.m.envelope_rule() == ENV_STALE_COMMAND);
    REQUIRE(b.m.failsafe().armed());
    CHECK(b.cmd_seq(static_cast<uint16_t>(s + 0x7FFFu), MODE_DRIVE, 500) == CMD_APPLIED);
    CHECK(b.m.last_command_seq() == static_cast<uint16_t>(s + 0x7FFFu));
    // across the wrap: 65535 -> 0 is newer
    Board w;
    w.seq = 0xFFFCu;
    w.arm();
    w.drive(100, 300, 5);
    REQUIRE(w.seq < 0x0100u);  // wrapped while driving
    w.t += 20;
    CHECK(w.cmd_seq(0xFFFFu, MODE_DRIVE, 300) == CMD_REFUSED_STALE);
    CHECK(w.cmd_seq(static_cast<uint16_t>(w.seq + 1u), MODE_DRIVE, 300) == CMD_APPLIED);
}

TEST_CASE("motor: what the envelope said while the board was in failsafe holds nothing after the rearm") {
    Board b;
    b.arm();  // no front during the arming: stale, but the board was braked on its own
    b.m.front(reading(OUT_OF_RANGE), b.t);
    b.cmd(MODE_DRIVE, 300);
    b.step();
    CHECK_FALSE(b.m.output().brake);
    CHECK(b.m.output().pwm_permille > 0);
    CHECK(b.m.envelope_rule() == ENV_NONE);
}

TEST_CASE("motor: a refusal is reported EEEC_ENVELOPE_REPORT_MS, not a ms longer") {
    Board b;
    b.arm();
    b.drive(100, 300, 5);
    b.t += 20;
    const uint32_t at = b.t;
    REQUIRE(b.cmd_seq(b.seq, MODE_DRIVE, 300) == CMD_REFUSED_STALE);
    CHECK(b.m.envelope_rule() == ENV_STALE_COMMAND);
    while (b.t < at + params().report_hold_ms) {
        if ((b.t - at) % 20 == 0) { b.cmd(MODE_DRIVE, 300); }
        if ((b.t - at) % 99 == 0) { b.m.front(reading(OUT_OF_RANGE), b.t); }
        b.step();
        if (b.t < at + params().report_hold_ms) { REQUIRE(b.m.envelope_rule() == ENV_STALE_COMMAND); }
    }
    b.m.front(reading(OUT_OF_RANGE), b.t);
    b.step();  // at + hold
    CHECK(b.m.envelope_rule() == ENV_NONE);
}

TEST_CASE("motor: a refusal does not hide a clip rule in force") {
    Board b;
    b.arm();
    b.drive(100, 1000, 5);
    REQUIRE(b.m.envelope_rule() == ENV_THROTTLE_CAP);
    b.t += 5;
    REQUIRE(b.cmd_seq(b.seq, MODE_DRIVE, 1000) == CMD_REFUSED_STALE);
    CHECK(b.m.envelope_rule() == ENV_THROTTLE_CAP);
}

TEST_CASE("motor: a refused drive does not feed the command timeout") {
    Board b;
    b.arm();
    b.drive(100, 300, 5);
    const uint16_t s = b.seq;
    for (int i = 0; i < 20; ++i) {
        b.cmd_seq(s, MODE_DRIVE, 300);
        b.m.front(reading(OUT_OF_RANGE), b.t);
        for (int k = 0; k < 20; ++k) {   // the wheel keeps turning (2 m/s)
            if (k % 5 == 0) { ++b.ticks; }
            b.step();
        }
    }
    CHECK_FALSE(b.m.failsafe().armed());
    CHECK(b.m.failsafe().reason() == FS_COMMAND_TIMEOUT);
}

TEST_CASE("motor: brake and emergency_stop are obeyed whatever their seq; in failsafe any seq is taken") {
    Board b;
    b.arm();
    b.drive(100, 300, 5);
    const uint16_t s = b.seq;
    b.t += 20;
    CHECK(b.cmd_seq(static_cast<uint16_t>(s - 5), MODE_BRAKE) == CMD_APPLIED);
    CHECK(b.m.last_command_seq() == s);  // the newest obeyed stays the reference
    CHECK(b.m.output().pwm_permille == 0);
    CHECK(b.cmd_seq(static_cast<uint16_t>(s - 4), MODE_EMERGENCY_STOP) == CMD_FAILSAFE_ENTERED);
    // a restarted host counts from 1: in failsafe its commands are taken and rearm it
    b.t += 20;
    CHECK(b.cmd_seq(1, MODE_BRAKE) == CMD_APPLIED);
    CHECK(b.m.last_command_seq() == 1);
    b.t += 20;
    CHECK(b.cmd_seq(2, MODE_BRAKE) == CMD_APPLIED);
    b.t += 20;
    CHECK(b.cmd_seq(3, MODE_REARM) == CMD_ARMED);
    b.t += 20;
    CHECK(b.cmd_seq(3, MODE_DRIVE, 100) == CMD_REFUSED_STALE);
    CHECK(b.cmd_seq(4, MODE_DRIVE, 100) == CMD_APPLIED);
}

TEST_CASE("motor: after boot the first command is taken whatever its seq") {
    Board b;
    CHECK(b.cmd_seq(40000, MODE_BRAKE) == CMD_APPLIED);
    CHECK(b.m.last_command_seq() == 40000);
}

TEST_CASE("motor: a drive closer than EEEC_MIN_COMMAND_INTERVAL_MS is refused; at it, taken; wrap-safe") {
    for (uint32_t t0 : {0u, WRAP}) {
        Board b(t0);
        b.arm();
        b.drive(100, 300, 5);
        b.t += 20;
        REQUIRE(b.cmd(MODE_DRIVE, 300) == CMD_APPLIED);
        const uint32_t at = b.t;
        b.t = at + params().min_command_interval_ms - 1;
        CHECK(b.cmd(MODE_DRIVE, 400) == CMD_REFUSED_RATE);
        b.step();
        CHECK(b.m.envelope_rule() == ENV_COMMAND_RATE);
        b.t = at + params().min_command_interval_ms;
        CHECK(b.cmd(MODE_DRIVE, 400) == CMD_APPLIED);
        // a brake never waits
        b.t += 1;
        CHECK(b.cmd(MODE_BRAKE, 0, 255) == CMD_APPLIED);
        CHECK(b.m.output().brake);
    }
}

TEST_CASE("motor: front_age_ms and the gap go to MotorStatus; none since boot is 65535") {
    Board b;
    CHECK(b.m.front_age_ms(b.t) == Envelope::NONE);
    b.step();
    CHECK(b.m.envelope_gap_mm() == Envelope::NONE);
    b.m.front(reading(OK, 2000), b.t);
    b.step(40);
    CHECK(b.m.front_age_ms(b.t) == 40);
    CHECK(b.m.envelope_gap_mm() == 2000 - one_tick_mm());
    CHECK(b.m.front_age_ms(b.t + 70000) == Envelope::NONE - 1);  // saturates below "none"
}

// ---------------------------------------------------------------- power-on, reboot, the encoder's origin

TEST_CASE("envelope: constructed, it is as booted at 0: nothing heard, unknown speed, stale") {
    Envelope e(L);
    CHECK(e.front_age_ms(0) == Envelope::NONE);
    CHECK(e.gap_mm(0) == Envelope::NONE);
    CHECK(e.speed_mm_s(0) == L.speed_cap_mm_s);
    CHECK_FALSE(e.ticked());
    CHECK(e.rule() == ENV_NONE);
    CHECK(e.clip(500, 0, 0).rule == ENV_FRONT_STALE);
}

TEST_CASE("envelope: a reboot is power-on again, whatever it knew before") {
    Envelope e(L);
    e.boot(0);
    e.encoder(0, 0);
    uint32_t t = 0;
    int32_t n = 0;
    for (; t < 500; ++t) {
        if (t % 10 == 0 && t) { e.encoder(++n, t); }
        if (t % 99 == 0) { e.front(reading(OK, 3000), t); }
        e.clip(500, 500, t);
    }
    e.front(reading(TOO_CLOSE), t);
    REQUIRE(e.clip(500, 500, t).rule == ENV_STOPPING_DISTANCE);   // a brake rule, held
    REQUIRE(e.ticked());
    const uint32_t T = t + 10;
    e.boot(T);
    CHECK(e.rule() == ENV_NONE);
    CHECK_FALSE(e.ticked());
    CHECK(e.front_age_ms(T) == Envelope::NONE);
    CHECK(e.gap_mm(T) == Envelope::NONE);
    CHECK(e.speed_mm_s(T) == L.speed_cap_mm_s);   // unknown: a watchdog reset may come while moving
    // the count goes on from where it was: a new origin, not a jump of n ticks
    e.encoder(n, T);
    CHECK(e.speed_mm_s(T + 1) <= L.speed_cap_mm_s);
    // the front answers, nothing within range: the rule held before the reboot is gone
    e.front(reading(OUT_OF_RANGE), T);
    CHECK_FALSE(e.clip(0, 0, T).brake);
    // the wheel ran at 1 m/s before: after the reboot no edge is overdue, only the stall time counts
    bool early = false;
    for (uint32_t u = T; u < T + L.stall_ms; ++u) { early = early || e.stalled(500, u); }
    CHECK_FALSE(early);
}

TEST_CASE("envelope: the first encoder reading sets the origin of the count and of the time") {
    Envelope e(L);
    e.boot(0);
    e.front(reading(OK, 3000), 500);          // an object, before any encoder reading
    e.encoder(5000, 1000);                     // the origin: any count
    CHECK(e.gap_mm(1000) == 3000 - one_tick_mm());
    CHECK(e.speed_mm_s(1000) <= L.speed_cap_mm_s);
    e.encoder(5000, 1050);                     // the same count: no edge
    e.encoder(5001, 1100);                     // the first edge: one tick in the 100 ms since the origin
    CHECK(e.speed_mm_s(1100) >= L.um_per_tick / 100u);
    CHECK(e.speed_mm_s(1100) <= L.um_per_tick / 99u);
    CHECK(e.gap_mm(1100) == 3000 - (2 * L.um_per_tick + 999) / 1000);   // one tick seen, one more allowed
}

TEST_CASE("envelope: a wheel whose count never changes, from any count, stalls at EEEC_STALL_MS") {
    Envelope e(L);
    e.boot(0);
    uint32_t first = 0;
    for (uint32_t t = 0; t < 1000 && !first; ++t) {
        e.encoder(5000, t);
        if (e.stalled(500, t)) { first = t; }
    }
    CHECK(first == L.stall_ms);
}

// ---------------------------------------------------------------- the speed bound at an edge

TEST_CASE("envelope: while the wheel slows, the speed at an edge is the mean over the last 100 ms") {
    Envelope e(L);
    e.boot(0);
    e.encoder(0, 0);
    e.encoder(1, 5);
    e.encoder(2, 100);   // the origin is exactly 100 ms old: still in the window
    CHECK(e.speed_mm_s(100) >= 2u * L.um_per_tick / 99u);
}

TEST_CASE("envelope: an edge may be seen a pass late: the bound takes the interval one ms shorter") {
    Envelope e(L);
    e.boot(0);
    e.encoder(0, 0);
    e.encoder(1, 200);
    e.encoder(2, 210);   // 10 ms seen, 9 ms and a bit at the least
    CHECK(e.speed_mm_s(210) >= L.um_per_tick / 9u);
    Envelope f(L);
    f.boot(0);
    f.encoder(0, 0);
    f.encoder(1, 1);     // seen 1 ms apart: as fast as one tick per ms
    CHECK(f.speed_mm_s(1) >= L.um_per_tick);
}

TEST_CASE("envelope: a count that jumps by more than 65535 ticks is a speed above the cap, under drive too") {
    Envelope e(L);
    e.boot(0);
    e.encoder(0, 0);
    for (uint32_t t = 1; t < 50; ++t) { e.clip(1000, 1000, t); }
    e.encoder(70000, 50);
    CHECK(e.speed_mm_s(50) >= L.speed_cap_mm_s);
}

TEST_CASE("envelope: a coasting wheel's bound is its mean speed: no allowance for a drive that ended") {
    Envelope e(L);
    e.boot(0);
    e.encoder(0, 0);
    int32_t n = 0;
    uint32_t t = 1;
    for (; t < 200; ++t) {
        if (t % 10 == 0) { e.encoder(++n, t); }
        e.clip(1000, 1000, t);
    }
    for (; t <= 1000; ++t) {
        if (t % 20 == 0) { e.encoder(++n, t); }   // 1 tick per 20 ms: 510 mm/s
        e.clip(0, 0, t);
    }
    const uint32_t true_mm_s = L.um_per_tick / 20u;
    CHECK(e.speed_mm_s(1000) >= true_mm_s);
    CHECK(e.speed_mm_s(1000) <= true_mm_s * 11u / 10u);   // no false brakes from a loose bound
    CHECK(e.speed_mm_s(1010) >= true_mm_s);               // between edges: the last edge's bound
}

TEST_CASE("envelope: a duty of 1 permille is drive: the bound of a silent encoder holds and grows") {
    Envelope e(L);
    e.boot(0);
    e.encoder(0, 0);
    e.encoder(1, 10);
    const uint32_t at_edge = e.speed_mm_s(10);
    for (uint32_t t = 11; t <= 2010; ++t) { e.clip(1, 1, t); }
    CHECK(e.speed_mm_s(2010) > at_edge);
}

// ---------------------------------------------------------------- stopping distance and odometry

TEST_CASE("envelope: the stopping distance never falls as the speed rises, at any u32 speed") {
    Envelope e(L);
    uint32_t prev = 0;
    for (uint32_t v : {0u, 1u, 1000u, 3300u, 5000u, 65534u, 65535u, 65536u, 100000u, 0x7FFFFFFFu, 0xFFFFFFFFu}) {
        const uint32_t d = e.stopping_distance_mm(v);
        CHECK(d >= prev);
        prev = d;
    }
    // exactly reaction + braking + margin where a 0.1 % slip would show
    CHECK(e.stopping_distance_mm(5000) == 5000u * L.reaction_ms / 1000u +
                                              (5000u * 5000u + 2u * L.brake_mm_s2 - 1u) / (2u * L.brake_mm_s2) +
                                              L.margin_mm);
}

TEST_CASE("envelope: a braking limit of 0 counts as the weakest brake (1 mm/s^2), never as none") {
    EnvelopeLimits z = L;
    z.brake_mm_s2 = 0;
    Envelope e(z);
    CHECK(e.stopping_distance_mm(1000) == 1000u * z.reaction_ms / 1000u + 500000u + z.margin_mm);
}

TEST_CASE("envelope: the odometry allowance is one tick more than seen, rounded up to the mm") {
    // a tick of 1.000 mm and of 1.001 mm: 1 tick -> 1 mm and 2 mm; 4 ticks -> 4 mm and 5 mm
    const uint32_t ums[] = {1000u, 1001u};
    const uint16_t one[] = {999, 998};
    const uint16_t four[] = {996, 995};
    for (int i = 0; i < 2; ++i) {
        EnvelopeLimits l = L;
        l.um_per_tick = ums[i];
        Envelope e(l);
        e.boot(0);
        e.encoder(0, 0);
        e.front(reading(OK, 1000), 0);
        CHECK(e.gap_mm(0) == one[i]);
        e.encoder(3, 10);
        CHECK(e.gap_mm(10) == four[i]);
    }
}

// ---------------------------------------------------------------- front, standstill, rules

TEST_CASE("envelope: a front that stops answering stays stale however many readings it loses") {
    Still s;
    s.e.front(reading(OUT_OF_RANGE), s.t);
    uint32_t t = s.t;
    for (int i = 0; i < 300; ++i) {   // one front ping every 99 ms: 300 lost echoes in a row
        t += 99;
        s.e.front(reading(NO_ECHO), t);
    }
    CHECK(s.e.front_age_ms(t) == t - s.t);   // the last answer was the echo before them
    CHECK(s.e.clip(500, 0, t).rule == ENV_FRONT_STALE);
}

TEST_CASE("envelope: the front age saturates at 65534: 65535 means none since boot") {
    Still s;
    s.e.front(reading(OUT_OF_RANGE), s.t);
    CHECK(s.e.front_age_ms(s.t + 65534u) == 65534u);
    CHECK(s.e.front_age_ms(s.t + 65535u) == 65534u);
    CHECK(s.e.front_age_ms(s.t + 1000000u) == 65534u);
}

TEST_CASE("envelope: standstill is under one tick in a quarter second: front stale at that edge") {
    // not driven, the bound falls as um_per_tick / (time since the last edge)
    const uint32_t still = L.um_per_tick * 4u / 1000u;
    const uint32_t since0 = L.um_per_tick / (still + 1u) + 1u;   // the first ms at standstill
    REQUIRE(L.um_per_tick / since0 == still);
    REQUIRE(L.um_per_tick / (since0 - 1u) > still);
    for (uint32_t dt : {since0 - 1u, since0}) {
        Envelope e(L);
        e.boot(0);
        e.encoder(0, 0);
        e.encoder(1, 5);
        e.front(reading(OUT_OF_RANGE), 5);
        const EnvelopeVerdict v = e.clip(0, 0, 5 + dt);   // asked for nothing, the front stale
        CHECK(v.brake == (dt < since0));
    }
}

TEST_CASE("envelope: the gap rules guard forward motion: any forward request or duty, not a reverse at rest") {
    Still base;
    base.e.front(reading(OK, 100), base.t);   // inside the stopping distance even at rest
    const uint32_t t = base.t;
    struct Case { int16_t request; int16_t applied; bool brake; };
    const Case cases[] = {{0, 0, false}, {-100, 0, false}, {-100, -100, false}, {1, 0, true}, {0, 1, true}};
    for (const Case& c : cases) {
        Still s = base;
        const EnvelopeVerdict v = s.e.clip(c.request, c.applied, t);
        CHECK(v.brake == c.brake);
        if (c.brake) { CHECK(v.rule == ENV_STOPPING_DISTANCE); }
    }
}

TEST_CASE("envelope: at exactly creep speed a reverse request backs away, cut to 0 by the creep rule") {
    const uint32_t since = L.um_per_tick / L.creep_mm_s;
    REQUIRE(L.um_per_tick / since == L.creep_mm_s);
    Envelope e(L);
    e.boot(0);
    e.encoder(0, 0);
    e.encoder(1, 5);                              // an edge, then the bound falls to creep speed
    e.front(reading(OK, 100), 5 + since);
    REQUIRE(e.speed_mm_s(5 + since) == L.creep_mm_s);
    const EnvelopeVerdict v = e.clip(-100, 0, 5 + since);
    CHECK_FALSE(v.brake);                         // not forward: 300 mm/s is not above creep
    CHECK(v.rule == ENV_CREEP);
    CHECK(v.limit_permille == 0);                 // at creep speed: no more throttle
}

TEST_CASE("envelope: the speed cap is reported for any request above 0, not for 0") {
    Cruise c;
    c.run(1000, 3200, 800, 800);
    REQUIRE(c.e.speed_mm_s(c.t) >= L.speed_cap_mm_s);
    CHECK(c.e.clip(1, 800, c.t).rule == ENV_SPEED_CAP);
    const EnvelopeVerdict v = c.e.clip(0, 800, c.t);
    CHECK(v.rule == ENV_NONE);
    CHECK(v.limit_permille == 0);
}

TEST_CASE("envelope: rule() follows the verdicts; a released hold does not come back when the clock wraps") {
    Still s;
    s.e.front(reading(TOO_CLOSE), s.t);
    const uint32_t t = s.t;
    REQUIRE(s.e.clip(500, 0, t).brake);
    CHECK(s.e.rule() == ENV_STOPPING_DISTANCE);
    s.e.front(reading(OUT_OF_RANGE), t + 1);
    CHECK_FALSE(s.e.clip(500, 0, t + L.release_ms).brake);
    CHECK(s.e.rule() == ENV_NONE);
    s.e.front(reading(OUT_OF_RANGE), t + 5);
    CHECK_FALSE(s.e.clip(500, 0, t + 10u).brake);   // 2^32 + 10 ms after the brake
}

TEST_CASE("envelope: creep when the frame's echo age plus the time since the frame passes the bound, not at it") {
    Still s;
    s.e.front(reading(OUT_OF_RANGE, 0, true, 5000, 0), s.t);   // heard just now
    CHECK(s.e.clip(0, 0, s.t + L.no_echo_creep_ms).limit_permille == L.throttle_cap_permille);
    CHECK(s.e.clip(0, 0, s.t + L.no_echo_creep_ms + 1u).limit_permille == L.creep_permille);
}

// ---------------------------------------------------------------- the envelope in MotorLogic

TEST_CASE("motor: a drive at 0 ramps down at the comfort rate: 0 is not reverse, no creep") {
    Board b;
    b.arm();
    b.drive(500, 800, 5);
    REQUIRE(b.m.output().pwm_permille == 800);
    b.drive(10, 0, 5);
    CHECK(b.m.output().pwm_permille >= 800 - params().ramp_down_permille_per_s * 10 / 1000 - 2);
    CHECK(b.m.envelope_rule() == ENV_NONE);
}

TEST_CASE("motor: a limit that cuts the duty keeps its direction, and the ramp goes on from the cut") {
    Board b;
    b.arm();
    b.drive(600, 250, 100);      // slow: one tick per 100 ms, below creep speed
    REQUIRE(b.m.output().pwm_permille == 250);
    b.drive(1, 250, 100);        // an edge now
    // a range shorter than the stopping distance at the cap: creep, at once
    b.m.front(reading(OUT_OF_RANGE, 0, true, 1000, 0), b.t);
    b.step();
    CHECK(b.m.envelope_rule() == ENV_CREEP);
    CHECK(b.m.applied() == static_cast<int16_t>(L.creep_permille));   // forward, cut to creep
    CHECK_FALSE(b.m.output().reverse);
    b.m.front(reading(OUT_OF_RANGE), b.t);
    b.step();
    // from the cut at the comfort rate (10000 permille/s), not back to the old duty at once
    CHECK(b.m.output().pwm_permille <= L.creep_permille + params().ramp_up_permille_per_s / 1000 + 1);
}

TEST_CASE("motor: a host's brake command does not release the envelope's brake") {
    Board b;
    b.arm();
    b.drive(300, 500, 5);
    b.m.front(reading(TOO_CLOSE), b.t);
    b.step();
    REQUIRE(b.m.output().brake_level == MotorLogic::FULL_BRAKE);
    b.cmd(MODE_BRAKE, 0, 0);     // coast, please: the sketch writes the pins now
    CHECK(b.m.output().brake);
    CHECK(b.m.output().brake_level == MotorLogic::FULL_BRAKE);
    b.step();
    CHECK(b.m.output().brake);
}

TEST_CASE("motor: a reboot forgets the front and the gap") {
    Board b;
    b.arm();
    b.drive(300, 500, 5, OK, 3000);
    REQUIRE(b.m.front_age_ms(b.t) != Envelope::NONE);
    REQUIRE(b.m.envelope_gap_mm() != Envelope::NONE);
    b.m.boot(b.t, FS_WATCHDOG_RESET);
    CHECK(b.m.front_age_ms(b.t) == Envelope::NONE);
    CHECK(b.m.envelope_gap_mm() == Envelope::NONE);
}

TEST_CASE("envelope: ticked() after the first edge, not after the origin; set_limits() takes the new limits") {
    Envelope e(L);
    e.boot(0);
    e.encoder(7, 0);
    CHECK_FALSE(e.ticked());
    e.encoder(8, 10);
    CHECK(e.ticked());
    EnvelopeLimits wide = L;
    wide.margin_mm = static_cast<uint16_t>(L.margin_mm + 100u);
    e.set_limits(wide);
    CHECK(e.limits().margin_mm == wide.margin_mm);
    CHECK(e.stopping_distance_mm(0) == wide.margin_mm);
}

TEST_CASE("envelope: the vanish edge is what the speed cap opens over one front interval and the lag, in whole mm") {
    EnvelopeLimits l = L;
    l.speed_cap_mm_s = 3996;
    l.front_stale_ms = 150;
    l.median_lag_ms = 100;
    CHECK(vanish_leave_mm(l) == 999u);   // 3996 mm/s x 0.25 s = 999 mm
}

TEST_CASE("envelope and motor logic: constructed over any memory, they start at power-on") {
    alignas(Envelope) unsigned char eb[sizeof(Envelope)];
    for (unsigned char& b : eb) { b = 0x5A; }
    Envelope* e = new (eb) Envelope(L);
    CHECK(e->front_age_ms(0) == Envelope::NONE);
    CHECK(e->gap_mm(0) == Envelope::NONE);
    CHECK(e->speed_mm_s(0) == L.speed_cap_mm_s);
    CHECK_FALSE(e->ticked());
    CHECK(e->clip(500, 0, 0).brake);
    e->~Envelope();
    alignas(MotorLogic) unsigned char mb[sizeof(MotorLogic)];
    for (unsigned char& b : mb) { b = 0x5A; }
    MotorLogic* m = new (mb) MotorLogic(params(), L);
    CHECK(m->mode() == MODE_REARM);
    CHECK(m->output().pwm_permille == 0);
    CHECK_FALSE(m->output().reverse);
    CHECK(m->output().brake);
    CHECK(m->output().brake_level == MotorLogic::FULL_BRAKE);
    CHECK(m->step(1).brake);
    m->~MotorLogic();
}

TEST_CASE("motor: a brake command's throttle field is no request to move: the envelope says nothing at rest") {
    Board b;
    b.arm();
    for (int i = 0; i < 30; ++i) {   // 600 ms of brake commands that carry a throttle, no front ever
        b.cmd(MODE_BRAKE, 500, 0);
        b.step(20);
    }
    CHECK(b.m.envelope_rule() == ENV_NONE);
    CHECK(b.m.output().pwm_permille == 0);
}

TEST_CASE("motor: the target reported is the request after the envelope's limit, both ways") {
    Board b;
    b.arm();
    b.drive(300, 1000, 5);
    CHECK(b.m.target() == static_cast<int16_t>(L.throttle_cap_permille));
    Board r;
    r.arm();
    r.drive(50, -1000, 0);                        // reverse from rest: creep (no sensor behind)
    CHECK(r.m.target() == -static_cast<int16_t>(L.creep_permille));
}

TEST_CASE("envelope: a side frame brings in a front measurement whose own frame was lost, as older") {
    // the thalamus repeats the newest front measurement in every frame with its age (trigger time =
    // arrival less age): one lost frame (1 % of bytes corrupted loses a quarter of them) must not
    // look like a stale front; the same measurement twice is one measurement
    Still s;
    s.e.front(reading(OUT_OF_RANGE, 0, true, 5000, 0, 25), s.t);           // trigger s.t - 25
    s.e.front(reading(OUT_OF_RANGE, 0, false, 5000, 0, 58), s.t + 33);     // the same one again
    CHECK(s.e.front_age_ms(s.t + 33) == 33);
    // the next front frame (trigger s.t + 75) is lost; the side frame after it carries it, 40 ms old
    s.e.front(reading(OUT_OF_RANGE, 0, false, 5000, 0, 40), s.t + 115);
    CHECK(s.e.front_age_ms(s.t + 115) == 40);                 // taken at its trigger time: older
    CHECK(s.e.clip(500, 0, s.t + 75 + L.front_stale_ms).rule == ENV_NONE);
    CHECK(s.e.clip(500, 0, s.t + 75 + L.front_stale_ms + 1).rule == ENV_FRONT_STALE);
    // without that side frame the front would have been stale 150 ms after the first one
    Still n;
    n.e.front(reading(OUT_OF_RANGE, 0, true, 5000, 0, 25), n.t);
    n.e.front(reading(OUT_OF_RANGE, 0, false, 5000, 0, 58), n.t + 33);
    CHECK(n.e.clip(500, 0, n.t + L.front_stale_ms + 1).rule == ENV_FRONT_STALE);
    // a lost frame's echo: the gap is what it was less what the ego may have closed since
    Cruise c;
    c.run(300, 1000, 100, 100);                               // 1 m/s, front answering (t 298)
    const uint32_t v = c.e.speed_mm_s(c.t + 40);
    c.e.front(reading(OK, 3000, false, 5000, 0, 10), c.t + 40);   // trigger c.t + 30: news
    const uint32_t closed = v * 10u / 1000u + 1u;
    CHECK(closed > 1u);
    const uint16_t gap = c.e.gap_mm(c.t + 40);
    CHECK(gap == 3000u - closed - one_tick_mm());
    // the same measurement in the next frame changes nothing
    c.e.front(reading(OK, 2000, false, 5000, 0, 43), c.t + 73);
    CHECK(c.e.gap_mm(c.t + 73) == gap);
}

TEST_CASE("envelope: a duplicated fresh frame is one measurement") {
    Still s;
    s.e.front(reading(OUT_OF_RANGE, 0, true, 5000, 0, 25), s.t);
    s.e.front(reading(NO_TARGET, 0, true, 5000, 0, 30), s.t + 100);   // nothing heard: an answer
    s.e.front(reading(NO_ECHO, 0, true, 5000, 0, 30), s.t + 100);     // same trigger, other status: news
    CHECK(s.e.clip(500, 0, s.t + 100).rule == ENV_FRONT_STALE);
    s.e.front(reading(NO_ECHO, 0, true, 5000, 0, 30), s.t + 101);     // the same frame again: no news
    s.e.front(reading(OUT_OF_RANGE, 0, true, 5000, 0, 25), s.t + 200);
    CHECK(s.e.front_age_ms(s.t + 200) == 0);
    CHECK_FALSE(s.e.clip(500, 0, s.t + 200 + L.release_ms).brake);
}

TEST_CASE("envelope: a frame with no front measurement since the thalamus booted is no measurement") {
    Still s;
    s.e.front(reading(OUT_OF_RANGE, 0, true, 5000, 0, Envelope::NONE), s.t);
    CHECK(s.e.front_age_ms(s.t) == Envelope::NONE);
    CHECK(s.e.clip(500, 0, s.t).rule == ENV_FRONT_STALE);
}

TEST_CASE("envelope: trigger times across the u32 millisecond wrap") {
    Still s(WRAP - 20000u);                 // s.t = WRAP, 256 ms before the clock wraps
    s.e.front(reading(OUT_OF_RANGE, 0, true, 5000, 0, 20), s.t + 30u);
    s.e.front(reading(OUT_OF_RANGE, 0, false, 5000, 0, 20), s.t + 300u);  // past the wrap, newer
    CHECK(s.e.front_age_ms(s.t + 300u) == 20);
    // an older trigger than the newest (a late frame) is not news
    s.e.front(reading(OUT_OF_RANGE, 0, false, 5000, 0, 200), s.t + 310u);
    CHECK(s.e.front_age_ms(s.t + 310u) == 30);
}

TEST_CASE("envelope: a repeated front measurement is news only when its trigger is over 20 ms newer, within half the clock") {
    // trigger = arrival less the age; the last one taken was at s.t
    struct Case { uint32_t ahead; bool news; };
    const Case cases[] = {{20u, false}, {21u, true}, {0x7FFFFFFFu, true}, {0x80000000u, false}};
    for (const Case& c : cases) {
        Still s;
        s.e.front(reading(OUT_OF_RANGE, 0, true, 5000, 0, 0), s.t);       // trigger s.t
        const uint32_t now = s.t + c.ahead + 10u;
        s.e.front(reading(OUT_OF_RANGE, 0, false, 5000, 0, 10), now);     // trigger s.t + ahead
        if (c.news) {
            CHECK(s.e.front_age_ms(now) == 10);
        } else {
            CHECK(s.e.front_age_ms(now) != 10);
        }
    }
}

TEST_CASE("envelope: after an edge the stall time starts at the edge: EEEC_STALL_MS later, not a ms sooner") {
    Envelope e(L);
    e.boot(0);
    uint32_t first = 0;
    for (uint32_t t = 0; t < 1000 && !first; ++t) {
        e.encoder(t < 10 ? 0 : 1, t);   // one edge at 10 ms, then nothing
        if (e.stalled(500, t) && t >= 10) { first = t; }
    }
    CHECK(first == 10 + L.stall_ms);
}

TEST_CASE("envelope: after a reboot the first frame's front measurement counts, even one taken just before it") {
    Envelope e(L);
    e.boot(0);
    e.front(reading(OUT_OF_RANGE), 500);
    e.boot(1000);
    e.front(reading(OUT_OF_RANGE, 0, false, 5000, 0, 50), 1010);   // triggered at 960
    CHECK(e.front_age_ms(1010) == 50);
}

TEST_CASE("envelope: the speed window reads back only edges seen since boot, not the empty ring") {
    Envelope e(L);
    e.boot(950);                 // the ring starts empty, stamped 950
    e.encoder(5000, 1000);       // the origin
    e.encoder(5001, 1010);
    e.encoder(5002, 1020);       // two ticks in 20 ms since the origin: ~1 m/s, never 5002 ticks
    CHECK(e.speed_mm_s(1020) >= 2u * L.um_per_tick / 20u);
    CHECK(e.speed_mm_s(1020) <= 2u * L.um_per_tick / 19u);
}

TEST_CASE("envelope: the silent-encoder check starts at a lower bound of 500 mm/s, not above it") {
    EnvelopeLimits l = without_motion_bound();
    l.um_per_tick = 5000;        // 5 mm a tick, and no braking allowance: the bound is the mean
    l.brake_mm_s2 = 0;
    Envelope e(l);
    e.boot(0);
    uint32_t first = 0;
    for (uint32_t t = 0; t < 1000 && !first; ++t) {
        e.encoder(t < 5 ? 0 : (t < 14 ? 1 : 2), t);   // edges at 5 and 14: 5 mm in 10 ms -> 500 mm/s
        if (e.stalled(500, t) && t >= 14) { first = t; }
    }
    // 3 ticks at 500 mm/s = 30 ms, + 1 ms of slack: overdue 32 ms after the edge
    CHECK(first == 14 + 32);
}

TEST_CASE("envelope: a fresh frame that repeats the last measurement within 20 ms is one measurement") {
    // out_of_range (no distance) and ok with a distance: the same status and distance again
    struct Case { uint8_t status; uint16_t mm; };
    const Case cases[] = {{OUT_OF_RANGE, 0}, {OK, 3000}};
    for (const Case& c : cases) {
        for (uint32_t dt : {5u, 20u, 21u}) {
            Still s;
            s.e.front(reading(c.status, c.mm), s.t);
            s.e.front(reading(c.status, c.mm), s.t + dt);   // fresh, age 0: trigger dt later
            CHECK(s.e.front_age_ms(s.t + dt) == (dt <= 20u ? dt : 0u));
        }
    }
}

// ---- a frozen front reading (EEEC_FROZEN_PINGS)

namespace {
// `n` front measurements 100 ms apart, all ok at `mm`, the wheel 10 ticks on before each one after
// the first; returns the count then
int32_t same_readings(Still& s, uint8_t n, uint16_t mm, int32_t ticks = 0) {
    for (uint8_t i = 0; i < n; ++i) {
        if (i > 0) {
            ticks += 10;
            s.t += 100;
            s.e.encoder(ticks, s.t);
        }
        s.e.front(reading(OK, mm), s.t);
    }
    return ticks;
}
const uint32_t TEN_TICKS_MM = (10u * L.um_per_tick + 999u) / 1000u;  // 103: travelled 10 ticks, rounded up
}  // namespace

TEST_CASE("envelope: EEEC_FROZEN_PINGS is 4, the daemon's frozen_pings (test_safe_settings)") {
    CHECK(L.frozen_pings == EEEC_FROZEN_PINGS);
    CHECK(EEEC_FROZEN_PINGS == 4);
}

TEST_CASE("envelope: the same mm over EEEC_FROZEN_PINGS measurements is dead-reckoned from the first, not one fewer") {
    const uint16_t mm = 3000;
    {
        Still s;
        same_readings(s, static_cast<uint8_t>(L.frozen_pings - 1), mm);
        // one fewer: the newest reading is the gap (one tick of allowance)
        CHECK(s.e.gap_mm(s.t) == mm - one_tick_mm());
    }
    Still s;
    const int32_t ticks = same_readings(s, L.frozen_pings, mm);
    // the car travelled since the first of them: the gap is the first's less all of that
    const uint32_t travelled = ((static_cast<uint32_t>(ticks) + 1u) * L.um_per_tick + 999u) / 1000u;
    CHECK(s.e.gap_mm(s.t) == mm - travelled);
    // and it is no longer trusted: a vanished object (the rule says so when it brakes)
    s.e.encoder(ticks + 10, s.t + 1);
    s.e.front(reading(OK, mm), s.t + 100);
    CHECK(s.e.gap_mm(s.t + 100) == mm - (((static_cast<uint32_t>(ticks) + 11u) * L.um_per_tick + 999u) / 1000u));
}

TEST_CASE("envelope: a frozen reading stops trusting when the value moves by one mm, or after any other status") {
    for (int variant = 0; variant < 3; ++variant) {
        Still s;
        int32_t ticks = same_readings(s, static_cast<uint8_t>(L.frozen_pings - 1), 2000);
        ticks += 10;
        s.t += 100;
        s.e.encoder(ticks, s.t);
        if (variant == 0) {
            s.e.front(reading(OK, 2001), s.t);  // a new value: the count starts again
        } else if (variant == 1) {
            s.e.front(reading(TOO_CLOSE), s.t);
            s.t += 100;
            s.e.front(reading(OK, 2000), s.t);  // too_close between: not the same run
        } else {
            s.e.front(reading(OUT_OF_RANGE), s.t);
            s.t += 100;
            s.e.front(reading(OK, 2000), s.t);  // beyond range between: not the same run
        }
        for (uint8_t i = 0; i + 2 < L.frozen_pings; ++i) {
            s.t += 100;
            s.e.front(reading(OK, variant == 0 ? 2001 : 2000), s.t);
        }
        // frozen_pings - 1 of the new run: the newest reading is the gap
        CHECK(s.e.gap_mm(s.t) == (variant == 0 ? 2001 : 2000) - one_tick_mm());
    }
}

TEST_CASE("envelope: a front frozen at a plausible gap while driving brakes before the true stopping distance") {
    // cruising at 2.5 m/s toward a stationary object at 4.5 m whose reading freezes at once
    Envelope e(L);
    uint32_t t = 1000;
    e.boot(t);
    e.encoder(0, t);
    uint64_t um = 0;
    const uint32_t v = 2500;
    const uint32_t start_mm = 4500;
    uint8_t rule = ENV_NONE;
    uint32_t true_gap = start_mm;
    for (uint32_t i = 0; i < 3000 && rule == ENV_NONE; ++i) {
        ++t;
        um += v;
        e.encoder(static_cast<int32_t>(um / L.um_per_tick), t);
        true_gap = start_mm - static_cast<uint32_t>(um / 1000u);
        if (i % 99 == 0) { e.front(reading(OK, static_cast<uint16_t>(start_mm)), t); }
        const EnvelopeVerdict out = e.clip(600, 600, t);
        if (out.brake) { rule = out.rule; }
    }
    CHECK(rule == ENV_OBJECT_VANISHED);
    // the brake comes at the stopping distance of the true gap, not at 0
    CHECK(true_gap >= e.stopping_distance_mm(v) - 150u);
    CHECK(true_gap > 1000u);
}

TEST_CASE("envelope: at rest a repeated reading is the gap it reads: a still scene contradicts nothing") {
    Still s;
    s.repeat_ok(1500);
    CHECK(s.e.gap_mm(s.t) == 1500 - one_tick_mm());
    // a forward request brakes only at the stopping distance, as for any object (not as vanished)
    const EnvelopeVerdict v = s.e.clip(100, 0, s.t);
    CHECK_FALSE(v.brake);
    // one tick of travel during the run makes it a frozen reading
    s.e.encoder(1, s.t + 1);
    s.t += 100;
    s.e.front(reading(OK, 1500), s.t);
    CHECK(s.e.gap_mm(s.t) == 1500 - (2u * L.um_per_tick + 999u) / 1000u);  // from the first: 1 tick + 1
}

namespace {
// travelled_mm() after n ticks since the tracked reading: one tick more, rounded up to the mm
uint32_t allowance_mm(int32_t n) { return ((static_cast<uint32_t>(n) + 1u) * L.um_per_tick + 999u) / 1000u; }
}  // namespace

TEST_CASE("envelope: a reading frozen for 260 pings while the car creeps stays dead-reckoned from the first") {
    // ~26 s of one millimetre value, a tick per ping: the run's count must not wrap back to a
    // trusted reading (a uint8_t count past 255 would take the frozen value as the gap again)
    Still s;
    const uint16_t mm = 3000;
    int32_t ticks = 0;
    s.e.front(reading(OK, mm), s.t);
    uint32_t wrong = 0, first_wrong = 0;
    for (uint32_t i = 1; i < 260; ++i) {
        s.t += 99;
        s.e.encoder(++ticks, s.t);
        s.e.front(reading(OK, mm), s.t);
        if (i + 1 >= L.frozen_pings && s.e.gap_mm(s.t) != mm - allowance_mm(ticks)) {
            if (!wrong) { first_wrong = i; }
            ++wrong;
        }
    }
    CAPTURE(first_wrong);
    CHECK(wrong == 0);
    CHECK(s.e.gap_mm(s.t) == mm - allowance_mm(259));   // 0.35 m left of the 3 m it reads
}

TEST_CASE("envelope: at rest after a drive, a new reading repeated is a still scene: the gap it reads") {
    // a run of readings while the car moves (a leader ahead at the same pace), then the car stops
    // and the front reads a new value again and again: no travel since that run began, nothing
    // contradicts it (a run that kept the encoder count of an earlier one would be 'frozen')
    Still s;
    int32_t ticks = same_readings(s, 2, 2000);
    ticks += 10;
    s.t += 100;
    s.e.encoder(ticks, s.t);
    s.e.front(reading(OK, 1990), s.t);
    s.t += 2000;   // stopped
    s.repeat_ok(1500);
    CHECK(s.e.gap_mm(s.t) == 1500 - one_tick_mm());
    const EnvelopeVerdict v = s.e.clip(100, 0, s.t);
    CHECK_FALSE(v.brake);
    CHECK(v.rule != ENV_OBJECT_VANISHED);
}

TEST_CASE("envelope: after a lost echo or a too_close, the same millimetre again starts a new run") {
    // a run at 2000 mm while moving, the car moves on, one reading that is not a distance, then the
    // car stands and reads 2000 mm again: a new run (at rest: the gap it reads), not the old one
    // dead-reckoned from where it began
    for (uint8_t between : {NO_TARGET, TOO_CLOSE, NO_ECHO}) {
        CAPTURE(static_cast<int>(between));
        Still s;
        int32_t ticks = same_readings(s, 2, 2000);
        ticks += 10;
        s.t += 100;
        s.e.encoder(ticks, s.t);
        s.e.front(reading(between), s.t);
        s.t += 2000;   // stopped
        for (uint8_t i = 0; i < L.frozen_pings + 1u; ++i) {
            s.t += 100;
            s.e.front(reading(OK, 2000), s.t);
        }
        CHECK(s.e.gap_mm(s.t) == 2000 - one_tick_mm());
        s.t += 200;
        s.e.front(reading(OK, 2000), s.t);
        CHECK(s.e.clip(100, 0, s.t).rule != ENV_OBJECT_VANISHED);
    }
}

TEST_CASE("envelope: a frozen run whose first reading came in a side frame is dead-reckoned from that reading's gap") {
    // the first of the run arrives 50 ms old in a side frame (its own frame lost): its gap is the
    // reading less what the car may have closed since (the worst plausible speed x 50 ms); the run
    // is dead-reckoned from that, not from the later fresh readings' millimetre
    Still s;
    int32_t ticks = 0;
    for (int i = 0; i < 5; ++i) {   // moving at 1 m/s
        s.t += 100;
        ticks += 10;
        s.e.encoder(ticks, s.t);
        s.e.front(reading(OUT_OF_RANGE), s.t);
    }
    const uint16_t mm = 3000;
    s.t += 100;
    ticks += 10;
    s.e.encoder(ticks, s.t);
    const uint32_t closed = s.e.speed_mm_s(s.t) * 50u / 1000u + 1u;
    REQUIRE(closed > 40u);
    s.e.front(reading(OK, mm, false, 5000, 0, 50), s.t);
    CHECK(s.e.gap_mm(s.t) == mm - closed - one_tick_mm());
    const int32_t first_ticks = ticks;
    for (uint8_t i = 1; i < L.frozen_pings; ++i) {
        s.t += 100;
        ticks += 10;
        s.e.encoder(ticks, s.t);
        s.e.front(reading(OK, mm), s.t);
    }
    CHECK(s.e.gap_mm(s.t) == mm - closed - allowance_mm(ticks - first_ticks));
}

TEST_CASE("envelope: after a reboot the first echo has no opening speed: a vanish near the edge is judged by the leave edge") {
    // an object tracked before the reboot (its last reading ok); after it, one echo at 4300 mm, the car
    // approaches 20 ticks (0.2 m), the front hears nothing: 4.1 m is too far inside the 5 m range to have
    // left the beam by the next ping, so the object is kept. An opening speed taken from before the
    // reboot would judge the reading's 4.3 m instead and let it go
    Still s;
    s.e.front(reading(OK, 2000), s.t);
    s.t += 100;
    s.e.front(reading(OK, 2000), s.t);
    const uint32_t T = s.t + 50;
    s.e.boot(T);
    s.e.encoder(0, T);
    s.e.front(reading(OK, 4300), T + 100);
    s.e.encoder(20, T + 150);
    s.e.front(reading(NO_TARGET), T + 200);
    REQUIRE(4300 - allowance_mm(20) + leave_mm() <= 5000u);
    REQUIRE(4300 + leave_mm() > 5000u);
    CHECK(s.e.gap_mm(T + 200) == 4300 - allowance_mm(20));
    // the same without the reboot's history: the same verdict
    Envelope f(L);
    f.boot(T);
    f.encoder(0, T);
    f.front(reading(OK, 4300), T + 100);
    f.encoder(20, T + 150);
    f.front(reading(NO_TARGET), T + 200);
    CHECK(f.gap_mm(T + 200) == s.e.gap_mm(T + 200));
}

TEST_CASE("motor: a car braked to a stop, then held to creep (the thalamus rebooted: deaf since power-on), moves off") {
    // liveness on the platform's plant: creep must let the car creep, at any drive the host asks
    // for, and never past creep speed (the bench once showed a car held still by a cut-and-restart
    // cycle: the rule below it, "back only under half of it", is tested on the envelope alone)
    for (uint32_t t0 : {0u, WRAP}) {
      for (int16_t drive : {118, 150, 300}) {   // the speed loop's creep throttle, the board's, more
        CAPTURE(drive);
        Board b(t0);
        b.arm();
        Plant p;
        double vmax = 0.0, x_stop = 0.0;
        for (uint32_t i = 0; i < 7000; ++i) {
            const bool cruising = i < 2000, braking = i >= 2000 && i < 2500;
            if (i % 20 == 0) {
                if (cruising) { b.cmd(MODE_DRIVE, 300); }
                else if (braking) { b.cmd(MODE_BRAKE, 0, 255); }
                else { b.cmd(MODE_DRIVE, drive); }
            }
            if (i == 2500) { x_stop = p.x; REQUIRE(p.v == 0.0); }
            if (i % 33 == 0) {
                // heard far away while cruising; then the thalamus reboots: nothing heard since
                b.m.front(i < 2000 ? reading(OK, 4000, true, 5000, 0) : reading(NO_TARGET, 0, true, 5000, NEVER), b.t);
            }
            const MotorOutput o = b.m.output();
            p.step(o.brake ? 0 : o.pwm_permille, o.brake);
            // the stopped wheel rocks back a tick and forward again, 20 ms apart (as the bench's
            // wheel does as the brake lets go): the speed bound at that edge is a tick in 20 ms
            const int32_t rock = (i >= 2480 && i < 2500) ? -1 : 0;
            b.ticks = p.ticks() + rock;
            b.step();
            if (i > 2500 && p.v > vmax) { vmax = p.v; }
        }
        CHECK(p.x - x_stop > 0.4);                         // 4.5 s at creep: it went somewhere
        CHECK(vmax <= L.creep_mm_s / 1000.0 + 0.05);       // and no faster than creep (+ the lag)
      }
    }
}

TEST_CASE("envelope: held to creep, a drive cut at creep speed comes back only under half of it") {
    // the bench's stopped wheel that rocks a tick (edges 20 ms apart: ~0.5 m/s by the bound), deaf
    // front: the drive is cut, and comes back once the bound is under creep / 2, not at creep
    Envelope e(L);
    e.boot(0);
    e.encoder(0, 0);
    for (int32_t k = 1; k <= 5; ++k) { e.encoder(k, static_cast<uint32_t>(900 + 20 * k)); }
    e.front(reading(NO_TARGET, 0, true, 5000, NEVER), 1000);
    REQUIRE(e.speed_mm_s(1000) >= L.creep_mm_s);
    CHECK(e.clip(150, 0, 1000).limit_permille == 0);
    bool between = false, back = false;
    for (uint32_t t = 1001; t < 1400 && !back; ++t) {
        if (t % 30 == 0) { e.front(reading(NO_TARGET, 0, true, 5000, NEVER), t); }
        const EnvelopeVerdict out = e.clip(150, 0, t);
        const uint32_t v = e.speed_mm_s(t);
        if (v >= L.creep_mm_s / 2u) {
            CHECK(out.limit_permille == 0);
            CHECK(out.rule == ENV_CREEP);
            between = between || v < L.creep_mm_s;
        } else {
            CHECK(out.limit_permille == L.creep_permille);
            back = true;
        }
    }
    CHECK(between);   // the bound passed through [creep / 2, creep) with the drive still cut
    CHECK(back);
    // off creep (an echo heard) the cut is forgotten: creep again starts uncut under creep speed
    Envelope f(L);
    f.boot(0);
    f.encoder(0, 0);
    for (int32_t k = 1; k <= 5; ++k) { f.encoder(k, static_cast<uint32_t>(900 + 20 * k)); }
    f.front(reading(NO_TARGET, 0, true, 5000, NEVER), 1000);
    CHECK(f.clip(150, 0, 1000).limit_permille == 0);
    f.front(reading(OK, 4000, true, 5000, 0), 1010);
    CHECK(f.clip(150, 0, 1010).limit_permille > 0);
    f.front(reading(NO_TARGET, 0, true, 5000, NEVER), 1060);
    const uint32_t v = f.speed_mm_s(1060);
    REQUIRE(v < L.creep_mm_s);
    REQUIRE(v >= L.creep_mm_s / 2u);
    CHECK(f.clip(150, 0, 1060).limit_permille == L.creep_permille);
}
