"""The precomputed fast paths of pack, unpack, COBS and the decoder give what the plain
definitions give (`Message._check` per field, the block-by-block COBS loop)."""
from __future__ import annotations

import dataclasses
import enum
import random

import pytest

from eeec import protocol as proto
from eeec.protocol._base import _PRIMS, FieldError
from eeec.protocol.framing import _cobs_decode_blocks, cobs_decode, cobs_encode

MESSAGES = list(proto.MESSAGES.values())


def _slow_pack(msg: proto.Message) -> bytes:
    return msg._STRUCT.pack(*[msg._check(s, getattr(msg, s.name)) for s in msg.SPECS])


def _slow_unpack(cls: type, payload: bytes) -> proto.Message:
    raw = cls._STRUCT.unpack(payload)
    return cls(**{s.name: cls._check(s, v) for s, v in zip(cls.SPECS, raw)})


def _outcome(fn, *args):
    try:
        out = fn(*args)
    except (FieldError, ValueError, TypeError) as exc:
        return type(exc), str(exc)
    return "ok", repr(out), [type(getattr(out, f.name)) for f in dataclasses.fields(out)] \
        if isinstance(out, proto.Message) else out


def _candidates(spec, rnd: random.Random) -> list:
    _, lo, hi = _PRIMS[spec.prim]
    values = [lo, hi, lo - 1, hi + 1, 0, 1, 2, 4, 5, 8, True, False, 1.0, None, rnd.randint(lo, hi),
              proto.MotorMode.BRAKE, proto.SonarMask(8)]
    values += [x for x in (spec.min, spec.max) if x is not None for x in (x - 1, x, x + 1)]
    if spec.enum is not None:
        values += list(spec.enum)
        if issubclass(spec.enum, enum.IntFlag):
            values += [spec.enum(7), spec.enum(0)]
    return values


@pytest.mark.parametrize("cls", MESSAGES, ids=lambda c: c.__name__)
def test_pack_fast_path_matches_check(cls):
    rnd = random.Random(cls.ID)
    for _ in range(500):
        msg = cls(**{s.name: rnd.choice(_candidates(s, rnd)) for s in cls.SPECS})
        assert _outcome(msg.pack) == _outcome(_slow_pack, msg)


@pytest.mark.parametrize("cls", MESSAGES, ids=lambda c: c.__name__)
def test_unpack_fast_path_matches_check(cls):
    rnd = random.Random(cls.ID)
    assert [f.name for f in dataclasses.fields(cls)] == [s.name for s in cls.SPECS]   # positional construction
    for _ in range(500):
        payload = bytes(rnd.choice([0, 1, 2, 3, 4, 5, 7, 8, 0xE8, 0xFF, rnd.randrange(256)]) for _ in range(cls.SIZE))
        assert _outcome(cls.unpack, payload) == _outcome(_slow_unpack, cls, payload)


def test_cobs_fast_paths():
    rnd = random.Random(1)
    for n in list(range(0, 600)) * 2:
        data = bytes(rnd.choice([0, 1, 0xFE, 0xFF, rnd.randrange(256)]) for _ in range(n))
        enc = cobs_encode(data)
        assert 0 not in enc and cobs_decode(enc) == data
        for bad in (enc, enc[:-1], enc[1:], enc.replace(b"\x03", b"\x00"), data):
            assert _outcome(cobs_decode, bad) == _outcome(_cobs_decode_blocks, bad)


def test_decoder_oversize_then_frame_in_pieces():
    frame = proto.encode(proto.Heartbeat(uptime_ms=5), seq=1)
    stream = b"\x11" * 200 + frame + b"\x00\x00" + frame[:5]
    for step in (1, 3, 7, 64, len(stream)):
        dec = proto.Decoder()
        got = [f for i in range(0, len(stream), step) for f in dec.feed(stream[i:i + step])]
        assert [f.message for f in got] == [proto.Heartbeat(uptime_ms=5)]
        assert dec.counters.oversize == 1 and dec.counters.resyncs == 1
        assert dec.feed(frame[5:]) and dec.counters.frames_ok == 2
