#include <new>

#include "doctest_include.h"
#include "sonar.h"

using namespace eeec;

namespace {
EchoCapture none() {
    EchoCapture c = {false, false, 0, 0};
    return c;
}
EchoCapture pulse(uint32_t rise, uint32_t fall) {
    EchoCapture c = {true, true, rise, fall};
    return c;
}
EchoCapture open(uint32_t rise) {
    EchoCapture c = {true, false, rise, 0};
    return c;
}
}  // namespace

TEST_CASE("echo time converts to mm at the speed of sound") {
    CHECK(echo_us_to_mm(5831, 343) == 1000);  // 1 m there and back
    CHECK(echo_us_to_mm(0, 343) == 0);
    CHECK(echo_us_to_mm(11662, 343) == 2000);
    CHECK(echo_us_to_mm(5831, 331) == 965);  // colder air, slower sound
    CHECK(mm_to_echo_us(1000, 343) == 5831);
    // round trip is stable to the mm over the whole range
    for (uint32_t mm = 0; mm <= 10000; mm += 7) {
        CHECK(echo_us_to_mm(mm_to_echo_us(mm, 343), 343) == mm);
    }
}

TEST_CASE("classify: a pulse in range is ok with its distance") {
    SonarParams p = default_sonar_params();
    SonarReading r;
    REQUIRE(classify_echo(p, 0, pulse(500, 500 + 5831), 7000, &r));
    CHECK(r.status == SONAR_OK);
    CHECK(r.distance_mm == 1000);
    CHECK(r.echo_us == 5831);
}

TEST_CASE("classify: no rising edge before the timeout is no_echo, never distance 0") {
    SonarParams p = default_sonar_params();
    SonarReading r;
    CHECK_FALSE(classify_echo(p, 0, none(), p.echo_timeout_us - 1, &r));
    REQUIRE(classify_echo(p, 0, none(), p.echo_timeout_us, &r));
    CHECK(r.status == SONAR_NO_ECHO);
    CHECK(r.status != SONAR_OK);
    CHECK(r.echo_us == 0);
}

TEST_CASE("classify: too near is too_close, never a clear road; too far is out_of_range") {
    SonarParams p = default_sonar_params();
    p.max_mm = 4000;
    finish_sonar_params(&p);
    SonarReading r;
    REQUIRE(classify_echo(p, 0, pulse(400, 400 + 58), 1000, &r));  // ~10 mm: inside the 20 mm blind zone
    CHECK(r.status == SONAR_TOO_CLOSE);
    CHECK(r.status != SONAR_OUT_OF_RANGE);
    CHECK(r.distance_mm == 0);
    REQUIRE(classify_echo(p, 0, pulse(400, 401), 1000, &r));   // a 1 us pulse: an object touching
    CHECK(r.status == SONAR_TOO_CLOSE);
    REQUIRE(classify_echo(p, 0, pulse(400, 400 + mm_to_echo_us(20, 343)), 1000, &r));   // the limit: ok
    CHECK(r.status == SONAR_OK);
    CHECK(r.distance_mm == 20);
    REQUIRE(classify_echo(p, 0, pulse(400, 400 + mm_to_echo_us(4100, 343)), 30000, &r));
    CHECK(r.status == SONAR_OUT_OF_RANGE);
    REQUIRE(classify_echo(p, 0, pulse(400, 400 + mm_to_echo_us(4000, 343)), 30000, &r));
    CHECK(r.status == SONAR_OK);
    CHECK(r.distance_mm == 4000);
}

TEST_CASE("classify: a pulse still high at the timeout past the range's round trip is no_target") {
    // the HC-SR04's ~38 ms "heard nothing" pulse: nothing heard, never a clear road
    SonarParams p = default_sonar_params();
    const uint32_t max_us = mm_to_echo_us(p.max_mm, p.sound_speed_mps);
    REQUIRE(p.echo_timeout_us > 450 + max_us);
    SonarReading r;
    // past the round trip but before the timeout: it may still end as an echo heard
    CHECK_FALSE(classify_echo(p, 0, open(450), 450 + max_us + 1, &r));
    CHECK_FALSE(classify_echo(p, 0, open(450), p.echo_timeout_us - 1, &r));
    REQUIRE(classify_echo(p, 0, open(450), p.echo_timeout_us, &r));
    CHECK(r.status == SONAR_NO_TARGET);
    CHECK(r.distance_mm == 0);
    CHECK(r.echo_us == p.echo_timeout_us - 450);
    // the same pulse seen by a late poll after it fell at 38 ms: the line was high at the
    // timeout, so still no_target (never out_of_range, never a distance)
    REQUIRE(classify_echo(p, 0, pulse(450, 450 + 38000), 40000, &r));
    CHECK(r.status == SONAR_NO_TARGET);
    CHECK(r.echo_us == p.echo_timeout_us - 450);
}

TEST_CASE("classify: a pulse that ends beyond max range before the timeout is out_of_range (an echo heard)") {
    SonarParams p = default_sonar_params();
    const uint32_t max_us = mm_to_echo_us(p.max_mm, p.sound_speed_mps);
    SonarReading r;
    const uint32_t fall = 450 + max_us + 1;
    REQUIRE(fall < p.echo_timeout_us);
    CHECK_FALSE(classify_echo(p, 0, open(450), fall, &r));
    REQUIRE(classify_echo(p, 0, pulse(450, fall), fall, &r));
    CHECK(r.status == SONAR_OUT_OF_RANGE);
    CHECK(r.distance_mm == 0);
    CHECK(r.echo_us == max_us + 1);
    // the last microsecond before the timeout still counts as heard; the timeout itself does not
    REQUIRE(classify_echo(p, 0, pulse(450, p.echo_timeout_us - 1), p.echo_timeout_us + 10, &r));
    CHECK(r.status == SONAR_OUT_OF_RANGE);
    REQUIRE(classify_echo(p, 0, pulse(450, p.echo_timeout_us), p.echo_timeout_us + 10, &r));
    CHECK(r.status == SONAR_NO_TARGET);
}

TEST_CASE("classify: a rise at or after the timeout is no_echo, whenever it is polled") {
    SonarParams p = default_sonar_params();
    SonarReading r;
    REQUIRE(classify_echo(p, 0, open(p.echo_timeout_us), p.echo_timeout_us + 100, &r));
    CHECK(r.status == SONAR_NO_ECHO);
    REQUIRE(classify_echo(p, 0, pulse(p.echo_timeout_us + 5, p.echo_timeout_us + 600), p.echo_timeout_us + 700, &r));
    CHECK(r.status == SONAR_NO_ECHO);
    // one microsecond earlier it rose in time: the line was high at the timeout
    REQUIRE(classify_echo(p, 0, open(p.echo_timeout_us - 1), p.echo_timeout_us, &r));
    CHECK(r.status == SONAR_TIMEOUT);
}

TEST_CASE("classify: high at the timeout for exactly the farthest echo's width is timeout, one more us no_target") {
    SonarParams p = default_sonar_params();
    SonarReading r;
    const uint32_t rise = p.echo_timeout_us - p.max_pulse_us;   // 845 us after the trigger
    REQUIRE(classify_echo(p, 0, open(rise), p.echo_timeout_us, &r));
    CHECK(r.echo_us == p.max_pulse_us);
    CHECK(r.status == SONAR_TIMEOUT);          // not yet wider than an echo from max_mm
    REQUIRE(classify_echo(p, 0, open(rise - 1), p.echo_timeout_us, &r));
    CHECK(r.status == SONAR_NO_TARGET);
}

TEST_CASE("classify: a late rise that does not end by the timeout is timeout") {
    SonarParams p = default_sonar_params();
    SonarReading r;
    CHECK_FALSE(classify_echo(p, 0, open(28000), 29999, &r));
    REQUIRE(classify_echo(p, 0, open(28000), 30000, &r));
    CHECK(r.status == SONAR_TIMEOUT);
    CHECK(r.echo_us == 2000);
}

TEST_CASE("classify works across the micros() wrap") {
    SonarParams p = default_sonar_params();
    SonarReading r;
    const uint32_t t0 = 0xFFFFF000u;
    REQUIRE(classify_echo(p, t0, pulse(t0 + 400, t0 + 400 + 5831), t0 + 7000, &r));
    CHECK(r.status == SONAR_OK);
    CHECK(r.distance_mm == 1000);
    CHECK_FALSE(classify_echo(p, t0, open(t0 + 450), t0 + p.echo_timeout_us - 1, &r));
    REQUIRE(classify_echo(p, t0, open(t0 + 450), t0 + p.echo_timeout_us, &r));
    CHECK(r.status == SONAR_NO_TARGET);
    REQUIRE(classify_echo(p, t0, none(), t0 + p.echo_timeout_us, &r));
    CHECK(r.status == SONAR_NO_ECHO);
}

TEST_CASE("scheduler: a sensor that hears nothing reports no_target and the rotation goes on") {
    struct NoTarget {
        static void run(SonarScheduler& s, uint32_t from, uint32_t to, SonarReading* got, int* n) {
            EchoCapture cap = none();
            uint32_t trig = 0;
            for (uint32_t t = from; t < to; t += 4) {
                if (s.active() != SonarScheduler::NONE && !cap.rose && t - trig >= 460) { cap = open(t); }
                if (cap.rose && !cap.fell && t - cap.rise_us >= 38000) { cap.fell = true; cap.fall_us = t; }
                SonarReading r;
                const SonarScheduler::Action a = s.poll(t, cap, &r);
                if (a.kind == SonarScheduler::TRIGGER_HIGH) { cap = none(); trig = t; }
                if (a.kind == SonarScheduler::READING && *n < 8) { got[(*n)++] = r; }
            }
        }
    };
    SonarScheduler s(3);
    SonarReading got[8];
    int n = 0;
    NoTarget::run(s, 0, 33000 * 3, got, &n);
    REQUIRE(n == 3);
    for (int i = 0; i < n; ++i) {
        CHECK(got[i].sensor == i);
        CHECK(got[i].status == SONAR_NO_TARGET);
        CHECK(got[i].distance_mm == 0);
        // the reading comes at the timeout, before the next ping is due
        CHECK(got[i].trigger_us == static_cast<uint32_t>(i) * 33000u);
    }
    CHECK(s.status_count(SONAR_NO_TARGET) == 3);
}

namespace {
// Drives a scheduler through simulated time with ideal sensors.
struct Rig {
    SonarScheduler s;
    EchoCapture cap[3];
    uint32_t trig_high_at[3];
    uint32_t echo_us[3];     // pulse width each sensor produces (0 = silent)
    uint32_t triggers[3];
    SonarReading last[16];
    int n;
    explicit Rig(uint8_t count = 3) : s(count), n(0) {
        for (int i = 0; i < 3; ++i) {
            cap[i] = none();
            trig_high_at[i] = 0;
            echo_us[i] = 5831;
            triggers[i] = 0;
        }
    }
    void run(uint32_t from, uint32_t to, uint32_t step = 4) {
        for (uint32_t t = from; t != to; t += step) {
            // the sensor answers 450 us after the trigger fell
            for (int i = 0; i < 3; ++i) {
                if (triggers[i] && echo_us[i] && !cap[i].rose && t - trig_high_at[i] >= 460) {
                    cap[i].rose = true;
                    cap[i].rise_us = t;
                }
                if (cap[i].rose && !cap[i].fell && t - cap[i].rise_us >= echo_us[i]) {
                    cap[i].fell = true;
                    cap[i].fall_us = t;
                }
            }
            const uint8_t a = s.active();
            SonarReading r;
            SonarScheduler::Action act = s.poll(t, a < 3 ? cap[a] : none(), &r);
            if (act.kind == SonarScheduler::TRIGGER_HIGH) {
                cap[act.sensor] = none();
                trig_high_at[act.sensor] = t;
                ++triggers[act.sensor];
            } else if (act.kind == SonarScheduler::READING && n < 16) {
                last[n++] = r;
            }
        }
    }
};
}  // namespace

TEST_CASE("scheduler pings round robin, interval apart, one at a time") {
    Rig rig;
    rig.run(0, 33000 * 6);
    CHECK(rig.triggers[0] == 2);
    CHECK(rig.triggers[1] == 2);
    CHECK(rig.triggers[2] == 2);
    REQUIRE(rig.n == 6);
    for (int i = 0; i < rig.n; ++i) {
        CHECK(rig.last[i].sensor == i % 3);
        CHECK(rig.last[i].status == SONAR_OK);
        CHECK(rig.last[i].distance_mm >= 999);
        CHECK(rig.last[i].distance_mm <= 1002);  // 4 us polling granularity
        CHECK(rig.last[i].trigger_us == static_cast<uint32_t>(i) * 33000u);
    }
}

TEST_CASE("scheduler raises the trigger at least 10 us, then drops it") {
    SonarScheduler s(3);
    SonarReading r;
    SonarScheduler::Action a = s.poll(100, none(), &r);
    CHECK(a.kind == SonarScheduler::TRIGGER_HIGH);
    CHECK(a.sensor == 0);
    CHECK(s.active() == 0);
    CHECK(s.poll(105, none(), &r).kind == SonarScheduler::IDLE);
    a = s.poll(110, none(), &r);
    CHECK(a.kind == SonarScheduler::TRIGGER_LOW);
    CHECK(a.sensor == 0);
}

TEST_CASE("a silent sensor reports no_echo after its timeout and the rotation goes on") {
    Rig rig;
    rig.echo_us[1] = 0;  // left sensor unplugged
    rig.run(0, 33000 * 3);
    REQUIRE(rig.n == 3);
    CHECK(rig.last[0].status == SONAR_OK);
    CHECK(rig.last[1].sensor == 1);
    CHECK(rig.last[1].status == SONAR_NO_ECHO);
    CHECK(rig.last[1].distance_mm == 0);
    CHECK(rig.last[2].status == SONAR_OK);
    CHECK(rig.s.status_count(SONAR_NO_ECHO) == 1);
    CHECK(rig.s.status_count(SONAR_OK) == 2);
}

TEST_CASE("disabled sensors are skipped") {
    Rig rig;
    SonarParams p = default_sonar_params();
    p.enabled_mask = 0x05;  // front and right
    rig.s.configure(p);
    rig.run(0, 33000 * 4);
    CHECK(rig.triggers[0] == 2);
    CHECK(rig.triggers[1] == 0);
    CHECK(rig.triggers[2] == 2);
}

TEST_CASE("no sensor enabled means no ping") {
    Rig rig;
    SonarParams p = default_sonar_params();
    p.enabled_mask = 0;
    rig.s.configure(p);
    rig.run(0, 100000);
    CHECK(rig.s.pings() == 0);
}

TEST_CASE("the configured interval is used") {
    Rig rig;
    SonarParams p = default_sonar_params();
    p.interval_us = 50000;
    p.echo_timeout_us = 40000;
    rig.s.configure(p);
    rig.run(0, 300000);
    CHECK(rig.s.pings() == 6);
}

TEST_CASE("a late poll starts the ping late instead of bunching pings") {
    SonarScheduler s(3);
    SonarReading r;
    EchoCapture c = none();
    CHECK(s.poll(0, c, &r).kind == SonarScheduler::TRIGGER_HIGH);
    CHECK(s.poll(20, c, &r).kind == SonarScheduler::TRIGGER_LOW);
    c = pulse(500, 1500);
    CHECK(s.poll(1600, c, &r).kind == SonarScheduler::READING);
    // loop stalled for 100 ms
    CHECK(s.poll(100000, c, &r).kind == SonarScheduler::TRIGGER_HIGH);
    CHECK(s.poll(100020, none(), &r).kind == SonarScheduler::TRIGGER_LOW);
    CHECK(s.poll(100030 + 30000, none(), &r).kind == SonarScheduler::READING);
    CHECK(r.status == SONAR_NO_ECHO);
    // next ping one interval after the late one, not right away
    CHECK(s.poll(132999, none(), &r).kind == SonarScheduler::IDLE);
    CHECK(s.poll(133000, none(), &r).kind == SonarScheduler::TRIGGER_HIGH);
}

TEST_CASE("classify: an echo edge stamped after the caller read the clock is not a clear road") {
    // the race in the sketch's loop: now_us is read, then the echo interrupt stamps rise_us
    // later than now_us. The pulse has only just begun; it must not read as ~71 minutes long.
    SonarParams p = default_sonar_params();
    SonarReading r;
    for (uint32_t late = 1; late <= 200; late += 13) {
        const uint32_t now = 2000;
        CHECK_FALSE(classify_echo(p, 0, open(now + late), now, &r));   // still in progress
    }
    // the same across the 32-bit wrap of micros()
    const uint32_t t0 = 0xFFFFFF00u;
    CHECK_FALSE(classify_echo(p, t0, open(t0 + 0x180u), t0 + 0x100u, &r));
    // and the scheduler finishes that ping with the real distance once the echo falls
    SonarScheduler s(1);
    SonarReading out;
    SonarScheduler::Action a = s.poll(0, none(), &out);
    REQUIRE(a.kind == SonarScheduler::TRIGGER_HIGH);
    REQUIRE(s.poll(20, none(), &out).kind == SonarScheduler::TRIGGER_LOW);
    CHECK(s.poll(500, open(505), &out).kind == SonarScheduler::IDLE);   // edge 5 us "in the future"
    const uint32_t fall = 505 + mm_to_echo_us(300, 343);
    a = s.poll(fall + 3, pulse(505, fall), &out);
    REQUIRE(a.kind == SonarScheduler::READING);
    CHECK(out.status == SONAR_OK);
    CHECK(out.distance_mm == 300);
}

TEST_CASE("classify: a pulse that fell within the blind zone, seen late, is still too_close") {
    SonarParams p = default_sonar_params();
    SonarReading r;
    REQUIRE(classify_echo(p, 0, pulse(450, 460), p.echo_timeout_us + 5000, &r));
    CHECK(r.status == SONAR_TOO_CLOSE);
}

// ---------------------------------------------------------------- conversions, the clock, the counters

TEST_CASE("echo time to mm rounds to the nearest mm, half up; mm to echo time to the nearest us") {
    for (uint32_t us = 0; us < 30000; ++us) {
        const uint32_t mm = echo_us_to_mm(us, 343);
        // (2 mm - 1) / 2 <= us * 343 / 2000 < (2 mm + 1) / 2
        CHECK((2 * mm) * 1000u <= us * 343u + 1000u);
        CHECK(us * 343u + 1000u < (2 * mm + 2) * 1000u);
    }
    for (uint32_t mm = 0; mm < 6000; ++mm) {
        const uint32_t us = mm_to_echo_us(mm, 343);
        const int64_t err2 = 2 * (static_cast<int64_t>(us) * 343 - static_cast<int64_t>(mm) * 2000);
        CHECK(err2 <= 343);
        CHECK(err2 >= -343);
    }
    // no speed of sound: an echo time that no echo reaches
    CHECK(mm_to_echo_us(100, 0) == 0xFFFFFFFFu);
}

TEST_CASE("classify: a clock half a wrap past the trigger is timed out; one read before the trigger is not") {
    const SonarParams p = default_sonar_params();
    SonarReading r;
    CHECK(classify_echo(p, 1000, none(), 1000u + 0x7FFFFFFFu, &r));
    CHECK(r.status == SONAR_NO_ECHO);
    // now - trigger >= 2^31: the caller read its clock before the trigger was stamped
    CHECK_FALSE(classify_echo(p, 1000, none(), 1000u + 0x80000000u, &r));
    CHECK_FALSE(classify_echo(p, 1000, none(), 1000u + 0x80000001u, &r));
}

namespace {
// Polls every 10 us from *t until a reading; the echo (if any) rises and falls at these
// times after the trigger.
SonarReading next_reading(SonarScheduler& s, uint32_t* t, bool echo, uint32_t rise = 0, uint32_t fall = 0) {
    uint32_t trig = *t;
    bool triggered = false;
    for (int i = 0; i < 100000; ++i, *t += 10) {
        EchoCapture cap = none();
        if (triggered && echo && *t - trig >= rise) { cap = open(trig + rise); }
        if (triggered && echo && *t - trig >= fall) { cap = pulse(trig + rise, trig + fall); }
        SonarReading r;
        const SonarScheduler::Action a = s.poll(*t, cap, &r);
        if (a.kind == SonarScheduler::TRIGGER_HIGH) {
            trig = *t;
            triggered = true;
        }
        if (a.kind == SonarScheduler::READING) { return r; }
    }
    FAIL("no reading");
    return SonarReading();
}
}  // namespace

TEST_CASE("scheduler: configure() takes the new range for the pings after it, its echo width included") {
    SonarScheduler s(1);
    SonarParams p = default_sonar_params();
    p.enabled_mask = 0x01;
    p.max_mm = 2000;   // max_pulse_us is the scheduler's to derive
    s.configure(p);
    CHECK(s.params().max_pulse_us == mm_to_echo_us(2000, 343));
    uint32_t t = 0;
    const uint32_t w3000 = mm_to_echo_us(3000, 343);
    const SonarReading r = next_reading(s, &t, true, 400, 400 + w3000);
    CHECK(r.status == SONAR_OUT_OF_RANGE);   // 3 m is beyond the 2 m in force
}

TEST_CASE("scheduler: a new scheduler has counted nothing, whatever its memory held") {
    alignas(SonarScheduler) unsigned char buf[sizeof(SonarScheduler)];
    for (unsigned char& b : buf) { b = 0xA5; }
    SonarScheduler* s = new (buf) SonarScheduler(3);
    for (uint8_t st = 0; st < SONAR_STATUS_COUNT; ++st) { CHECK(s->status_count(st) == 0); }
    CHECK(s->status_count(SONAR_STATUS_COUNT) == 0);
    CHECK(s->status_count(200) == 0);
    s->~SonarScheduler();
}

TEST_CASE("scheduler: the trigger-low action names the sensor it triggered") {
    SonarScheduler s(3);
    uint32_t t = 0;
    uint8_t high = SonarScheduler::NONE;
    int lows = 0;
    for (int i = 0; i < 20000 && lows < 6; ++i, t += 10) {
        SonarReading r;
        const SonarScheduler::Action a = s.poll(t, none(), &r);
        if (a.kind == SonarScheduler::TRIGGER_HIGH) { high = a.sensor; }
        if (a.kind == SonarScheduler::TRIGGER_LOW) {
            CHECK(a.sensor == high);
            ++lows;
        }
    }
    CHECK(lows == 6);
}

TEST_CASE("scheduler: a status counter saturates at 65535") {
    SonarScheduler s(1);
    SonarParams p = default_sonar_params();
    p.enabled_mask = 0x01;
    p.interval_us = 100;
    p.echo_timeout_us = 50;
    s.configure(p);
    uint32_t t = 0;
    for (uint32_t i = 0; i < 65537u; ++i) { next_reading(s, &t, false); }
    CHECK(s.status_count(SONAR_NO_ECHO) == 65535u);
}

namespace {
// After a poll that did nothing: idle_for_us(t) = q says the same capture polled at any time
// before t + q does nothing either, and (q finite) polled at t + q does something.
void check_idle_span(const SonarScheduler& s, uint32_t t, const EchoCapture& cap, int* checked) {
    const uint32_t q = s.idle_for_us(t);
    if (q == 0 || q == SonarScheduler::NOTHING_DUE) { return; }
    SonarReading r;
    SonarScheduler before = s;
    CHECK(before.poll(t + q - 1, cap, &r).kind == SonarScheduler::IDLE);
    SonarScheduler at = s;
    CHECK(at.poll(t + q, cap, &r).kind != SonarScheduler::IDLE);
    ++*checked;
}
}  // namespace

TEST_CASE("scheduler: idle_for_us is how long poll() has nothing to do, through pings, echoes and timeouts") {
    // front answers (1 m), left is silent (no echo), right's line stays high (no target);
    // the clock starts just before the u32 wrap so that the spans cross it
    SonarScheduler s(3);
    const uint32_t start = 0xFFFFFFFFu - 50000u;
    const uint32_t width[3] = {5831, 0, 38000};
    EchoCapture cap[3] = {none(), none(), none()};
    uint32_t trig[3] = {0, 0, 0};
    bool pinged[3] = {false, false, false};
    int checked = 0;
    int zero_while_trigger_high = 0;
    int readings = 0;
    for (uint32_t k = 0; k < 33000u * 7 / 4; ++k) {
        const uint32_t t = start + 4u * k;
        for (int i = 0; i < 3; ++i) {
            if (pinged[i] && width[i] && !cap[i].rose && t - trig[i] >= 460) { cap[i] = open(t); }
            if (cap[i].rose && !cap[i].fell && t - cap[i].rise_us >= width[i]) {
                cap[i].fell = true;
                cap[i].fall_us = t;
            }
        }
        const uint8_t a = s.active();
        const EchoCapture c = a < 3 ? cap[a] : none();
        SonarReading r;
        const SonarScheduler::Action act = s.poll(t, c, &r);
        if (act.kind == SonarScheduler::TRIGGER_HIGH) {
            cap[act.sensor] = none();
            trig[act.sensor] = t;
            pinged[act.sensor] = true;
            CHECK(s.idle_for_us(t) == 0);  // the trigger line is high: drop it 10 us later
            CHECK(s.idle_for_us(t + 9) == 0);
            ++zero_while_trigger_high;
        } else if (act.kind == SonarScheduler::READING) {
            ++readings;
        } else if (act.kind == SonarScheduler::IDLE && (k % 97 == 0 || s.idle_for_us(t) <= 8)) {
            check_idle_span(s, t, c, &checked);
        }
    }
    CHECK(readings >= 6);
    CHECK(zero_while_trigger_high >= 6);
    CHECK(checked > 100);
}

TEST_CASE("scheduler: idle_for_us of a silent sensor's wait is the rest of its timeout") {
    SonarScheduler s(1);
    SonarReading r;
    CHECK(s.idle_for_us(1000) == 0);  // never pinged: the first ping is due now
    REQUIRE(s.poll(1000, none(), &r).kind == SonarScheduler::TRIGGER_HIGH);
    REQUIRE(s.poll(1010, none(), &r).kind == SonarScheduler::TRIGGER_LOW);
    const SonarParams p = default_sonar_params();
    CHECK(s.idle_for_us(1010) == p.echo_timeout_us - 10);
    // a clock read before the trigger (an edge stamped late) is no later than the trigger
    CHECK(s.idle_for_us(990) == p.echo_timeout_us);
    CHECK(s.idle_for_us(1000 + p.echo_timeout_us) == 0);
    REQUIRE(s.poll(1000 + p.echo_timeout_us, none(), &r).kind == SonarScheduler::READING);
    // idle: the next ping, interval after this one's trigger
    CHECK(s.idle_for_us(1000 + p.echo_timeout_us) == p.interval_us - p.echo_timeout_us);
    CHECK(s.idle_for_us(1000 + p.interval_us) == 0);
}

TEST_CASE("scheduler: with no sensor enabled nothing is ever due") {
    SonarScheduler s(3);
    SonarParams p = default_sonar_params();
    p.enabled_mask = 0;
    s.configure(p);
    CHECK(s.idle_for_us(0) == SonarScheduler::NOTHING_DUE);
    CHECK(SonarScheduler(0).idle_for_us(0) == SonarScheduler::NOTHING_DUE);
    p.enabled_mask = 0x02;
    s.configure(p);
    CHECK(s.idle_for_us(0) == 0);
}
