// Harness test sketch (not the eeec firmware): drives the motor board's pins
// from ASCII commands on Serial (115200 8N1), one per line:
//   p<permille>   PWM duty 0..1000
//   mf / ma       PWM mode: f = fast PWM, TOP = ICR (20 kHz; timers 1, 3, 4, 5),
//                 a = Arduino analogWrite (phase-correct 8-bit, digital at 0/255)
//   d<0|1>        direction pin,  b<0|1> brake pin
//   w             hangs with the watchdog on: the board resets after 15 ms
//   e             replies "enc <signed channel A edges> <micros>" (+1 per edge
//                 with A != B after it, -1 otherwise: the firmware's convention)
// Every command line is answered "ok <line>". With no command for 250 ms
// (from boot on) the brake goes high and the PWM to 0: the failsafe the real
// firmware has, in its simplest form.
#include <Arduino.h>
#include <avr/wdt.h>

#include "pins.h"

static const uint16_t FAST_TOP = 799;   // 16 MHz / 800 = 20 kHz
static const uint32_t TIMEOUT_MS = 250;

struct PwmRegs {
    volatile uint8_t *tccra, *tccrb;
    volatile uint16_t *ocr, *icr;
    uint8_t com1;
};

static bool pwm_regs(uint8_t timer, PwmRegs *r)
{
    switch (timer) {
#define CH(T, C) case TIMER##T##C: *r = {&TCCR##T##A, &TCCR##T##B, &OCR##T##C, &ICR##T, COM##T##C##1}; return true;
        CH(1, A) CH(1, B) CH(1, C) CH(3, A) CH(3, B) CH(3, C)
        CH(4, A) CH(4, B) CH(4, C) CH(5, A) CH(5, B) CH(5, C)
#undef CH
    default: return false;
    }
}

static volatile int32_t enc_edges;
static void on_encoder()
{
    enc_edges += digitalRead(ENCODER_A_PIN) != digitalRead(ENCODER_B_PIN) ? 1 : -1;
}

static bool fast = true;
static uint32_t last_cmd_ms;
static bool failsafe;

static void set_duty(uint16_t permille)
{
    PwmRegs r;
    if (fast && pwm_regs(digitalPinToTimer(MOTOR_PWM_PIN), &r)) {
        *r.icr = FAST_TOP;
        *r.tccra = (*r.tccra & ~0x03) | _BV(1) | _BV(r.com1);   // WGMn1, COM non-inverting
        *r.tccrb = _BV(4) | _BV(3) | _BV(0);                      // WGMn3:2, clk/1 -> mode 14
        *r.ocr = (uint32_t)permille * FAST_TOP / 1000;
    } else {
        analogWrite(MOTOR_PWM_PIN, (uint32_t)permille * 255 / 1000);
    }
}

static void set_mode(bool want_fast)
{
    PwmRegs r;
    if (!want_fast && fast && pwm_regs(digitalPinToTimer(MOTOR_PWM_PIN), &r)) {
        // back to what the Arduino core's init() sets: phase-correct 8-bit, clk/64
        *r.tccra = _BV(0);
        *r.tccrb = _BV(1) | _BV(0);
    }
    fast = want_fast;
}

void setup()
{
    const uint8_t mcusr = MCUSR;
    MCUSR = 0;
    wdt_disable();   // after a watchdog reset it would still be running
    Serial.begin(115200);
    Serial.print("boot ");
    Serial.println(mcusr & _BV(WDRF) ? "watchdog" : "power-on");
    pinMode(MOTOR_PWM_PIN, OUTPUT);
    pinMode(MOTOR_DIR_PIN, OUTPUT);
    pinMode(MOTOR_BRAKE_PIN, OUTPUT);
    pinMode(ENCODER_A_PIN, INPUT_PULLUP);   // as the firmware does
    pinMode(ENCODER_B_PIN, INPUT_PULLUP);
    attachInterrupt(digitalPinToInterrupt(ENCODER_A_PIN), on_encoder, CHANGE);
    last_cmd_ms = millis();
}

static void command(char *line)
{
    char c = line[0];
    long v = atol(line + 1);
    if (c == 'p') set_duty(v < 0 ? 0 : v > 1000 ? 1000 : v);
    else if (c == 'm') set_mode(line[1] != 'a');
    else if (c == 'd') digitalWrite(MOTOR_DIR_PIN, v ? HIGH : LOW);
    else if (c == 'b') digitalWrite(MOTOR_BRAKE_PIN, v ? HIGH : LOW);
    else if (c == 'w') {
        Serial.println("ok w");
        Serial.flush();
        wdt_enable(WDTO_15MS);
        for (;;) {}
    }
    else if (c == 'e') {
        noInterrupts();
        int32_t n = enc_edges;
        interrupts();
        Serial.print("enc ");
        Serial.print(n);
        Serial.print(' ');
        Serial.println(micros());
        return;
    }
    Serial.print("ok ");
    Serial.println(line);
}

void loop()
{
    static char line[24];
    static uint8_t len;
    while (Serial.available()) {
        char ch = Serial.read();
        if (ch == '\n' || ch == '\r') {
            if (len) {
                line[len] = 0;
                len = 0;
                last_cmd_ms = millis();
                failsafe = false;
                command(line);
            }
        } else if (len < sizeof line - 1) {
            line[len++] = ch;
        }
    }
    if (!failsafe && millis() - last_cmd_ms > TIMEOUT_MS) {
        failsafe = true;
        set_duty(0);
        digitalWrite(MOTOR_BRAKE_PIN, HIGH);
        Serial.println("failsafe");
    }
}
