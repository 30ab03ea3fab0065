// Motor board (Arduino Mega 2560): MotorCommand -> PWM, direction, brake;
// FearState -> the fear indicator (PWM LED on D46).
//
// Thin glue: the failsafe state machine and the comfort ramps are in
// lib/eeec_logic (unit-tested natively, and run by the bench through the C
// API); the link, heartbeat, Identify and config handling in lib/eeec_board.
//
// PWM: Timer 4 in mode 14 (fast PWM, TOP = ICR4) at 20 kHz on OC4A (D6),
// configured here rather than with analogWrite(), whose phase-correct 8-bit
// mode at 490 Hz is audible and invisible to simavr. Brake: active high.
// Fear indicator: Timer 5 in mode 14 at 1 kHz on OC5A (D46); what it shows
// (level, stale, failsafe) is lib/eeec_logic's FearDisplay.
// Watchdog: 250 ms; a watchdog reset comes back as failsafe(watchdog_reset).
// Serial1 is the link to the thalamus (peer_link.h): its SonarReadings come in
// there (the envelope's own front data, whatever the host says), and every
// MotorStatus goes out there too (the thalamus locks its settings while armed).
// Each loop pass does bounded work on both ports, so the logic steps at least
// every pass (well under a millisecond) even under a sustained byte burst.
// Between passes with nothing waiting the CPU sleeps until the next interrupt
// (board_idle.h): timer 0's tick wakes it for every millis() step of the logic,
// a UART byte or an encoder edge at once.
#include <Arduino.h>
#include <avr/io.h>
#include <avr/wdt.h>

#include "board_boot.h"
#include "board_config.h"
#include "board_core.h"
#include "board_idle.h"
#include "eeec_protocol.h"
#include "fear_display.h"
#include "link_policy.h"
#include "motor_logic.h"
#include "peer_link.h"
#include "pins.h"
#include "wheel_speed.h"

namespace P = eeec::proto;

// the timer's TOP and the PWM frequency both live in pins.h: they must agree with the clock
static_assert(static_cast<uint32_t>(F_CPU) / (MOTOR_PWM_TOP + 1UL) == MOTOR_PWM_HZ,
              "MOTOR_PWM_TOP does not give MOTOR_PWM_HZ at this F_CPU (prescaler 1, fast PWM)");
static_assert(static_cast<uint32_t>(F_CPU) / FEAR_LED_PRESCALER / (FEAR_LED_TOP + 1UL) == FEAR_LED_HZ,
              "FEAR_LED_TOP does not give FEAR_LED_HZ at this F_CPU (prescaler 8, fast PWM)");
static_assert(FEAR_LED_TIMER == 5 && FEAR_LED_CHANNEL == 'A' && FEAR_LED_PRESCALER == 8,
              "fear_led_init() programs Timer 5 channel A with prescaler 8");

namespace {

eeec::ConfigStore config(eeec::MOTOR_SCHEMA);
eeec::BoardCore core(P::BoardRole::motor, config);
eeec::PeerLink peer(Serial1, P::BoardRole::motor, P::BoardRole::thalamus, P::SonarReadings::ID);
eeec::MotorLogic logic;
eeec::WheelSpeed wheel(EEEC_WHEEL_UM_PER_TICK);
eeec::Periodic status_timer(50);
eeec::Periodic led_blink(250);
uint16_t applied_generation = 0xFFFF;
bool was_armed = false;
uint8_t reported_rule = eeec::ENV_NONE;  // the envelope rule last reported (Event envelope_clip)
// the MotorStatus just sent to the host goes to the thalamus in the next loop pass: encoding
// and writing a frame costs about a millisecond, two in one pass would hold the logic's step
P::MotorStatus peer_status;
bool peer_status_pending = false;
eeec::FearDisplay fear;
eeec::FearDisplayOut fear_out = {0, eeec::FEAR_SHOW_STALE, 0};
uint16_t fear_duty_now = 0xFFFF;  // forces the first write
uint16_t pwm_now = 0xFFFF;  // forces the first write
int16_t speed_mm_s = 0;
int32_t odometer_mm = 0;

// ---- encoder (channel A rising edges; B gives the direction in quadrature mode)
volatile int32_t enc_ticks = 0;
volatile int8_t enc_dir = 1;  // single channel: sign of the applied throttle
volatile uint8_t* enc_b_in;
uint8_t enc_b_mask;

void isr_encoder() {
#if EEEC_ENCODER_MODE == 2
    enc_ticks += eeec::quadrature_step(true, (*enc_b_in & enc_b_mask) != 0);
#else
    enc_ticks += enc_dir;
#endif
}

// what the idle sleep checks (work_waiting): the clock and count this pass's step saw
uint32_t pass_ms;
int32_t pass_ticks;
// host bytes were waiting when this pass began: while the host talks the passes run back to
// back, as a loop that never sleeps runs them (the step of a long reply pass is not delayed)
bool host_talked;

int32_t ticks_now() {
    noInterrupts();
    const int32_t t = enc_ticks;
    interrupts();
    return t;
}

// ---- PWM on Timer 4, mode 14 (WGM43:0 = 1110), prescaler 1
void pwm_init() {
    pinMode(MOTOR_PWM_PIN, OUTPUT);
    digitalWrite(MOTOR_PWM_PIN, LOW);
    TCCR4A = 0;
    TCCR4B = 0;
    TCNT4 = 0;
    ICR4 = MOTOR_PWM_TOP;
    OCR4A = 0;
    TCCR4A = _BV(WGM41);
    TCCR4B = _BV(WGM43) | _BV(WGM42) | _BV(CS40);
}

void pwm_write(uint16_t permille) {
    if (permille == pwm_now) { return; }
    pwm_now = permille;
    if (permille == 0) {
        // fast PWM with OCR = 0 still gives a 1-cycle pulse: disconnect OC4A instead
        TCCR4A &= static_cast<uint8_t>(~(_BV(COM4A1) | _BV(COM4A0)));
        digitalWrite(MOTOR_PWM_PIN, LOW);
        return;
    }
    if (permille > 1000) { permille = 1000; }
    // duty = (OCR4A + 1) / (TOP + 1)
    uint32_t ocr = (static_cast<uint32_t>(permille) * (MOTOR_PWM_TOP + 1u) + 500u) / 1000u;
    ocr = ocr ? ocr - 1u : 0u;
    OCR4A = static_cast<uint16_t>(ocr);  // double-buffered: takes effect at BOTTOM
    TCCR4A |= _BV(COM4A1);
}

// ---- fear indicator on Timer 5, mode 14 (WGM53:0 = 1110), prescaler 8
void fear_led_init() {
    pinMode(FEAR_LED_PIN, OUTPUT);
    digitalWrite(FEAR_LED_PIN, LOW);
    TCCR5A = 0;
    TCCR5B = 0;
    TCNT5 = 0;
    ICR5 = FEAR_LED_TOP;
    OCR5A = 0;
    TCCR5A = _BV(WGM51);
    TCCR5B = _BV(WGM53) | _BV(WGM52) | _BV(CS51);
}

void fear_led_write(uint16_t permille) {
    if (permille == fear_duty_now) { return; }
    fear_duty_now = permille;
    if (permille == 0) {  // as pwm_write: OCR = 0 would still light it for one count
        TCCR5A &= static_cast<uint8_t>(~(_BV(COM5A1) | _BV(COM5A0)));
        digitalWrite(FEAR_LED_PIN, LOW);
        return;
    }
    if (permille > 1000) { permille = 1000; }
    uint32_t ocr = (static_cast<uint32_t>(permille) * (FEAR_LED_TOP + 1u) + 500u) / 1000u;
    ocr = ocr ? ocr - 1u : 0u;
    OCR5A = static_cast<uint16_t>(ocr);
    TCCR5A |= _BV(COM5A1);
}

void update_fear(uint32_t now_ms) {
    fear_out = fear.show(now_ms, !logic.failsafe().armed());
    fear_led_write(fear_out.duty_permille);
}

// Pin levels last written (0xFF = unknown): outputs are written only when
// they change, so the loop does not hammer the port registers.
uint8_t brake_now = 0xFF;
uint8_t dir_now = 0xFF;

void write_pin(uint8_t pin, uint8_t level, uint8_t* last) {
    if (*last == level) { return; }
    *last = level;
    digitalWrite(pin, level ? HIGH : LOW);
}

void apply_outputs(const eeec::MotorOutput& o) {
    if (o.brake) {
        pwm_write(0);  // stop driving before braking
        write_pin(MOTOR_BRAKE_PIN, 1, &brake_now);
    } else {
        write_pin(MOTOR_BRAKE_PIN, 0, &brake_now);
    }
    write_pin(MOTOR_DIR_PIN, o.reverse ? 1 : 0, &dir_now);
    if (!o.brake) { pwm_write(o.pwm_permille); }
    enc_dir = o.reverse ? -1 : 1;
}

void track_failsafe() {
    const eeec::Failsafe& fs = logic.failsafe();
    if (fs.armed() == was_armed) { return; }
    was_armed = fs.armed();
    if (was_armed) {
        core.event(P::EventCode::failsafe_cleared, 0);
    } else {
        core.event(P::EventCode::failsafe_entered, fs.reason());
    }
}

// the safety keys stay as they were when the board armed (link_policy.h)
uint8_t config_policy(uint8_t key) {
    return eeec::motor_config_policy(key, logic.failsafe().armed()) == eeec::POLICY_OK
               ? static_cast<uint8_t>(eeec::CFG_OK)
               : static_cast<uint8_t>(eeec::CFG_LOCKED);
}

void apply_config() {
    logic.configure(eeec::motor_params(config));
    status_timer.set_period(eeec::motor_status_interval_ms(config));
    applied_generation = config.generation();
}

void send_status(bool droppable) {
    const eeec::MotorOutput& o = logic.output();
    const eeec::Failsafe& fs = logic.failsafe();
    const uint32_t now = millis();
    const uint32_t age = fs.command_age(now);
    P::MotorStatus m = P::MotorStatus();
    m.board_time_ms = now;
    m.applied_permille = logic.applied();
    m.target_permille = logic.target();
    m.wheel_speed_mm_s = speed_mm_s;
    m.odometer_mm = odometer_mm;
    m.direction = o.pwm_permille == 0 ? P::Direction::stopped
                  : o.reverse         ? P::Direction::reverse
                                      : P::Direction::forward;
    m.brake_state = o.brake ? P::BrakeState::applied : P::BrakeState::released;
    m.brake_level = o.brake_level;
    m.failsafe_state = fs.armed() ? P::FailsafeState::armed : P::FailsafeState::failsafe;
    m.failsafe_reason = static_cast<P::FailsafeReason>(fs.reason());
    m.command_age_ms = age > 0xFFFFu ? 0xFFFFu : static_cast<uint16_t>(age);
    m.last_command_seq = logic.last_command_seq();
    m.fear_level = fear_out.level;
    m.fear_display = static_cast<P::FearDisplay>(fear_out.show);
    m.envelope_rule = static_cast<P::EnvelopeRule>(logic.envelope_rule());
    m.envelope_gap_mm = logic.envelope_gap_mm();
    m.front_age_ms = logic.front_age_ms(now);
    core.send(m, droppable);
    peer_status = m;
    peer_status_pending = true;
}

void update_speed() {
    const int32_t ticks = ticks_now();
    int32_t v = wheel.update(ticks, micros());
    if (v > 32767) { v = 32767; }
    if (v < -32768) { v = -32768; }
    speed_mm_s = static_cast<int16_t>(v);
    odometer_mm = wheel.distance_mm(ticks);
}

void handle(const P::FrameDecoder& f) {
    if (f.msg_id() == P::MotorCommand::ID) {
        P::MotorCommand c;
        if (!f.get(c)) { return; }
        eeec::MotorCommandIn in;
        in.mode = static_cast<uint8_t>(c.mode);
        in.throttle_permille = c.throttle_permille;
        in.brake_level = c.brake_level;
        in.seq = c.command_seq;
        if (logic.command(in, millis()) == eeec::CMD_INVALID) { return; }
        apply_outputs(logic.output());  // emergency_stop acts now, not at the next step
        track_failsafe();
    } else if (f.msg_id() == P::FearState::ID) {
        P::FearState s;
        if (f.get(s) && fear.state(s.level, s.intensity_permille, millis())) { update_fear(millis()); }
    } else if (f.msg_id() == P::Request::ID) {
        P::Request r;
        if (f.get(r) && r.message_id == P::MotorStatus::ID) { send_status(false); }
    }
}

// A SonarReadings from the thalamus on Serial1: the envelope's own front data.
void front_heard(const P::FrameDecoder& f) {
    P::SonarReadings r;
    if (!f.get(r)) { return; }
    eeec::FrontReading front;
    front.status = static_cast<uint8_t>(r.front_status);
    front.distance_mm = r.front_mm;
    front.age_ms = r.front_age_ms;
    front.range_mm = r.range_mm;
    front.echo_age_ms = r.front_echo_age_ms;
    front.fresh = (r.fresh_mask & P::SonarMask::front) != 0;
    logic.front(front, millis());
}

// Which envelope rule clips the host now: reported on every change (none included).
void track_envelope() {
    const uint8_t rule = logic.envelope_rule();
    if (rule == reported_rule) { return; }
    reported_rule = rule;
    core.event(P::EventCode::envelope_clip, rule);
}

// Called by idle_until_interrupt() with interrupts off (so enc_ticks is read whole here):
// is there work for a pass now?
bool work_waiting() {
    if (Serial.available() > 0 || Serial1.available() > 0) { return true; }  // bytes left over
    if (peer_status_pending || host_talked) { return true; }
    if (millis() != pass_ms) { return true; }  // a tick came after the step: step for it
    return enc_ticks != pass_ticks;            // an edge after the step read the count
}

}  // namespace

void setup() {
    // brake first: whatever happens next, the wheels do not turn
    pinMode(MOTOR_BRAKE_PIN, OUTPUT);
    write_pin(MOTOR_BRAKE_PIN, 1, &brake_now);
    pinMode(MOTOR_DIR_PIN, OUTPUT);
    write_pin(MOTOR_DIR_PIN, 0, &dir_now);
    // timers 4 (motor PWM) and 5 (fear indicator) are programmed next, timer 0 is millis()
    eeec::stop_timers(eeec::TIMER_1 | eeec::TIMER_2 | eeec::TIMER_3);
    pwm_init();
    fear_led_init();
    pinMode(MOTOR_LED_PIN, OUTPUT);

#if EEEC_ENCODER_MODE != 0
    pinMode(ENCODER_A_PIN, INPUT_PULLUP);
    pinMode(ENCODER_B_PIN, INPUT_PULLUP);
    enc_b_in = portInputRegister(digitalPinToPort(ENCODER_B_PIN));
    enc_b_mask = digitalPinToBitMask(ENCODER_B_PIN);
    attachInterrupt(digitalPinToInterrupt(ENCODER_A_PIN), isr_encoder, RISING);
#endif

    apply_config();
    core.set_config_policy(config_policy);
    const uint32_t now = millis();
    logic.boot(now, eeec::watchdog_reset() ? eeec::FS_WATCHDOG_RESET : eeec::FS_BOOT);
    apply_outputs(logic.output());
    fear.boot(now);
    update_fear(now);
    core.begin(MOTOR_SERIAL_BAUD);
    peer.begin(MOTOR_PEER_BAUD);
    core.event(P::EventCode::failsafe_entered, logic.failsafe().reason());
    was_armed = false;
    wheel.update(ticks_now(), micros());
    status_timer.restart(now);
    wdt_enable(WDTO_250MS);
}

void loop() {
    uint32_t now_ms = millis();
    host_talked = Serial.available() > 0;
    core.tick(now_ms);
    // bounded (BoardCore: bytes, frames and reply room per pass): the logic below steps
    // every pass, about every millisecond, whatever the host port carries
    while (core.next_frame()) { handle(core.frame()); }
    // the thalamus's readings: one frame per pass at most (it sends one per ping)
    if (peer.next_frame(eeec::BoardCore::RX_BYTES_PER_PASS)) { front_heard(peer.frame()); }
    if (config.generation() != applied_generation) { apply_config(); }

    now_ms = millis();
    pass_ms = now_ms;
    pass_ticks = ticks_now();
    logic.encoder(pass_ticks, now_ms);    // the count, then the step (every pass: the stall check)
    apply_outputs(logic.step(now_ms));
    track_failsafe();
    track_envelope();
    update_fear(now_ms);

    if (peer_status_pending) {
        peer_status_pending = false;
        peer.send(peer_status);
    } else if (status_timer.due(now_ms)) {
        update_speed();
        send_status(true);
    }

    // LED: steady on = armed, 2 Hz blink = failsafe
    if (led_blink.due(now_ms)) {
        digitalWrite(MOTOR_LED_PIN, logic.failsafe().armed() ? HIGH : !digitalRead(MOTOR_LED_PIN));
    }
    eeec::idle_until_interrupt(work_waiting);
}
