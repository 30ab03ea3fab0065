// Randomised invariants (a fixed-seed generator: reproducible, no test flakiness).
#include "doctest_include.h"
#include "failsafe.h"
#include "median.h"
#include "ramp.h"

using namespace eeec;

namespace {
struct Lcg {
    uint32_t s;
    explicit Lcg(uint32_t seed) : s(seed) {}
    uint32_t next() { s = s * 1664525u + 1013904223u; return s >> 8; }
    int32_t range(int32_t lo, int32_t hi) { return lo + static_cast<int32_t>(next() % static_cast<uint32_t>(hi - lo + 1)); }
};
int32_t iabs(int32_t v) { return v < 0 ? -v : v; }
}  // namespace

TEST_CASE("ramp: every step respects the rate limits and never jumps across zero") {
    Lcg rng(12345);
    for (int trial = 0; trial < 20; ++trial) {
        const uint16_t up = static_cast<uint16_t>(rng.range(1, 20000));
        const uint16_t down = static_cast<uint16_t>(rng.range(1, 20000));
        RampLimiter r(up, down);
        int32_t prev = 0;
        int16_t target = 0;
        for (int i = 0; i < 2000; ++i) {
            if (rng.range(0, 20) == 0) { target = static_cast<int16_t>(rng.range(-1000, 1000)); }
            const uint32_t dt = static_cast<uint32_t>(rng.range(0, 60));
            const int32_t v = r.step(target, dt);
            CHECK(iabs(v) <= 1000);
            // growing magnitude is limited by `up`, shrinking by `down` (+1 for rounding)
            const int32_t limit = (iabs(v) > iabs(prev) ? up : down) * static_cast<int32_t>(dt) / 1000 + 1;
            CHECK(iabs(v - prev) <= limit);
            CHECK_FALSE(((prev > 0 && v < 0) || (prev < 0 && v > 0)));
            prev = v;
        }
    }
}

TEST_CASE("median: the output is one of the window's valid values, or the newest status") {
    Lcg rng(777);
    for (uint8_t w = 1; w <= MedianFilter::MAX_WINDOW; ++w) {
        MedianFilter f(w);
        uint16_t hist[64];
        bool valid[64];
        for (int i = 0; i < 64; ++i) {
            SonarReading r;
            r.sensor = 0;
            r.trigger_us = static_cast<uint32_t>(i);
            r.echo_us = 0;
            valid[i] = rng.range(0, 3) != 0;
            r.status = valid[i] ? static_cast<uint8_t>(SONAR_OK) : static_cast<uint8_t>(rng.range(1, 3));
            r.distance_mm = valid[i] ? static_cast<uint16_t>(rng.range(20, 4000)) : 0;
            hist[i] = r.distance_mm;
            const SonarReading o = f.push(r);
            if (o.status != SONAR_OK) {
                CHECK(o.status == r.status);
                CHECK(o.distance_mm == 0);
                continue;
            }
            bool found = false;
            for (int k = i; k >= 0 && k > i - w; --k) { found = found || (valid[k] && hist[k] == o.distance_mm); }
            CHECK(found);
        }
    }
}

TEST_CASE("failsafe: never armed without a fresh stream, whatever the timing") {
    Lcg rng(4242);
    Failsafe f(250, 3);
    f.boot(0);
    uint32_t t = 0;
    uint32_t last_cmd = 0;
    int streak = 0;
    bool have = false;
    for (int i = 0; i < 5000; ++i) {
        t += static_cast<uint32_t>(rng.range(0, 400));
        const int what = rng.range(0, 9);
        if (what < 6) {
            streak = (have && t - last_cmd < 250) ? streak + 1 : 1;
            have = true;
            last_cmd = t;
            f.on_command(t);
        } else if (what < 8) {
            const bool was = f.armed();
            const uint8_t r = f.arm(t);
            const bool fresh = have && streak >= 3 && t - last_cmd < 250;
            if (!was) { CHECK((r == ARM_OK) == fresh); }
        } else {
            if (f.armed()) { have = false; streak = 0; }
            f.request(t);
        }
        if (f.update(t)) { have = false; streak = 0; }
        if (f.armed()) { CHECK(t - last_cmd < 250); }
        if (!f.armed() && have && t - last_cmd >= 250) { streak = 0; }
    }
}
