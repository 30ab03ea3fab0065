"""C++-encoded frames decode in Python and Python-encoded frames decode in C++ (eeec_codec_tool)."""
from __future__ import annotations

import enum
import json
import random
import subprocess

from eeec import protocol as p
from eeec.protocol import BoardRole, Decoder, encode


def _random_message(rng: random.Random) -> p.Message:
    cls = rng.choice(list(p.MESSAGES.values()))
    kw = {}
    for s in cls.SPECS:
        lo, hi = {"u8": (0, 0xFF), "i8": (-0x80, 0x7F), "u16": (0, 0xFFFF), "i16": (-0x8000, 0x7FFF),
                  "u32": (0, 0xFFFFFFFF), "i32": (-0x80000000, 0x7FFFFFFF)}[s.prim]
        if s.enum is not None and issubclass(s.enum, enum.IntFlag):
            kw[s.name] = rng.randint(0, sum(m.value for m in s.enum))
        elif s.enum is not None:
            kw[s.name] = rng.choice(list(s.enum)).value
        else:
            lo = s.min if s.min is not None else lo
            hi = s.max if s.max is not None else hi
            kw[s.name] = rng.choice([lo, hi, 0 if lo <= 0 <= hi else lo, rng.randint(lo, hi)])
    return cls(**kw)


def _ints(msg: p.Message) -> dict[str, int]:
    return {s.name: int(getattr(msg, s.name)) for s in msg.SPECS}


def test_cpp_encodes_what_python_decodes(codec_tool):
    rng = random.Random(1)
    msgs = [(_random_message(rng), rng.choice([1, 2, 3]), i & 0xFF) for i in range(300)]
    lines = "".join(f"{type(m).__name__} {sender} {seq} " + " ".join(f"{k}={v}" for k, v in _ints(m).items()) + "\n"
                    for m, sender, seq in msgs)
    out = subprocess.run([str(codec_tool), "encode"], input=lines, capture_output=True, text=True, check=True).stdout
    hexes = out.split()
    assert len(hexes) == len(msgs) and not any(h.startswith("error") for h in hexes)
    for (m, sender, seq), h in zip(msgs, hexes):
        assert h == encode(m, seq, sender).hex()  # byte-identical encoders
        (frame,) = Decoder().feed(bytes.fromhex(h))
        assert frame.message == m and frame.sender == sender and frame.seq == seq


def test_python_encodes_what_cpp_decodes(codec_tool):
    rng = random.Random(2)
    msgs = [_random_message(rng) for _ in range(300)]
    wire = b"".join(encode(m, i & 0xFF, BoardRole.HOST) for i, m in enumerate(msgs))
    out = subprocess.run([str(codec_tool), "decode"], input=wire, capture_output=True, check=True).stdout.decode()
    lines = [json.loads(x) for x in out.splitlines()]
    frames, summary = lines[:-1], lines[-1]
    assert len(frames) == len(msgs)
    for m, f in zip(msgs, frames):
        assert f["message"] == type(m).__name__
        assert f["fields"] == _ints(m)
        assert f["sender"] == BoardRole.HOST
    assert summary["counters"]["frames_ok"] == len(msgs)
    assert sum(summary["counters"].values()) == len(msgs)


def test_both_decoders_agree_on_a_noisy_stream(codec_tool, golden):
    """Same garbage-laden bytes into both decoders: same frames, same counters."""
    rng = random.Random(3)
    wire = bytearray()
    for i in range(200):
        frame = bytearray(encode(_random_message(rng), i & 0xFF, BoardRole.THALAMUS))
        r = rng.random()
        if r < 0.1:
            frame[rng.randrange(len(frame) - 1)] ^= 1 << rng.randrange(8)   # line noise
        elif r < 0.15:
            frame = frame[: rng.randrange(1, len(frame))]                      # dropped tail
        elif r < 0.2:
            frame = bytearray(rng.randbytes(rng.randrange(1, 200))) + frame    # burst of garbage
        wire += frame
    for b in golden["bad_frames"]:
        wire += bytes.fromhex(b["frame_hex"])
    py = Decoder()
    py_frames = py.feed(bytes(wire))
    out = subprocess.run([str(codec_tool), "decode"], input=bytes(wire), capture_output=True, check=True).stdout.decode()
    lines = [json.loads(x) for x in out.splitlines()]
    assert [(f["message"], f["seq"]) for f in lines[:-1]] == [(type(f.message).__name__, f.seq) for f in py_frames]
    want = {k: v for k, v in py.counters.as_dict().items() if k != "bytes_in"}
    assert lines[-1]["counters"] == want
    assert want["crc_errors"] > 0 and want["resyncs"] > 0  # the stream really was noisy


def test_a_bit_flip_anywhere_in_a_frame_costs_that_frame_alone_in_both_decoders(codec_tool):
    """What `corrupt` (a bit flip in a share of the bytes) does to the stream: the garbled frame is
    dropped and counted, and the very next frame decodes; a flipped delimiter included (each frame
    is delimited on both sides). The ride-through arithmetic (docs/ride-through.md) rests on it:
    a frame of n bytes is lost with 1 - (1 - p)^n, never its neighbours."""
    before = p.MotorStatus(board_time_ms=1, odometer_mm=2)
    after = p.SonarReadings(timestamp_us=3, front_mm=1500)
    wire = bytearray()
    expected = []
    hit = 0
    for cls in (p.MotorStatus, p.SonarReadings, p.MotorCommand):
        frame = encode(cls(), 7, BoardRole.MOTOR)
        for i in range(len(frame)):
            for bit in (0, 7):
                garbled = bytearray(frame)
                garbled[i] ^= 1 << bit
                wire += encode(before, 1, BoardRole.MOTOR) + garbled + encode(after, 2, BoardRole.THALAMUS)
                expected += [before, after]
                hit += 1
    py = Decoder()
    assert [f.message for f in py.feed(bytes(wire))] == expected
    assert py.counters.rejected >= hit          # every garbled frame dropped and counted
    out = subprocess.run([str(codec_tool), "decode"], input=bytes(wire), capture_output=True, check=True).stdout.decode()
    lines = [json.loads(x) for x in out.splitlines()]
    assert [f["message"] for f in lines[:-1]] == [type(m).__name__ for m in expected]
    assert lines[-1]["counters"]["frames_ok"] == len(expected)
