// Harness test sketch (not the eeec firmware): pings the front, left and right
// sonars in turn every 40 ms (10 µs trigger pulse) and times each echo in an
// INT pin-change ISR with micros(). Reports one line per ping on Serial
// (115200 8N1): "s <front|left|right> <echo µs> <µs from trigger to rise>"
// or "s <name> none" when no echo rose within 30 ms.
#include <Arduino.h>

#include "pins.h"

struct Sonar {
    const char *name;
    uint8_t trig, echo;
};
static const Sonar SONARS[3] = {
    {"front", SONAR_FRONT_TRIG_PIN, SONAR_FRONT_ECHO_PIN},
    {"left", SONAR_LEFT_TRIG_PIN, SONAR_LEFT_ECHO_PIN},
    {"right", SONAR_RIGHT_TRIG_PIN, SONAR_RIGHT_ECHO_PIN},
};

static volatile uint32_t rise_us, fall_us;
static volatile bool rose, fell;
static volatile uint8_t active;

static void edge(uint8_t i)
{
    if (i != active) return;
    uint32_t now = micros();
    if (digitalRead(SONARS[i].echo)) { rise_us = now; rose = true; }
    else if (rose) { fall_us = now; fell = true; }
}
static void edge0() { edge(0); }
static void edge1() { edge(1); }
static void edge2() { edge(2); }

void setup()
{
    Serial.begin(115200);
    void (*isr[3])() = {edge0, edge1, edge2};
    for (uint8_t i = 0; i < 3; i++) {
        pinMode(SONARS[i].trig, OUTPUT);
        pinMode(SONARS[i].echo, INPUT);
        attachInterrupt(digitalPinToInterrupt(SONARS[i].echo), isr[i], CHANGE);
    }
}

void loop()
{
    static uint8_t next;
    static uint32_t last_ping;
    if (millis() - last_ping < 40) return;
    last_ping = millis();
    uint8_t i = next;
    next = (next + 1) % 3;
    noInterrupts();
    active = i; rose = fell = false;
    interrupts();
    digitalWrite(SONARS[i].trig, HIGH);
    delayMicroseconds(10);
    digitalWrite(SONARS[i].trig, LOW);
    uint32_t trig_us = micros();
    while (!fell && micros() - trig_us < 30000) {}
    Serial.print("s ");
    Serial.print(SONARS[i].name);
    if (fell) {
        Serial.print(' ');
        Serial.print(fall_us - rise_us);
        Serial.print(' ');
        Serial.println(rise_us - trig_us);
    } else {
        Serial.println(" none");
    }
    active = 0xFF;
}
