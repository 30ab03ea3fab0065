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
#define SONAR_RIGHT_ECHO_PIN 20 /* not D18: that is TX1, the link to the motor board */
#define SONAR_RIGHT_ECHO_PORT 'D'
#define SONAR_RIGHT_ECHO_BIT 1
#define SONAR_RIGHT_ECHO_INT 1

/* on-board LED: toggles with every heartbeat (1 Hz blink = alive) */
#define THALAMUS_LED_PIN 13
#define THALAMUS_LED_PORT 'B'
#define THALAMUS_LED_BIT 7

/* host link: UART0 (USB on the Mega), 8N1 */
#define THALAMUS_SERIAL_UART 0
#define THALAMUS_SERIAL_BAUD 115200

/* link to the motor board: UART1 (Serial1), 8N1, crossed over and grounds
 * joined. Every SonarReadings goes out here too; MotorStatus frames from the
 * motor board come in (its armed state locks the sonar settings). */
#define THALAMUS_PEER_UART 1
#define THALAMUS_PEER_BAUD 115200
#define THALAMUS_PEER_TX_PIN 18 /* TXD1 -> motor D19 (RXD1) */
#define THALAMUS_PEER_TX_PORT 'D'
#define THALAMUS_PEER_TX_BIT 3
#define THALAMUS_PEER_RX_PIN 19 /* RXD1 <- motor D18 (TXD1) */
#define THALAMUS_PEER_RX_PORT 'D'
#define THALAMUS_PEER_RX_BIT 2

#endif
