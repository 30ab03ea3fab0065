/* Pin map of the thalamus (sonar) board: Arduino Mega 2560.
 *
 * Plain #defines, includable from C (the simavr harness uses the same map)
 * and from the sketch. For every signal: the Arduino pin number (_PIN), the
 * AVR port letter (_PORT) and bit (_BIT); for echo inputs also the hardware
 * external interrupt number (_INT, vector INTn_vect). Echo lines sit on the
 * INT pins 2, 3, 18-21 (not PORTK pin-change interrupts, which simavr does
 * not model). firmware/README.md holds the wiring table; a test checks that
 * table, these numbers and the Arduino variant's port map agree.
 */
#ifndef EEEC_THALAMUS_PINS_H
#define EEEC_THALAMUS_PINS_H

#define THALAMUS_SONAR_COUNT 3 /* index 0 front, 1 left, 2 right */

#define SONAR_FRONT_TRIG_PIN 22
#define SONAR_FRONT_TRIG_PORT 'A'
#define SONAR_FRONT_TRIG_BIT 0
#define SONAR_FRONT_ECHO_PIN 2
#define SONAR_FRONT_ECHO_PORT 'E'
#define SONAR_FRONT_ECHO_BIT 4
#define SONAR_FRONT_ECHO_INT 4

#define SONAR_LEFT_TRIG_PIN 24
#define SONAR_LEFT_TRIG_PORT 'A'
#define SONAR_LEFT_TRIG_BIT 2
#define SONAR_LEFT_ECHO_PIN 3
#define SONAR_LEFT_ECHO_PORT 'E'
#define SONAR_LEFT_ECHO_BIT 5
#define SONAR_LEFT_ECHO_INT 5

#define SONAR_RIGHT_TRIG_PIN 26
#define SONAR_RIGHT_TRIG_PORT 'A'
#define SONAR_RIGHT_TRIG_BIT 4
#define SONAR_RIGHT_ECHO_PIN 18
#define SONAR_RIGHT_ECHO_PORT 'D'
#define SONAR_RIGHT_ECHO_BIT 3
#define SONAR_RIGHT_ECHO_INT 3

/* on-board LED: toggles with every heartbeat (1 Hz blink = alive) */
#define THALAMUS_LED_PIN 13
#define THALAMUS_LED_PORT 'B'
#define THALAMUS_LED_BIT 7

/* host link: UART0 (USB on the Mega), 8N1 */
#define THALAMUS_SERIAL_UART 0
#define THALAMUS_SERIAL_BAUD 115200

#endif
