"""Encoding messages to frames and a streaming, never-raising frame decoder.

Frame on the wire: 0x00 + COBS(header | payload | crc16_le) + 0x00 (the leading delimiter ends any
line noise before the frame, so the frame survives it), header =
schema_hash16 u16 | sender u8 | seq u8 | msg_id u8 | payload_len u8 (see protocol/README.md).
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field, fields
from typing import Callable

from ._base import FieldError, Message
from ._generated import (HEADER_SIZE, MAX_ENCODED, MAX_FRAME, MAX_PAYLOAD, MESSAGES, SCHEMA_HASH, SCHEMA_HASH16,
                         BoardRole, FrameError)
from .framing import CobsError, cobs_decode, cobs_encode, crc16

_HEADER = struct.Struct("<HBBBB")
_CRC = struct.Struct("<H")
_MAX_CHUNK = MAX_ENCODED - 2  # COBS bytes of the longest valid frame, without its two delimiters


def encode_raw(msg_id: int, payload: bytes, seq: int, sender: int = BoardRole.HOST,
               schema_hash16: int = SCHEMA_HASH16, payload_len: int | None = None) -> bytes:
    """Frame arbitrary payload bytes (tools and tests: the overrides make bad frames on purpose)."""
    if len(payload) > MAX_PAYLOAD:
        raise ValueError(f"payload of {len(payload)} bytes exceeds MAX_PAYLOAD {MAX_PAYLOAD}")
    plen = len(payload) if payload_len is None else payload_len
    body = _HEADER.pack(schema_hash16 & 0xFFFF, int(sender) & 0xFF, seq & 0xFF, msg_id & 0xFF, plen & 0xFF) + payload
    return b"\x00" + cobs_encode(body + _CRC.pack(crc16(body))) + b"\x00"


def encode(msg: Message, seq: int, sender: int = BoardRole.HOST) -> bytes:
    """One complete frame (both delimiters included). Raises ValueError naming a bad field or argument."""
    if not isinstance(msg, Message):
        raise TypeError(f"encode() needs a protocol message, got {type(msg).__name__}")
    if not 0 <= int(seq) <= 0xFF:
        raise ValueError(f"seq = {seq}: must be 0..255")
    if not 0 <= int(sender) <= 0xFF:
        raise ValueError(f"sender = {sender}: must be 0..255")
    return encode_raw(msg.ID, msg.pack(), seq, sender)


@dataclass(frozen=True)
class Frame:
    """A decoded, valid frame."""

    sender: BoardRole | int
    seq: int
    message: Message

    @property
    def msg_id(self) -> int:
        return self.message.ID


@dataclass
class DecoderCounters:
    """Every non-empty chunk between delimiters lands in exactly one of the first eight."""

    frames_ok: int = 0
    crc_errors: int = 0
    cobs_errors: int = 0
    length_errors: int = 0
    oversize: int = 0
    schema_mismatches: int = 0
    unknown_ids: int = 0
    invalid_fields: int = 0
    seq_gaps: int = 0      # times a sender's seq did not follow its previous one
    seq_lost: int = 0      # frames missing according to those gaps
    resyncs: int = 0       # good frames that followed rejected bytes
    bytes_in: int = 0

    @property
    def rejected(self) -> int:
        return (self.crc_errors + self.cobs_errors + self.length_errors + self.oversize + self.schema_mismatches
                + self.unknown_ids + self.invalid_fields)

    def as_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


_COUNTER = {
    FrameError.COBS: "cobs_errors", FrameError.LENGTH: "length_errors", FrameError.CRC: "crc_errors",
    FrameError.SCHEMA_MISMATCH: "schema_mismatches", FrameError.UNKNOWN_ID: "unknown_ids",
    FrameError.INVALID_FIELD: "invalid_fields", FrameError.OVERSIZE: "oversize",
}


_ROLES: dict[int, BoardRole] = {int(r): r for r in BoardRole}


def _role(sender: int) -> BoardRole | int:
    return _ROLES.get(sender, sender)   # BoardRole(sender) without the enum call on every frame


@dataclass
class SchemaMismatch:
    """A peer speaks another protocol definition: its frames are refused."""

    local_hash16: int
    remote_hash16: int
    sender: BoardRole | int
    count: int = 1

    def __str__(self) -> str:
        who = self.sender.name.lower() if isinstance(self.sender, BoardRole) else f"sender {self.sender}"
        return (f"schema mismatch: {self.count} frame(s) from {who} carry protocol schema hash16 "
                f"0x{self.remote_hash16:04x}, this side is 0x{self.local_hash16:04x} (full 0x{SCHEMA_HASH:08x}); "
                f"build the firmware and the host from the same protocol/messages.toml")


@dataclass
class Rejection:
    """Why one chunk was dropped (for logs; the decoder keeps only the last one)."""

    error: FrameError
    detail: str
    chunk: bytes = field(repr=False, default=b"")


class Decoder:
    """Streaming decoder: feed any bytes, get the valid frames; garbage is counted, never raised."""

    def __init__(self, on_reject: Callable[[Rejection], None] | None = None) -> None:
        self.counters = DecoderCounters()
        self.schema_mismatch: SchemaMismatch | None = None
        self.last_rejection: Rejection | None = None
        self._on_reject = on_reject
        self._buf = bytearray()
        self._hunting = False   # after an oversize frame: drop bytes up to the next delimiter
        self._dirty = False     # bytes were rejected since the last good frame
        self._last_seq: dict[int, int] = {}

    def reset(self) -> None:
        """Drop a partial frame (after reopening a port); counters are kept."""
        self._buf.clear()
        self._hunting = False

    def feed(self, data: bytes) -> list[Frame]:
        frames: list[Frame] = []
        self.counters.bytes_in += len(data)
        # every piece but the last ends at a delimiter (bytes.split is C: one pass over the data)
        *pieces, tail = bytes(data).split(b"\x00")
        for piece in pieces:
            if self._hunting:
                self._hunting = False   # the rest of an oversize frame, up to this delimiter
                continue
            if self._buf:
                self._buf += piece
                chunk = bytes(self._buf)
                self._buf.clear()
            else:   # the whole chunk is in `data` (the usual case): no copy through the buffer
                chunk = piece
            if chunk:
                frame = self._chunk(chunk)
                if frame is not None:
                    frames.append(frame)
        if not self._hunting:
            self._buf += tail
            if len(self._buf) > _MAX_CHUNK:
                self._reject(FrameError.OVERSIZE, f"more than {_MAX_CHUNK} bytes without a delimiter")
                self._buf.clear()
                self._hunting = True
        return frames

    def _reject(self, error: FrameError, detail: str, chunk: bytes = b"") -> None:
        setattr(self.counters, _COUNTER[error], getattr(self.counters, _COUNTER[error]) + 1)
        self._dirty = True
        self.last_rejection = Rejection(error, detail, chunk)
        if self._on_reject is not None:
            self._on_reject(self.last_rejection)

    def _chunk(self, chunk: bytes) -> Frame | None:
        if len(chunk) > _MAX_CHUNK:
            self._reject(FrameError.OVERSIZE, f"{len(chunk)} bytes before the delimiter (max {_MAX_CHUNK})", chunk)
            return None
        try:
            raw = cobs_decode(chunk)
        except CobsError as exc:
            self._reject(FrameError.COBS, str(exc), chunk)
            return None
        if len(raw) > MAX_FRAME:  # cannot happen for chunks <= _MAX_CHUNK; kept for clarity
            self._reject(FrameError.OVERSIZE, f"{len(raw)} bytes decoded", chunk)
            return None
        if len(raw) < HEADER_SIZE + 2:
            self._reject(FrameError.LENGTH, f"{len(raw)} bytes, shorter than header + CRC", chunk)
            return None
        body = raw[:-2]
        want, got = crc16(body), raw[-2] | (raw[-1] << 8)
        if want != got:
            self._reject(FrameError.CRC, f"crc 0x{got:04x}, computed 0x{want:04x}", chunk)
            return None
        hash16, sender, seq, msg_id, plen = _HEADER.unpack_from(raw)
        if hash16 != SCHEMA_HASH16:
            if self.schema_mismatch is None or self.schema_mismatch.remote_hash16 != hash16:
                self.schema_mismatch = SchemaMismatch(SCHEMA_HASH16, hash16, _role(sender), 0)
            self.schema_mismatch.count += 1
            self._reject(FrameError.SCHEMA_MISMATCH, str(self.schema_mismatch), chunk)
            return None
        payload = body[HEADER_SIZE:]
        if plen != len(payload):
            self._reject(FrameError.LENGTH, f"payload_len {plen}, {len(payload)} bytes present", chunk)
            return None
        cls = MESSAGES.get(msg_id)
        if cls is None:
            self._reject(FrameError.UNKNOWN_ID, f"message id 0x{msg_id:02x}", chunk)
            return None
        if plen != cls.SIZE:
            self._reject(FrameError.LENGTH, f"{cls.__name__} payload {plen} bytes, expected {cls.SIZE}", chunk)
            return None
        try:
            message = cls.unpack(payload)
        except FieldError as exc:
            self._reject(FrameError.INVALID_FIELD, str(exc), chunk)
            return None
        c = self.counters
        c.frames_ok += 1
        if self._dirty:
            c.resyncs += 1
            self._dirty = False
        last = self._last_seq.get(sender)
        if last is not None:
            missing = (seq - last - 1) & 0xFF
            if missing:
                c.seq_gaps += 1
                c.seq_lost += missing
        self._last_seq[sender] = seq
        return Frame(_role(sender), seq, message)


def decode_one(frame: bytes) -> Frame:
    """Decode exactly one complete frame; ValueError saying why if it is not valid (tools, tests)."""
    dec = Decoder()
    frames = dec.feed(frame if frame.endswith(b"\x00") else frame + b"\x00")
    if len(frames) != 1:
        why = dec.last_rejection
        raise ValueError(f"not one valid frame: {why.error.name.lower()}: {why.detail}" if why else "no frame")
    return frames[0]
