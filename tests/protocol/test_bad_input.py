"""Property tests: whatever arrives on the line, the decoder never raises, loses no valid frame
that is delimited from the garbage, and its counters add up."""
from __future__ import annotations

import enum

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from eeec import protocol as p
from eeec.protocol import BoardRole, Decoder, encode, encode_raw

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _int_for(spec):
    lo, hi = {"u8": (0, 0xFF), "i8": (-0x80, 0x7F), "u16": (0, 0xFFFF), "i16": (-0x8000, 0x7FFF),
              "u32": (0, 0xFFFFFFFF), "i32": (-0x80000000, 0x7FFFFFFF)}[spec.prim]
    if spec.enum is not None:
        values = [m.value for m in spec.enum]
        if issubclass(spec.enum, enum.IntFlag):
            return st.integers(0, sum(values)).map(spec.enum)
        return st.sampled_from(list(spec.enum))
    return st.integers(spec.min if spec.min is not None else lo, spec.max if spec.max is not None else hi)


@st.composite
def messages(draw):
    cls = draw(st.sampled_from(list(p.MESSAGES.values())))
    return cls(**{s.name: draw(_int_for(s)) for s in cls.SPECS})


def chunks_of(data: bytes) -> int:
    """Non-empty delimited chunks (the unterminated tail does not count)."""
    return sum(1 for c in data.split(b"\x00")[:-1] if c)


def tail_is_oversize(data: bytes) -> bool:
    return len(data.split(b"\x00")[-1]) > p.MAX_ENCODED - 2


def assert_counters_add_up(dec: Decoder, data: bytes) -> None:
    c = dec.counters
    assert c.frames_ok + c.rejected == chunks_of(data) + (1 if tail_is_oversize(data) else 0)
    assert c.bytes_in == len(data)
    assert c.resyncs <= c.frames_ok


@SETTINGS
@given(st.binary(max_size=600))
def test_random_bytes_never_raise_and_counters_add_up(data):
    dec = Decoder()
    dec.feed(data)
    assert_counters_add_up(dec, data)


@SETTINGS
@given(messages(), st.integers(0, 255))
def test_every_valid_message_round_trips(msg, seq):
    frames = Decoder().feed(encode(msg, seq, BoardRole.HOST))
    assert len(frames) == 1
    assert frames[0].message == msg and frames[0].seq == seq


@SETTINGS
@given(st.lists(st.tuples(st.binary(max_size=120), messages()), min_size=1, max_size=8), st.data())
def test_valid_frames_surrounded_by_garbage_are_recovered(items, data):
    """garbage 00 frame garbage 00 frame ...: every frame after a delimiter is decoded."""
    stream = bytearray()
    sent = []
    for i, (garbage, msg) in enumerate(items):
        stream += garbage + b"\x00" + encode(msg, i, BoardRole.THALAMUS)
        sent.append(msg)
    stream += data.draw(st.binary(max_size=50))  # trailing garbage, maybe unterminated
    dec = Decoder()
    # Feed in random splits: chunk boundaries must not matter.
    cuts = sorted(data.draw(st.lists(st.integers(0, len(stream)), max_size=10)))
    got, prev = [], 0
    for cut in [*cuts, len(stream)]:
        got += dec.feed(bytes(stream[prev:cut]))
        prev = cut
    msgs = [f.message for f in got]
    # Garbage may (with ~2^-16 odds per chunk) hold a valid frame of its own; ours are all there, in order.
    it = iter(msgs)
    assert all(any(m == s for m in it) for s in sent)
    assert_counters_add_up(dec, bytes(stream))


@SETTINGS
@given(messages(), st.data())
def test_truncated_frames_are_rejected_and_the_next_one_survives(msg, data):
    wire = encode(msg, 1)
    body = wire[1:-1]                  # the COBS bytes between the two delimiters
    cut = data.draw(st.integers(1, len(body) - 1))
    dec = Decoder()
    assert dec.feed(b"\x00" + body[:cut] + b"\x00") == []
    assert dec.counters.rejected == 1
    assert [f.message for f in dec.feed(wire)] == [msg]
    assert dec.counters.resyncs == 1


@SETTINGS
@given(messages(), st.data())
def test_any_single_bit_error_in_a_frame_is_caught(msg, data):
    raw = bytearray(p.cobs_decode(encode(msg, 9)[1:-1]))
    i = data.draw(st.integers(0, len(raw) - 1))
    raw[i] ^= 1 << data.draw(st.integers(0, 7))
    dec = Decoder()
    assert dec.feed(p.cobs_encode(bytes(raw)) + b"\x00") == []  # CRC-16 catches every 1-bit error
    assert dec.counters.rejected == 1


@SETTINGS
@given(messages(), st.data())
def test_bit_flips_on_the_wire_never_raise_and_are_accounted(msg, data):
    wire = bytearray(encode(msg, 9))
    for _ in range(data.draw(st.integers(1, 3))):
        i = data.draw(st.integers(0, len(wire) - 1))
        wire[i] ^= 1 << data.draw(st.integers(0, 7))
    dec = Decoder()
    dec.feed(bytes(wire))
    assert_counters_add_up(dec, bytes(wire))


@SETTINGS
@given(messages(), st.integers(0, 0xFFFF))
def test_wrong_schema_hash_is_always_refused(msg, other):
    if other == p.SCHEMA_HASH16:
        other ^= 1
    dec = Decoder()
    assert dec.feed(encode_raw(msg.ID, msg.pack(), 0, schema_hash16=other)) == []
    assert dec.counters.schema_mismatches == 1
    assert dec.schema_mismatch.remote_hash16 == other


@SETTINGS
@given(messages(), st.integers(0, 255))
def test_wrong_payload_length_is_a_length_error(msg, plen):
    payload = msg.pack()
    if plen == len(payload):
        plen += 1
    dec = Decoder()
    assert dec.feed(encode_raw(msg.ID, payload, 0, payload_len=plen & 0xFF)) == []
    assert dec.counters.length_errors == 1


@SETTINGS
@given(st.integers(p.MAX_ENCODED, 400), st.integers(1, 255))
def test_oversize_is_dropped_counted_once_and_recovered(n, fill):
    good = encode(p.Heartbeat(uptime_ms=1), 0)
    dec = Decoder()
    frames = dec.feed(bytes([fill]) * n + b"\x00" + good)
    assert [type(f.message) for f in frames] == [p.Heartbeat]
    assert dec.counters.oversize == 1 and dec.counters.resyncs == 1
