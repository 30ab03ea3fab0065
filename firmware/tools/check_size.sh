#!/bin/sh
# check_size.sh ELF FLASH_BUDGET RAM_BUDGET [report]
# Flash = .text + .data (the initial values live in flash too);
# static RAM = .data + .bss + .noinit. Exits 1 when either is over budget.
# With "report", prints one summary line even when within budget.
set -eu
elf=$1 flash_budget=$2 ram_budget=$3 mode=${4:-}
avr-size -A "$elf" | awk -v elf="$(basename "$elf" .tmp)" -v fb="$flash_budget" -v rb="$ram_budget" -v mode="$mode" '
    $1 == ".text"   { text = $2 }
    $1 == ".data"   { data = $2 }
    $1 == ".bss"    { bss = $2 }
    $1 == ".noinit" { noinit = $2 }
    END {
        flash = text + data; ram = data + bss + noinit
        over = 0
        if (flash > fb) { printf "%s: flash %d bytes exceeds the budget of %d\n", elf, flash, fb > "/dev/stderr"; over = 1 }
        if (ram > rb) { printf "%s: static RAM %d bytes (.data+.bss+.noinit) exceeds the budget of %d\n", elf, ram, rb > "/dev/stderr"; over = 1 }
        if (mode == "report" || over)
            printf "%s: flash %d / %d bytes (%.1f%%), static RAM %d / %d bytes (%.1f%%)%s\n", elf, flash, fb, 100.0 * flash / fb, ram, rb, 100.0 * ram / rb, over ? "  OVER BUDGET" : ""
        exit over
    }'
