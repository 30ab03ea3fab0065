#include "board_idle.h"

#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>

namespace eeec {

bool idle_until_interrupt(bool (*work_waiting)()) {
    set_sleep_mode(SLEEP_MODE_IDLE);
    cli();
    if (work_waiting()) {
        sei();
        return false;
    }
    sleep_enable();
    sei();  // the instruction after sei runs before any pending interrupt: the sleep itself
    sleep_cpu();
    sleep_disable();
    return true;
}

void stop_timers(uint8_t timers) {
    // no clock source (CS bits 0): the counter stops where it is
    if (timers & TIMER_1) { TCCR1B = 0; }
    if (timers & TIMER_2) { TCCR2B = 0; }
    if (timers & TIMER_3) { TCCR3B = 0; }
    if (timers & TIMER_4) { TCCR4B = 0; }
    if (timers & TIMER_5) { TCCR5B = 0; }
}

}  // namespace eeec
