"""One source of truth for the pin maps: README tables == pins.h == the Mega's port map."""
from __future__ import annotations

import pytest

from .fw_util import FIRMWARE, MEGA_INT_PINS, arduino_port_map, int_macros, readme_table

BOARDS = ("thalamus", "motor")


def _pins(board: str) -> dict[str, int | str]:
    return int_macros(FIRMWARE / board / "pins.h")


@pytest.mark.parametrize("board", BOARDS)
def test_readme_table_matches_pins_h(board):
    macros = _pins(board)
    rows = readme_table(f"pins: {board}")
    for row in rows:
        name = row["macro"].strip("`")
        assert macros.get(f"{name}_PIN") == int(row["pin"]), f"{name}: README pin {row['pin']}"
        port, bit = row["port"][1], int(row["port"][2:])
        assert row["port"][0] == "P"
        assert macros.get(f"{name}_PORT") == port, f"{name}: README port {row['port']}"
        assert macros.get(f"{name}_BIT") == bit, f"{name}: README bit {row['port']}"
        if row["INT"] == "-":
            assert row["dir"] == "out" or f"{name}_INT" not in macros
        else:
            assert macros.get(f"{name}_INT") == int(row["INT"].removeprefix("INT")), name
    documented = {row["macro"].strip("`") for row in rows}
    in_header = {k.removesuffix("_PIN") for k in macros if k.endswith("_PIN")}
    assert in_header == documented, f"pins.h and README disagree: {in_header ^ documented}"


@pytest.mark.parametrize("board", BOARDS)
def test_pins_h_agrees_with_the_arduino_mega_variant(board):
    port_map = arduino_port_map()
    macros = _pins(board)
    for key, pin in macros.items():
        if not key.endswith("_PIN"):
            continue
        name = key.removesuffix("_PIN")
        assert (macros[f"{name}_PORT"], macros[f"{name}_BIT"]) == port_map[pin], name
        if f"{name}_INT" in macros:
            assert MEGA_INT_PINS.get(pin) == macros[f"{name}_INT"], f"{name}: pin {pin} is not INT{macros[f'{name}_INT']}"


@pytest.mark.parametrize("board", BOARDS)
def test_no_pin_is_used_twice_nor_the_serial_pins(board):
    pins = [v for k, v in _pins(board).items() if k.endswith("_PIN")]
    assert len(pins) == len(set(pins))
    assert not {0, 1} & set(pins), "D0/D1 are UART0, the host link"


def test_echo_and_encoder_inputs_are_on_external_interrupt_pins():
    # simavr models INT0-7, not the PORTK pin-change interrupts: the harness relies on this
    thal = _pins("thalamus")
    for s in ("FRONT", "LEFT", "RIGHT"):
        assert thal[f"SONAR_{s}_ECHO_PIN"] in MEGA_INT_PINS
    assert _pins("motor")["ENCODER_A_PIN"] in MEGA_INT_PINS


def test_motor_pwm_pin_is_timer4_channel_a():
    # D6 is OC4A on the Mega; the firmware programs Timer 4 mode 14 with ICR4 = TOP
    m = _pins("motor")
    assert m["MOTOR_PWM_PIN"] == 6 and m["MOTOR_PWM_TIMER"] == 4 and m["MOTOR_PWM_CHANNEL"] == "A"
    assert 16_000_000 // (m["MOTOR_PWM_TOP"] + 1) == m["MOTOR_PWM_HZ"]


def test_both_pin_maps_compile_together_in_c(tmp_path):
    # the simavr harness includes them from C, possibly in one translation unit
    import subprocess
    src = tmp_path / "both.c"
    src.write_text(f'#include "{FIRMWARE}/thalamus/pins.h"\n#include "{FIRMWARE}/motor/pins.h"\n'
                   "int main(void) { return SONAR_FRONT_ECHO_PIN + MOTOR_PWM_PIN - 8; }\n")
    proc = subprocess.run(["gcc", "-std=c99", "-Wall", "-Werror", "-o", str(tmp_path / "a"), str(src)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert subprocess.run([str(tmp_path / "a")]).returncode == 0


@pytest.mark.parametrize("board", BOARDS)
def test_uart1_is_the_link_between_the_boards_and_nothing_else(board):
    # D18/D19 are TXD1/RXD1: an echo or encoder input there would fight the other board's TX
    macros = _pins(board)
    prefix = board.upper()
    assert (macros[f"{prefix}_PEER_TX_PIN"], macros[f"{prefix}_PEER_RX_PIN"]) == (18, 19)
    assert macros[f"{prefix}_PEER_UART"] == 1
    others = {k: v for k, v in macros.items() if k.endswith("_PIN") and "_PEER_" not in k}
    assert not {18, 19} & set(others.values()), others


def test_the_boards_cross_their_uart1_wires():
    thal, mot = _pins("thalamus"), _pins("motor")
    assert thal["THALAMUS_PEER_BAUD"] == mot["MOTOR_PEER_BAUD"]
    rows = {r["macro"].strip("`"): r["connects to"] for r in readme_table("pins: thalamus")}
    assert f"D{mot['MOTOR_PEER_RX_PIN']}" in rows["THALAMUS_PEER_TX"]
    assert f"D{mot['MOTOR_PEER_TX_PIN']}" in rows["THALAMUS_PEER_RX"]
