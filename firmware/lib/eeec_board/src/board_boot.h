// Early-boot helpers shared by both sketches (AVR only).
//
// A function in .init3 runs before the C runtime initialises .data/.bss and
// before main(): it saves MCUSR (the reset cause), clears it and disables the
// watchdog, as avr-libc recommends (a watchdog reset leaves the watchdog
// running with its shortest timeout, which would reset the board again while
// it boots). It also paints the free RAM so the lowest free RAM ever seen
// can be measured later.
#ifndef EEEC_BOARD_BOOT_H
#define EEEC_BOARD_BOOT_H

#include <stdint.h>

namespace eeec {

// MCUSR as it was at reset (WDRF, BORF, EXTRF, PORF bits).
uint8_t reset_flags();
// The protocol's ResetCause value of reset_flags() (watchdog wins over the others).
uint8_t reset_cause();
// True when the last reset was the watchdog's.
bool watchdog_reset();
// Bytes between the heap start and the deepest stack use since boot.
// Scans the painted area: ~2 ms worst case, call it rarely (heartbeat).
uint16_t free_ram_min();

}  // namespace eeec

#endif
