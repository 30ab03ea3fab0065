"""The V2V datagram: one FearBroadcast frame; malformed input raises V2VError and the
Receiver drops and counts it, as it does unknown senders, its own echoes and old seqs."""
from __future__ import annotations

import dataclasses
import random
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from eeec import protocol as P
from eeec.protocol.codec import encode_raw
from eeec.v2v import FearMessage, Receiver, V2VError, decode, encode

MSG = FearMessage(vehicle_id=7, seq=513, t_s=123.456, level=3, intensity=0.64, speed_mps=1.5, braking=True)


def _msg(**kw) -> FearMessage:
    return dataclasses.replace(MSG, **kw)


def test_a_datagram_is_the_protocols_fearbroadcast_frame():
    data = encode(MSG)
    ref = P.encode(P.FearBroadcast(vehicle_id=7, seq=513, time_ms=123456, level=3, intensity_permille=640,
                                   speed_cm_s=150, braking=1), 513 & 0xFF, P.BoardRole.HOST)
    assert data == ref
    frame = P.decode_one(data)
    assert frame.sender == P.BoardRole.HOST and frame.seq == 513 & 0xFF
    assert isinstance(frame.message, P.FearBroadcast)
    assert decode(data) == MSG
    # the delimiters are optional on the way in
    assert decode(data.strip(b"\x00")) == MSG


def test_the_golden_vector_decodes():
    import json
    import pathlib
    vectors = json.loads((pathlib.Path(__file__).parents[2] / "protocol" / "golden" / "vectors.json").read_text())
    good = [v for v in vectors["samples"] if v["message"] == "FearBroadcast"]
    assert good
    for v in good:
        m = decode(bytes.fromhex(v["frame_hex"]))
        f = v["fields"]
        assert (m.vehicle_id, m.seq, m.level, m.braking) == (f["vehicle_id"], f["seq"], f["level"], bool(f["braking"]))
        assert m.intensity == f["intensity_permille"] / 1000 and m.speed_mps == f["speed_cm_s"] / 100
    # every other sample is a valid frame of the protocol, but not a V2V datagram
    for v in vectors["samples"]:
        if v["message"] != "FearBroadcast":
            with pytest.raises(V2VError):
                decode(bytes.fromhex(v["frame_hex"]))
    for v in vectors["bad_frames"]:
        with pytest.raises(V2VError):
            decode(bytes.fromhex(v["frame_hex"]))


@settings(max_examples=300, deadline=None)
@given(vid=st.integers(0, 2**32 - 1), seq=st.integers(0, 0xFFFF), t_ms=st.integers(0, 2**32 - 1),
       level=st.integers(0, 4), permille=st.integers(0, 1000), cm_s=st.integers(0, 0xFFFF), braking=st.booleans())
def test_round_trip_of_every_representable_message(vid, seq, t_ms, level, permille, cm_s, braking):
    m = FearMessage(vid, seq, t_ms / 1000, level, permille / 1000, cm_s / 100, braking)
    assert decode(encode(m)) == m


def test_encode_quantises_clamps_and_refuses():
    m = decode(encode(_msg(intensity=1.2, speed_mps=-2.345, t_s=1.0004, seq=70000)))
    assert (m.intensity, m.speed_mps, m.t_s, m.seq) == (1.0, 2.35, 1.0, 70000 & 0xFFFF)
    assert decode(encode(_msg(intensity=-0.1, speed_mps=1e6))).intensity == 0.0
    assert decode(encode(_msg(speed_mps=1e6))).speed_mps == 655.35
    for bad in (dict(level=5), dict(level=-1), dict(vehicle_id=-1), dict(vehicle_id=2**32),
                dict(intensity=float("nan")), dict(t_s=float("inf"))):
        with pytest.raises(ValueError):
            encode(_msg(**bad))


def _malformed(data) -> str:
    with pytest.raises(V2VError) as exc:
        decode(data)
    assert exc.value.reason == "malformed"
    return exc.value.detail


def test_malformed_datagrams_name_the_problem():
    good = encode(MSG)
    assert "empty" in _malformed(b"")
    assert "empty" in _malformed(b"\x00\x00")
    assert "not bytes" in _malformed("text")                                   # type: ignore[arg-type]
    assert "more than one frame" in _malformed(good + good)
    assert "too long" in _malformed(b"\x00" + b"\x01" * 60 + b"\x00")
    assert "crc" in _malformed(good[:-3] + bytes([good[-3] ^ 1]) + good[-2:])
    assert "schema" in _malformed(encode_raw(P.FearBroadcast.ID, P.FearBroadcast().pack(), 0,
                                             schema_hash16=P.SCHEMA_HASH16 ^ 0x5555))
    assert "FearBroadcast" in _malformed(P.encode(P.FearState(level=1), 0))   # another message of the protocol
    assert "payload_len" in _malformed(encode_raw(P.FearBroadcast.ID, P.FearBroadcast().pack(), 0, payload_len=15))
    assert "payload 15" in _malformed(encode_raw(P.FearBroadcast.ID, P.FearBroadcast().pack()[:15], 0))
    for field, value in (("level", 5), ("intensity_permille", 1001), ("braking", 2)):
        vals = dict(vehicle_id=1, seq=1, time_ms=0, level=0, intensity_permille=0, speed_cm_s=0, braking=0)
        vals[field] = value
        assert "out of range" in _malformed(encode_raw(P.FearBroadcast.ID, struct.pack("<IHIBHHB", *vals.values()), 0))
    assert "cobs" in _malformed(b"\x00\x09\x01\x02\x00")


def test_truncated_datagrams_and_every_single_bit_flip_are_rejected():
    good = encode(MSG)
    for n in range(len(good) - 1):             # good[:-1] + 00 would be the whole frame
        with pytest.raises(V2VError):
            decode(good[:n] + (b"\x00" if n else b""))
        with pytest.raises(V2VError):
            decode(good[:n])
    flips = 0
    for i in range(1, len(good) - 1):        # the COBS body between the delimiters
        for bit in range(8):
            bad = bytearray(good)
            bad[i] ^= 1 << bit
            with pytest.raises(V2VError):
                decode(bytes(bad))
            flips += 1
    assert flips == 8 * (len(good) - 2)


def test_random_garbage_never_escapes_as_anything_but_v2verror():
    rnd = random.Random(5)
    for _ in range(5000):
        data = bytes(rnd.randrange(256) for _ in range(rnd.randrange(0, 40)))
        try:
            decode(data)
        except V2VError:
            pass


def test_receiver_drops_and_counts_what_it_must_not_believe():
    rx = Receiver(known={7, 8}, own_id=9)
    assert rx.accept(encode(MSG), 0.0) == MSG
    assert rx.latest(7) == MSG and rx.received_at(7) == 0.0
    assert rx.accept(encode(MSG), 0.1) is None                          # the same datagram again
    assert rx.accept(encode(_msg(seq=512)), 0.2) is None                # an older one
    assert rx.accept(encode(_msg(vehicle_id=9, seq=1)), 0.2) is None    # our own echo
    assert rx.accept(encode(_msg(vehicle_id=99)), 0.2) is None          # nobody we know
    assert rx.accept(b"\x00\x05garbage\x00", 0.2) is None
    good = encode(_msg(seq=514))
    assert rx.accept(good[:-4] + bytes([good[-4] ^ 0x10]) + good[-3:], 0.3) is None   # a bit flip
    assert rx.accept(good, 0.3).seq == 514
    assert rx.accept(encode(_msg(vehicle_id=8, seq=0)), 0.3).vehicle_id == 8   # its own seq space
    assert rx.counters == {"accepted": 3, "malformed": 2, "unknown_sender": 1, "own": 1, "duplicate": 2}
    assert rx.latest(7).seq == 514 and rx.latest(99) is None
    assert sorted(rx.senders()) == [7, 8]
    assert rx.last_error


def test_without_known_everyone_is_heard_and_own_id_is_optional():
    rx = Receiver()
    for vid in (1, 2, 3, 2**32 - 1):
        assert rx.accept(encode(_msg(vehicle_id=vid)), 0.0) is not None
    assert rx.counters["accepted"] == 4 and rx.counters["unknown_sender"] == 0


def test_seq_wraps_around_and_a_restarted_sender_is_heard_again():
    rx = Receiver(known={7})
    t = 0.0
    for seq in list(range(65530, 65536)) + list(range(0, 6)):
        t += 0.1
        assert rx.accept(encode(_msg(seq=seq)), t) is not None, seq
    assert rx.accept(encode(_msg(seq=65535)), t) is None           # from before the wrap: old
    assert rx.accept(encode(_msg(seq=5 + 0x7FFF)), t).seq == 5 + 0x7FFF   # half the space ahead: newer
    assert rx.accept(encode(_msg(seq=5 + 0x7FFF + 0x8000)), t) is None   # exactly half: old
    assert rx.counters["duplicate"] == 2


def test_a_restarted_sender_is_heard_again_after_resync_s():
    rx = Receiver(known={7})
    assert rx.accept(encode(_msg(seq=1000)), 10.0) is not None
    # it restarts at 0: ignored while its last accepted message is recent...
    assert rx.accept(encode(_msg(seq=0)), 11.0) is None
    assert rx.accept(encode(_msg(seq=1)), 11.9) is None
    # ...and heard again once nothing was accepted from it for resync_s (2 s)
    assert rx.accept(encode(_msg(seq=2)), 12.0).seq == 2
    assert rx.accept(encode(_msg(seq=3)), 12.1).seq == 3
    assert rx.accept(encode(_msg(seq=3)), 12.2) is None
    assert rx.counters == {"accepted": 3, "malformed": 0, "unknown_sender": 0, "own": 0, "duplicate": 3}
