/* Pin map of the motor board: Arduino Mega 2560.
 *
 * Plain #defines, includable from C (the simavr harness uses the same map)
 * and from the sketch. For every signal: the Arduino pin number (_PIN), the
 * AVR port letter (_PORT) and bit (_BIT); for interrupt inputs also the
 * hardware external interrupt number (_INT, vector INTn_vect).
 * firmware/README.md holds the wiring table; a test checks that table, these
 * numbers and the Arduino variant's port map agree.
 *
 * PWM: Timer/Counter 4, mode 14 (fast PWM, TOP = ICR4), prescaler 1:
 * f = 16 MHz / (ICR4 + 1) = 20 kHz, non-inverting on OC4A (D6). Duty is
 * (OCR4A + 1) / (ICR4 + 1) while COM4A1 is set; OCR4A = 0 would still give a
 * one-cycle pulse per period, so 0 % duty clears COM4A1:0 (OC4A disconnected)
 * and drives the pin low. 100 % is OCR4A = ICR4.
 * Direction and brake (D7, D8) are plain outputs: OC4B/OC4C stay disconnected.
 */
#ifndef EEEC_MOTOR_PINS_H
#define EEEC_MOTOR_PINS_H

#define MOTOR_PWM_PIN 6
#define MOTOR_PWM_PORT 'H'
#define MOTOR_PWM_BIT 3
#define MOTOR_PWM_TIMER 4
#define MOTOR_PWM_CHANNEL 'A' /* OC4A, compare register OCR4A */
#define MOTOR_PWM_TOP 799     /* ICR4 */
#define MOTOR_PWM_HZ 20000

/* high = reverse */
#define MOTOR_DIR_PIN 7
#define MOTOR_DIR_PORT 'H'
#define MOTOR_DIR_BIT 4

/* active high: high = brake applied (also the state in failsafe and at reset
 * once setup() runs; wire a pull-up on the driver's brake input so the motor
 * is braked while the MCU is in reset too) */
#define MOTOR_BRAKE_PIN 8
#define MOTOR_BRAKE_PORT 'H'
#define MOTOR_BRAKE_BIT 5

/* wheel encoder: channel A interrupts on its rising edge (one tick per slot),
 * channel B read in the ISR for the direction (quadrature mode); both have the
 * internal pull-up */
#define ENCODER_A_PIN 2
#define ENCODER_A_PORT 'E'
#define ENCODER_A_BIT 4
#define ENCODER_A_INT 4
#define ENCODER_B_PIN 3
#define ENCODER_B_PORT 'E'
#define ENCODER_B_BIT 5
#define ENCODER_B_INT 5 /* unused as an interrupt: read as a plain input */

/* fear indicator (paper step 6a, fear expression): a PWM LED or brake-light
 * lamp driver on OC5A (D46). Timer/Counter 5, mode 14 (fast PWM, TOP = ICR5),
 * prescaler 8: f = 16 MHz / 8 / (ICR5 + 1) = 1 kHz (no flicker), 2000 steps,
 * duty (OCR5A + 1) / (ICR5 + 1), 0 % = OC5A disconnected and the pin low, as
 * for the motor PWM. Brightness by fear level, the stale blink and the
 * failsafe display: lib/eeec_logic/src/fear_display.h. Timer 0 (millis) and
 * Timer 4 (motor PWM) are not touched; OC5B/OC5C (D45/D44) stay plain pins. */
#define FEAR_LED_PIN 46
#define FEAR_LED_PORT 'L'
#define FEAR_LED_BIT 3
#define FEAR_LED_TIMER 5
#define FEAR_LED_CHANNEL 'A' /* OC5A, compare register OCR5A */
#define FEAR_LED_PRESCALER 8
#define FEAR_LED_TOP 1999    /* ICR5 */
#define FEAR_LED_HZ 1000

/* on-board LED: on = armed, blinking 2 Hz = failsafe */
#define MOTOR_LED_PIN 13
#define MOTOR_LED_PORT 'B'
#define MOTOR_LED_BIT 7

/* host link: UART0 (USB on the Mega), 8N1 */
#define MOTOR_SERIAL_UART 0
#define MOTOR_SERIAL_BAUD 115200

/* link to the thalamus: UART1 (Serial1), 8N1, crossed over and grounds
 * joined. The thalamus's SonarReadings come in here (the envelope's own
 * front data, whatever the host says); every MotorStatus goes out here too. */
#define MOTOR_PEER_UART 1
#define MOTOR_PEER_BAUD 115200
#define MOTOR_PEER_TX_PIN 18 /* TXD1 -> thalamus D19 (RXD1) */
#define MOTOR_PEER_TX_PORT 'D'
#define MOTOR_PEER_TX_BIT 3
#define MOTOR_PEER_RX_PIN 19 /* RXD1 <- thalamus D18 (TXD1) */
#define MOTOR_PEER_RX_PORT 'D'
#define MOTOR_PEER_RX_BIT 2

#endif
