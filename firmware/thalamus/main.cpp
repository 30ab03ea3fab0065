// Thalamus board (Arduino Mega 2560): three HC-SR04 sonars -> SonarReadings.
//
// Thin glue: the round robin, echo classification and median filter are in
// lib/eeec_logic (unit-tested natively); the link, heartbeat, Identify and
// config handling in lib/eeec_board. Echo edges are timed by external
// interrupts (attachInterrupt CHANGE + micros()): no pulseIn(), no delay(),
// the loop never blocks on a sensor. Between passes with nothing waiting the CPU sleeps until
// the next interrupt (board_idle.h): an echo edge, a UART byte, timer 0's tick; it stays awake
// while a trigger is high or the next ping or timeout is nearer than the next tick.
//
// Serial1 is the link to the motor board (peer_link.h): every SonarReadings
// goes out there too (the motor board's envelope works from them, whatever
// the host does), and the motor board's MotorStatus comes in: while it says
// the vehicle is armed the sonar settings are locked.
#include <Arduino.h>
#include <avr/wdt.h>

#include "board_config.h"
#include "board_core.h"
#include "board_idle.h"
#include "eeec_time.h"
#include "echo_age.h"
#include "eeec_protocol.h"
#include "link_policy.h"
#include "median.h"
#include "peer_link.h"
#include "pins.h"
#include "sonar.h"

namespace P = eeec::proto;
using eeec::SonarReading;
using eeec::SonarScheduler;

namespace {

const uint8_t N = THALAMUS_SONAR_COUNT;
const uint8_t TRIG[N] = {SONAR_FRONT_TRIG_PIN, SONAR_LEFT_TRIG_PIN, SONAR_RIGHT_TRIG_PIN};
const uint8_t ECHO[N] = {SONAR_FRONT_ECHO_PIN, SONAR_LEFT_ECHO_PIN, SONAR_RIGHT_ECHO_PIN};
// consecutive no_echo/timeout readings after which a sensor is reported faulty
const uint8_t FAULT_STREAK = 5;

// Echo edges captured by the interrupts, per sensor.
const uint8_t ROSE = 0x01;
const uint8_t FELL = 0x02;
struct EchoIsr {
    volatile uint8_t flags;
    volatile uint32_t rise_us;
    volatile uint32_t fall_us;
    volatile uint8_t* in;  // PINx register of the echo pin
    uint8_t mask;
};
EchoIsr echo[N];

inline void on_edge(EchoIsr& e) {
    const uint32_t t = micros();
    if (*e.in & e.mask) {
        if (!(e.flags & ROSE)) { e.rise_us = t; e.flags = ROSE; }
    } else if ((e.flags & (ROSE | FELL)) == ROSE) {
        e.fall_us = t;
        e.flags = ROSE | FELL;
    }
}
void isr_front() { on_edge(echo[0]); }
void isr_left() { on_edge(echo[1]); }
void isr_right() { on_edge(echo[2]); }
void (*const ISRS[N])() = {isr_front, isr_left, isr_right};

eeec::ConfigStore config(eeec::THALAMUS_SCHEMA);
eeec::BoardCore core(P::BoardRole::thalamus, config);
eeec::PeerLink peer(Serial1, P::BoardRole::thalamus, P::BoardRole::motor, P::MotorStatus::ID);
SonarScheduler sched(N);
eeec::MedianFilter filters[N];
SonarReading latest[N];
bool measured[N];  // latest[i] holds a reading (trigger_us valid)
eeec::EchoAge front_echo;  // the front's newest heard echo, from raw readings (echo_age.h)
uint8_t bad_streak[N];
uint8_t faulty_mask = 0;
uint16_t applied_generation = 0xFFFF;
eeec::Periodic led_blink(500);

// what the idle sleep checks (work_waiting)
uint32_t pass_ms;        // millis() this pass began with
uint8_t seen_flags = 0;  // the echo flags of the sensor in flight, as this pass read them
// the scheduler's deadline must lie beyond the next tick, with a quarter tick to spare for the
// pass that tick wakes: then the poll is no later than a loop that never sleeps would make it
const uint32_t SLEEP_SPAN_US = eeec::IDLE_TICK_US + eeec::IDLE_TICK_US / 4;

eeec::EchoCapture snapshot(uint8_t s) {
    eeec::EchoCapture c = {false, false, 0, 0};
    if (s >= N) { return c; }
    noInterrupts();
    const uint8_t f = echo[s].flags;
    c.rise_us = echo[s].rise_us;
    c.fall_us = echo[s].fall_us;
    interrupts();
    seen_flags = f;
    c.rose = f & ROSE;
    c.fell = f & FELL;
    return c;
}

void apply_config() {
    sched.configure(eeec::thalamus_sonar_params(config));
    const uint8_t w = eeec::thalamus_median_window(config);
    for (uint8_t i = 0; i < N; ++i) {
        if (filters[i].window() != w) { filters[i].set_window(w); }
    }
    applied_generation = config.generation();
}

// The vehicle's armed state, from the motor board's MotorStatus on Serial1 (link_policy.h:
// never heard since boot = a lone thalamus, unlocked; silent for EEEC_MOTOR_STATUS_SILENCE_MS
// after it was heard = unknown, locked). The sonar keys lock while it is armed.
eeec::MotorLinkWatch motor_link;

uint8_t config_policy(uint8_t key) {
    return eeec::thalamus_config_policy(key, motor_link.vehicle_armed(millis())) == eeec::POLICY_OK
               ? static_cast<uint8_t>(eeec::CFG_OK)
               : static_cast<uint8_t>(eeec::CFG_LOCKED);
}

P::SonarStatus wire_status(uint8_t s) { return static_cast<P::SonarStatus>(s); }

// per-sensor age for SonarReadings: 65535 = none since boot, else saturating at 65534
uint16_t age_ms(uint8_t s, uint32_t now_us) {
    if (!measured[s]) { return 0xFFFFu; }
    const uint32_t ms = eeec::elapsed(now_us, latest[s].trigger_us) / 1000u;
    return ms > 0xFFFEu ? static_cast<uint16_t>(0xFFFEu) : static_cast<uint16_t>(ms);
}

void send_readings(uint32_t timestamp_us, uint8_t fresh_mask, bool droppable) {
    P::SonarReadings m = P::SonarReadings();
    m.timestamp_us = timestamp_us;
    m.front_mm = latest[0].distance_mm;
    m.left_mm = latest[1].distance_mm;
    m.right_mm = latest[2].distance_mm;
    m.front_status = wire_status(latest[0].status);
    m.left_status = wire_status(latest[1].status);
    m.right_status = wire_status(latest[2].status);
    m.fresh_mask = fresh_mask;
    m.front_age_ms = age_ms(0, timestamp_us);
    m.left_age_ms = age_ms(1, timestamp_us);
    m.right_age_ms = age_ms(2, timestamp_us);
    m.range_mm = sched.params().max_mm;
    m.front_echo_age_ms = front_echo.age_ms(timestamp_us);
    core.send(m, droppable);
    peer.send(m);
}

void publish(const SonarReading& raw) {
    const uint8_t s = raw.sensor;
    if (s == 0) { front_echo.reading(raw.status, raw.trigger_us); }  // before the median: one echo counts
    latest[s] = filters[s].push(raw);
    latest[s].trigger_us = raw.trigger_us;
    measured[s] = true;
    send_readings(raw.trigger_us, static_cast<uint8_t>(1u << s), true);

    // a sensor that keeps not answering is reported once, until it recovers
    const uint8_t bit = static_cast<uint8_t>(1u << s);
    if (raw.status == eeec::SONAR_NO_ECHO || raw.status == eeec::SONAR_TIMEOUT) {
        if (bad_streak[s] < 0xFF) { ++bad_streak[s]; }
        if (bad_streak[s] == FAULT_STREAK && !(faulty_mask & bit)) {
            faulty_mask |= bit;
            core.event(P::EventCode::sensor_fault, faulty_mask);
        }
    } else {
        bad_streak[s] = 0;
        faulty_mask &= static_cast<uint8_t>(~bit);
    }
}

// Called by idle_until_interrupt() with interrupts off: is there work for a pass now?
bool work_waiting() {
    if (Serial.available() > 0 || Serial1.available() > 0) { return true; }  // bytes left over
    if (millis() != pass_ms) { return true; }  // a tick came during the pass
    const uint8_t s = sched.active();
    if (s < N && echo[s].flags != seen_flags) { return true; }  // an edge after the snapshot
    return sched.idle_for_us(micros()) <= SLEEP_SPAN_US;
}

}  // namespace

void setup() {
    // timer 0 (millis, micros) is the only one the thalamus uses
    eeec::stop_timers(eeec::TIMER_1 | eeec::TIMER_2 | eeec::TIMER_3 | eeec::TIMER_4 | eeec::TIMER_5);
    pinMode(THALAMUS_LED_PIN, OUTPUT);
    for (uint8_t i = 0; i < N; ++i) {
        pinMode(TRIG[i], OUTPUT);
        digitalWrite(TRIG[i], LOW);
        pinMode(ECHO[i], INPUT);  // HC-SR04 drives its echo line push-pull
        echo[i].flags = 0;
        echo[i].in = portInputRegister(digitalPinToPort(ECHO[i]));
        echo[i].mask = digitalPinToBitMask(ECHO[i]);
        latest[i].sensor = i;
        latest[i].status = eeec::SONAR_NO_ECHO;  // nothing measured yet
        latest[i].distance_mm = 0;
        measured[i] = false;
        bad_streak[i] = 0;
        attachInterrupt(digitalPinToInterrupt(ECHO[i]), ISRS[i], CHANGE);
    }
    apply_config();
    core.set_config_policy(config_policy);
    core.begin(THALAMUS_SERIAL_BAUD);
    peer.begin(THALAMUS_PEER_BAUD);
    wdt_enable(WDTO_250MS);
}

void loop() {
    const uint32_t now_ms = millis();
    pass_ms = now_ms;
    core.tick(now_ms);
    while (core.next_frame()) {
        // the only board-specific request: the latest readings now (none fresh)
        P::Request req;
        if (core.frame().get(req) && req.message_id == P::SonarReadings::ID) {
            send_readings(micros(), 0, false);
        }
    }
    // the motor board's status: one frame per pass at most (it sends one every 50 ms)
    if (peer.next_frame(eeec::BoardCore::RX_BYTES_PER_PASS)) {
        P::MotorStatus m;
        if (peer.frame().get(m)) { motor_link.heard(m.failsafe_state == P::FailsafeState::armed, millis()); }
    }
    motor_link.vehicle_armed(millis());  // every pass: the silence latches (link_policy.h)
    if (config.generation() != applied_generation) { apply_config(); }

    SonarReading r;
    // the edges first, then the clock: an echo edge stamped in between is then earlier than
    // now_us, never later (a later one read as a pulse ~71 minutes long: "clear road")
    const eeec::EchoCapture cap = snapshot(sched.active());
    const uint32_t now_us = micros();
    const SonarScheduler::Action a = sched.poll(now_us, cap, &r);
    switch (a.kind) {
        case SonarScheduler::TRIGGER_HIGH:
            noInterrupts();
            echo[a.sensor].flags = 0;
            interrupts();
            digitalWrite(TRIG[a.sensor], HIGH);
            break;
        case SonarScheduler::TRIGGER_LOW:
            digitalWrite(TRIG[a.sensor], LOW);
            break;
        case SonarScheduler::READING:
            publish(r);
            break;
        default:
            break;
    }

    // LED: blinks at 1 Hz while the loop runs; stays lit while a sensor is faulty
    if (led_blink.due(now_ms)) {
        digitalWrite(THALAMUS_LED_PIN, faulty_mask ? HIGH : !digitalRead(THALAMUS_LED_PIN));
    }
    eeec::idle_until_interrupt(work_waiting);
}
