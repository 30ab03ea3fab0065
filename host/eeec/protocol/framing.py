"""CRC-16/CCITT-FALSE and COBS, the byte-level half of the eeec framing."""
from __future__ import annotations

import binascii


def _make_table() -> list[int]:
    table = []
    for i in range(256):
        crc = i << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return table


_TABLE = _make_table()


def crc16_reference(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE, table-driven in Python: the definition `crc16` is checked against."""
    for b in data:
        crc = ((crc << 8) & 0xFF00) ^ _TABLE[(crc >> 8) ^ b]
    return crc


def crc16(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, xorout 0 (check 0x29B1).
    binascii.crc_hqx is exactly this CRC, in C (every frame both ways goes through it)."""
    return binascii.crc_hqx(data, crc)


def cobs_encode(data: bytes) -> bytes:
    """COBS without the trailing delimiter; the result contains no 0x00."""
    out = bytearray()
    # a block per run of non-zero bytes (bytes.split is C); a block of 254 bytes or more is
    # cut into 0xFF-coded pieces of 254, which imply no zero after them
    for block in bytes(data).split(b"\x00"):
        while len(block) >= 254:
            out.append(0xFF)
            out += block[:254]
            block = block[254:]
        out.append(len(block) + 1)
        out += block
    return bytes(out)


class CobsError(ValueError):
    """Malformed COBS (a block that runs past the end, or a 0x00 inside)."""


def cobs_decode(data: bytes) -> bytes:
    """Inverse of cobs_encode for one frame without its delimiter."""
    n = len(data)
    if n and 0 not in data:
        # The common case, every frame: without 0xFF codes the decoded bytes are the input with
        # each code byte after the first turned into the zero it stands for (no per-block copies).
        # Anything else (an error, a 254-byte block) takes the block loop below.
        buf = bytearray(data)
        i = buf[0]
        while i < n:
            code = buf[i]
            if code == 0xFF:
                break
            buf[i] = 0
            i += code
        if i == n and buf[0] != 0xFF:
            del buf[0]
            return bytes(buf)
    return _cobs_decode_blocks(data)


def _cobs_decode_blocks(data: bytes) -> bytes:
    """COBS decoding block by block: the definition, and what names the error of a bad frame."""
    if not data:
        raise CobsError("empty frame")
    n = len(data)
    out = bytearray()
    i = 0
    while i < n:
        code = data[i]
        if code == 0:
            raise CobsError(f"0x00 inside the frame at {i}")
        end = i + code
        if end > n:
            raise CobsError(f"block at {i} needs {code - 1} bytes, {n - i - 1} left")
        block = data[i + 1:end]
        if 0 in block:
            raise CobsError("0x00 inside the frame")
        out += block
        i = end
        if code != 0xFF and i < n:
            out.append(0)
    return bytes(out)
