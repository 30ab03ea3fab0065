#include "doctest_include.h"
#include "eeec_protocol.h"
#include "fear_display.h"

using namespace eeec;
namespace P = eeec::proto;

static_assert(static_cast<int>(FEAR_SHOW_LEVEL) == static_cast<int>(P::FearDisplay::level) &&
                  static_cast<int>(FEAR_SHOW_STALE) == static_cast<int>(P::FearDisplay::stale) &&
                  static_cast<int>(FEAR_SHOW_FAILSAFE) == static_cast<int>(P::FearDisplay::failsafe),
              "FearShow = the protocol's FearDisplay");

TEST_CASE("brightness by level: off at Very Low, full at Very High, rising") {
    CHECK(fear_level_duty(0) == 0);
    CHECK(fear_level_duty(4) == 1000);
    for (uint8_t l = 1; l <= FEAR_LEVEL_MAX; ++l) { CHECK(fear_level_duty(l) > fear_level_duty(l - 1)); }
    CHECK(fear_level_duty(200) == 1000);
}

TEST_CASE("the indicator follows the level, up and down") {
    FearDisplay d;
    d.boot(0);
    uint32_t t = 10;
    const uint8_t seq[] = {0, 1, 2, 3, 4, 3, 2, 1, 0};
    for (uint8_t l : seq) {
        REQUIRE(d.state(l, l * 250, t));
        FearDisplayOut o = d.show(t + 5, false);
        CHECK(o.show == FEAR_SHOW_LEVEL);
        CHECK(o.level == l);
        CHECK(o.duty_permille == fear_level_duty(l));
        t += 200;
    }
    CHECK(d.intensity() == 0);
}

TEST_CASE("out-of-range FearState is refused and changes nothing") {
    FearDisplay d;
    d.boot(0);
    REQUIRE(d.state(2, 500, 0));
    CHECK_FALSE(d.state(5, 500, 100));
    CHECK_FALSE(d.state(3, 1001, 100));
    CHECK(d.level() == 2);
    CHECK(d.intensity() == 500);
    // the refused ones did not refresh it either
    CHECK(d.show(EEEC_FEAR_STALE_MS + 1, false).show == FEAR_SHOW_STALE);
}

TEST_CASE("stale at boot and after EEEC_FEAR_STALE_MS without a FearState: a dim blink") {
    FearDisplay d;
    d.boot(0);
    FearDisplayOut o = d.show(0, false);
    CHECK(o.show == FEAR_SHOW_STALE);
    CHECK(o.level == 0);
    REQUIRE(d.state(3, 700, 1000));
    CHECK(d.show(1000 + EEEC_FEAR_STALE_MS, false).show == FEAR_SHOW_LEVEL);
    const uint32_t stale = 1000 + EEEC_FEAR_STALE_MS + 1;
    CHECK(d.show(stale, false).show == FEAR_SHOW_STALE);
    CHECK(d.show(stale, false).level == 3);   // kept for the status echo
    // the blink: EEEC_FEAR_STALE_DUTY for the first half of each period, off for the second
    int on = 0, off = 0;
    for (uint32_t t = 4000; t < 4000 + 10 * EEEC_FEAR_BLINK_MS; ++t) {
        const uint16_t duty = d.show(t, false).duty_permille;
        CHECK((duty == 0 || duty == EEEC_FEAR_STALE_DUTY));
        (duty ? on : off) += 1;
    }
    CHECK(on == off);
    // a new FearState ends it at once
    REQUIRE(d.state(1, 100, 20000));
    CHECK(d.show(20000, false).duty_permille == fear_level_duty(1));
}

TEST_CASE("failsafe: steady full brightness, before staleness and level") {
    FearDisplay d;
    d.boot(0);
    for (uint32_t t = 0; t < 3000; t += 7) { CHECK(d.show(t, true).duty_permille == 1000); }
    REQUIRE(d.state(0, 0, 3000));
    FearDisplayOut o = d.show(3001, true);
    CHECK(o.show == FEAR_SHOW_FAILSAFE);
    CHECK(o.duty_permille == 1000);
    CHECK(o.level == 0);
    CHECK(d.show(3001, false).duty_permille == 0);
}

TEST_CASE("staleness is right across the millis() wrap") {
    FearDisplay d;
    d.boot(0xFFFFFF00u);
    REQUIRE(d.state(4, 1000, 0xFFFFFF00u));
    CHECK(d.fresh(0xFFFFFF00u + 500u));   // wrapped past 0
    CHECK(d.show(0xFFFFFF00u + 500u, false).duty_permille == 1000);
    CHECK_FALSE(d.fresh(0xFFFFFF00u + EEEC_FEAR_STALE_MS + 1u));
}

TEST_CASE("boot forgets the level") {
    FearDisplay d;
    d.boot(0);
    REQUIRE(d.state(4, 900, 10));
    d.boot(20);
    CHECK(d.level() == 0);
    CHECK_FALSE(d.fresh(20));
}
