// Idle sleep between loop passes (AVR only).
//
// When a pass leaves nothing waiting, the CPU stops in SLEEP_MODE_IDLE until the next
// interrupt: the timers, the UARTs and the pin interrupts run on, and any of them wakes it
// (timer 0's tick every IDLE_TICK_US, which is millis(); a UART byte in or out; an echo or
// encoder edge). A battery platform draws less, and simavr skips a sleeping core's cycles.
// The watchdog runs on in idle: a loop that hangs still resets the board, and a sleep that
// never woke would too.
#ifndef EEEC_BOARD_IDLE_H
#define EEEC_BOARD_IDLE_H

#include <stdint.h>

namespace eeec {

// Timer 0 overflows (the Arduino core's millis() tick: prescaler 64, 256 counts) this often:
// the longest an idle sleep lasts.
const uint32_t IDLE_TICK_US = 64UL * 256UL / (F_CPU / 1000000UL);

// Sleeps until the next interrupt, unless work_waiting() says a pass has work now. It is
// called with interrupts off, and the sleep follows the re-enabling of interrupts at once
// (sei; sleep: no interrupt is taken in between), so an interrupt that comes after the check
// wakes the sleep at once instead of waiting for the next one. True when it slept.
bool idle_until_interrupt(bool (*work_waiting)());

// Stops the 16-bit timers (and timer 2) whose bit is set in `timers` (bit n = timer n, 1..5).
// The Arduino core's init() starts each in 8-bit PWM mode for analogWrite(), which the eeec
// sketches do not use: nothing of theirs runs on them (no interrupt enabled, no pin driven), but
// each draws power, and simavr emulates every overflow of every running timer, which costs an
// emulated board more than its sleeping CPU does. Timer 0 (millis, micros) is never stopped.
const uint8_t TIMER_1 = 1u << 1;
const uint8_t TIMER_2 = 1u << 2;
const uint8_t TIMER_3 = 1u << 3;
const uint8_t TIMER_4 = 1u << 4;
const uint8_t TIMER_5 = 1u << 5;
void stop_timers(uint8_t timers);

}  // namespace eeec

#endif
