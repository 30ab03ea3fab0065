#include "board_boot.h"

#include <avr/io.h>
#include <avr/wdt.h>

#include "eeec_protocol.h"

extern uint8_t __heap_start;  // end of .data/.bss/.noinit (linker script)

namespace {
const uint8_t PAINT = 0xC5;
uint8_t mcusr_saved __attribute__((section(".noinit")));
}  // namespace

// Naked and in .init3: no prologue, no return; the stack pointer is set up
// (.init2) but nothing is initialised yet, so this touches only registers,
// .noinit and the free RAM above it.
extern "C" void eeec_early_init(void) __attribute__((naked, used, section(".init3")));
extern "C" void eeec_early_init(void) {
    mcusr_saved = MCUSR;
    MCUSR = 0;
    wdt_disable();
    // SP is still at RAMEND: paint everything below a small margin
    for (uint8_t* p = &__heap_start; p < reinterpret_cast<uint8_t*>(RAMEND - 16); ++p) { *p = PAINT; }
}

namespace eeec {

uint8_t reset_flags() { return mcusr_saved; }

bool watchdog_reset() { return (mcusr_saved & (1 << WDRF)) != 0; }

uint8_t reset_cause() {
    typedef proto::ResetCause R;
    if (mcusr_saved & (1 << WDRF)) { return static_cast<uint8_t>(R::watchdog); }
    if (mcusr_saved & (1 << BORF)) { return static_cast<uint8_t>(R::brown_out); }
    if (mcusr_saved & (1 << EXTRF)) { return static_cast<uint8_t>(R::external); }
    if (mcusr_saved & (1 << PORF)) { return static_cast<uint8_t>(R::power_on); }
    return static_cast<uint8_t>(R::unknown);
}

uint16_t free_ram_min() {
    // The painted gap only shrinks (the stack grows down into it), so after one full scan
    // each call walks down from the last boundary over the bytes the stack has written
    // since. A full scan of ~7 KB takes ~8 ms: once a second in the loop it overflowed the
    // 64-byte UART receive ring at high input rates (bytes lost), so it runs once, from
    // BoardCore::begin, before traffic matters.
    static uint16_t n = 0xFFFF;
    const uint8_t* p = &__heap_start;
    if (n == 0xFFFF) {
        const uint8_t* end = reinterpret_cast<const uint8_t*>(RAMEND);
        n = 0;
        while (p + n < end && p[n] == PAINT) { ++n; }
        return n;
    }
    while (n > 0 && p[n - 1] != PAINT) { --n; }
    return n;
}

}  // namespace eeec
