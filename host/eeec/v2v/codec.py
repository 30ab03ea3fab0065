"""FearMessage <-> one FearBroadcast frame (the generated protocol's layout, CRC and schema hash).

Cheap on purpose (the SUMO co-simulation encodes and accepts ~10,000 a simulated
second): the payload is packed with one struct built from the generated
`FearBroadcast.SPECS`, framed with the protocol's own CRC-16 and COBS, and a
datagram is checked in the decoder's order (COBS, length, CRC, schema, length,
id, size, field ranges) without building a stream decoder per datagram.
`tests/v2v` checks the bytes against `eeec.protocol.encode` and the decoder.
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from eeec.protocol import HEADER_SIZE, SCHEMA_HASH16, BoardRole, FearBroadcast
from eeec.protocol.framing import CobsError, cobs_decode, cobs_encode, crc16

_TYPES = {"u8": "B", "i8": "b", "u16": "H", "i16": "h", "u32": "I", "i32": "i"}
_SPECS = FearBroadcast.SPECS
_NAMES = tuple(s.name for s in _SPECS)
# the generated layout, in definition order; the code below names the fields it expects
assert _NAMES == ("vehicle_id", "seq", "time_ms", "level", "intensity_permille", "speed_cm_s", "braking"), _NAMES
_PAYLOAD = struct.Struct("<" + "".join(_TYPES[s.prim] for s in _SPECS))
assert _PAYLOAD.size == FearBroadcast.SIZE
_RANGES = {s.name: (s.min, s.max) for s in _SPECS}
_LEVEL_MAX = _RANGES["level"][1]
_INTENSITY_MAX = _RANGES["intensity_permille"][1]
_BRAKING_MAX = _RANGES["braking"][1]
_HEADER = struct.Struct("<HBBBB")
_HOST = int(BoardRole.HOST)
_ID = FearBroadcast.ID
_RAW_LEN = HEADER_SIZE + FearBroadcast.SIZE + 2
_CRC = struct.Struct("<H")


class V2VError(ValueError):
    """A datagram that is not one valid FearBroadcast frame. `reason` is "malformed";
    `detail` says what was wrong (bad COBS, CRC, schema hash, length, id, field range)."""

    def __init__(self, reason: str, detail: str = "") -> None:
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason
        self.detail = detail


@dataclass(frozen=True, slots=True)
class FearMessage:
    """One vehicle's fear expression as its neighbours see it.

    vehicle_id 0..2^32-1; seq 0..65535 (per sender, wraps); t_s the sender's clock (s,
    carried in ms, wraps every ~49.7 days); level 0 (Very Low) .. 4 (Very High);
    intensity 0..1 (carried in permille); speed_mps the sender's speed magnitude
    (carried in cm/s, saturating at 655.35 m/s); braking while it brakes."""

    vehicle_id: int
    seq: int
    t_s: float
    level: int
    intensity: float
    speed_mps: float
    braking: bool


def _malformed(detail: str) -> V2VError:
    return V2VError("malformed", detail)


def encode(msg: FearMessage) -> bytes:
    """One datagram: the FearBroadcast frame (both COBS delimiters included), sender host,
    header seq = the low byte of msg.seq. ValueError for an id or level out of range;
    intensity is clamped to 0..1 and speed to 0..655.35 m/s (its magnitude)."""
    vid, level = msg.vehicle_id, msg.level
    if not 0 <= vid <= 0xFFFFFFFF:
        raise ValueError(f"FearMessage.vehicle_id = {vid!r}: must be 0..4294967295")
    if not 0 <= level <= _LEVEL_MAX or level != int(level):
        raise ValueError(f"FearMessage.level = {level!r}: must be 0..{_LEVEL_MAX}")
    inten, speed, t = msg.intensity, msg.speed_mps, msg.t_s
    if not (math.isfinite(inten) and math.isfinite(speed) and math.isfinite(t)):
        raise ValueError(f"FearMessage has a non-finite number: {msg!r}")
    permille = 0 if inten <= 0.0 else _INTENSITY_MAX if inten >= 1.0 else int(inten * 1000.0 + 0.5)
    cm_s = int(abs(speed) * 100.0 + 0.5)
    if cm_s > 0xFFFF:
        cm_s = 0xFFFF
    seq = msg.seq & 0xFFFF
    body = _HEADER.pack(SCHEMA_HASH16, _HOST, seq & 0xFF, _ID, FearBroadcast.SIZE) + _PAYLOAD.pack(
        vid, seq, int(round(t * 1000.0)) & 0xFFFFFFFF, int(level), permille, cm_s, 1 if msg.braking else 0)
    return b"\x00" + cobs_encode(body + _CRC.pack(crc16(body))) + b"\x00"


def decode(data: bytes) -> FearMessage:
    """The FearMessage of one datagram; V2VError("malformed", detail) for anything else
    (one frame per datagram: its delimiters optional, nothing around them)."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise _malformed(f"not bytes: {type(data).__name__}")
    chunk = bytes(data)
    if chunk[:1] == b"\x00":
        chunk = chunk[1:]
    if chunk[-1:] == b"\x00":
        chunk = chunk[:-1]
    if not chunk:
        raise _malformed("empty datagram")
    if b"\x00" in chunk:
        raise _malformed("more than one frame (a 0x00 inside)")
    if len(chunk) > _RAW_LEN + 2:
        raise _malformed(f"{len(chunk)} bytes: too long for a FearBroadcast")
    try:
        raw = cobs_decode(chunk)
    except CobsError as exc:
        raise _malformed(f"cobs: {exc}") from None
    if len(raw) < HEADER_SIZE + 2:
        raise _malformed(f"length: {len(raw)} bytes, shorter than header + CRC")
    body = raw[:-2]
    got = raw[-2] | (raw[-1] << 8)
    if crc16(body) != got:
        raise _malformed("crc mismatch")
    hash16, _sender, _fseq, msg_id, plen = _HEADER.unpack_from(raw)
    if hash16 != SCHEMA_HASH16:
        raise _malformed(f"schema mismatch: theirs 0x{hash16:04x}, ours 0x{SCHEMA_HASH16:04x}")
    if plen != len(body) - HEADER_SIZE:
        raise _malformed(f"length: payload_len {plen}, {len(body) - HEADER_SIZE} bytes present")
    if msg_id != _ID:
        raise _malformed(f"message id 0x{msg_id:02x}, not FearBroadcast (0x{_ID:02x})")
    if plen != FearBroadcast.SIZE:
        raise _malformed(f"length: payload {plen} bytes, FearBroadcast has {FearBroadcast.SIZE}")
    vid, seq, time_ms, level, permille, cm_s, braking = _PAYLOAD.unpack_from(body, HEADER_SIZE)
    if level > _LEVEL_MAX or permille > _INTENSITY_MAX or braking > _BRAKING_MAX:
        raise _malformed(f"field out of range: level {level}, intensity_permille {permille}, braking {braking}")
    return FearMessage(vid, seq, time_ms / 1000.0, level, permille / 1000.0, cm_s / 100.0, braking == 1)
