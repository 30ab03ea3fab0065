"""Python codec: golden vectors byte-exact, clear errors for bad values, readable schema mismatches."""
from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from eeec import protocol as p
from eeec.protocol import (BoardRole, ConfigGet, ConfigKey, Decoder, FearBroadcast, FearState, FieldError, FrameError, MotorCommand, MotorMode,
                           SonarMask, SonarReadings, SonarStatus, decode_one, encode, encode_raw)


def test_crc_is_ccitt_false():
    assert p.crc16(b"123456789") == 0x29B1


@pytest.mark.parametrize("raw, enc", [
    (b"\x00", b"\x01\x01"),
    (b"\x11\x22\x00\x33", b"\x03\x11\x22\x02\x33"),
    (b"\x11\x00\x00\x00", b"\x02\x11\x01\x01\x01"),
    (bytes(range(1, 255)), b"\xff" + bytes(range(1, 255)) + b"\x01"),
])
def test_cobs_known_answers(raw, enc):
    assert p.cobs_encode(raw) == enc
    assert p.cobs_decode(enc) == raw


def test_every_golden_sample_round_trips_byte_exactly(golden):
    assert golden["schema_hash"] == f"0x{p.SCHEMA_HASH:08x}"
    assert {s["message"] for s in golden["samples"]} == set(p.MESSAGES_BY_NAME)
    for s in golden["samples"]:
        cls = p.MESSAGES_BY_NAME[s["message"]]
        msg = cls(**s["fields"])
        assert encode(msg, s["seq"], s["sender"]).hex() == s["frame_hex"], s["message"]
        frame = decode_one(bytes.fromhex(s["frame_hex"]))
        assert (frame.sender, frame.seq) == (s["sender"], s["seq"])
        assert frame.message == cls.unpack(msg.pack())
        assert frame.message.pack() == msg.pack()


def test_every_golden_bad_frame_is_rejected_for_its_reason(golden):
    for b in golden["bad_frames"]:
        dec = Decoder()
        assert dec.feed(bytes.fromhex(b["frame_hex"])) == [], b["name"]
        assert dec.last_rejection.error == FrameError[b["error"].upper()], b["name"]
        assert dec.counters.rejected == 1 and dec.counters.frames_ok == 0


def test_golden_streams_give_the_stated_messages_and_counters(golden):
    for st in golden["streams"]:
        dec = Decoder()
        frames = dec.feed(bytes.fromhex(st["hex"]))
        assert [type(f.message).__name__ for f in frames] == st["messages"], st["name"]
        got = {k: v for k, v in dec.counters.as_dict().items() if v and k != "bytes_in"}
        assert got == st["counters"], st["name"]


def test_byte_by_byte_feeding_equals_one_shot(golden):
    data = b"".join(bytes.fromhex(st["hex"]) for st in golden["streams"])
    one, many = Decoder(), Decoder()
    frames_one = one.feed(data)
    frames_many = [f for i in range(len(data)) for f in many.feed(data[i:i + 1])]
    assert frames_one == frames_many
    assert one.counters == many.counters


def test_encode_refuses_bad_values_naming_field_and_value():
    with pytest.raises(ValueError, match=r"MotorCommand\.throttle_permille = 1500.*maximum 1000"):
        encode(MotorCommand(throttle_permille=1500), 0)
    with pytest.raises(ValueError, match=r"FearState\.level = 5"):
        encode(FearState(level=5), 0)
    with pytest.raises(ValueError, match=r"FearBroadcast\.intensity_permille = 1001"):
        encode(FearBroadcast(intensity_permille=1001), 0)
    with pytest.raises(ValueError, match=r"MotorCommand\.mode = 9: not a MotorMode"):
        encode(MotorCommand(mode=9), 0)
    with pytest.raises(ValueError, match=r"SonarReadings\.fresh_mask = 0x8: undefined SonarMask bits"):
        encode(SonarReadings(fresh_mask=8), 0)
    with pytest.raises(ValueError, match=r"SonarReadings\.front_mm = 70000: does not fit u16"):
        encode(SonarReadings(front_mm=70000), 0)
    with pytest.raises(ValueError, match=r"expected an integer"):
        encode(SonarReadings(front_mm=1.5), 0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="seq"):
        encode(SonarReadings(), 256)
    with pytest.raises(TypeError):
        encode(b"not a message", 0)  # type: ignore[arg-type]


def test_decoded_fields_are_enums_and_flags():
    msg = SonarReadings(timestamp_us=7, front_mm=1234, front_status=SonarStatus.OK, left_status=SonarStatus.TIMEOUT,
                        right_status=SonarStatus.NO_ECHO, fresh_mask=SonarMask.FRONT | SonarMask.RIGHT)
    got = decode_one(encode(msg, 3, BoardRole.THALAMUS))
    assert got.sender is BoardRole.THALAMUS
    assert got.message.left_status is SonarStatus.TIMEOUT
    assert got.message.fresh_mask == SonarMask.FRONT | SonarMask.RIGHT
    assert got.message.to_dict()["fresh_mask"] == ["front", "right"]
    assert got.message.to_dict()["left_status"] == "timeout"


def test_unknown_config_key_decodes_as_int_so_the_board_can_answer():
    frame = decode_one(encode(ConfigGet(key=200), 0))
    assert frame.message.key == 200 and not isinstance(frame.message.key, ConfigKey)
    assert p.CONFIG_KEYS[ConfigKey.COMMAND_TIMEOUT_MS].min <= p.CONFIG_KEYS[ConfigKey.COMMAND_TIMEOUT_MS].default


def test_schema_mismatch_is_refused_and_explained():
    foreign = p.SCHEMA_HASH16 ^ 0x00FF
    wire = encode_raw(MotorCommand.ID, MotorCommand(mode=MotorMode.BRAKE).pack(), 1, BoardRole.MOTOR,
                      schema_hash16=foreign)
    dec = Decoder()
    assert dec.feed(wire * 3) == []
    assert dec.counters.schema_mismatches == 3
    mm = dec.schema_mismatch
    assert (mm.local_hash16, mm.remote_hash16, mm.sender, mm.count) == (p.SCHEMA_HASH16, foreign, BoardRole.MOTOR, 3)
    text = str(mm)
    assert f"0x{foreign:04x}" in text and f"0x{p.SCHEMA_HASH16:04x}" in text and "motor" in text
    assert "messages.toml" in text


def test_on_reject_callback_reports_each_rejection():
    seen = []
    dec = Decoder(on_reject=seen.append)
    good = encode(MotorCommand(), 0)
    bad = bytearray(good)
    bad[3] ^= 0xFF
    dec.feed(bytes(bad) + good)
    assert [r.error for r in seen] == [FrameError.CRC]
    assert dec.counters.frames_ok == 1 and dec.counters.resyncs == 1


def test_invalid_field_from_a_peer_is_counted_not_raised():
    payload = bytearray(MotorCommand().pack())
    payload[3:5] = (2000).to_bytes(2, "little", signed=True)  # throttle_permille out of range
    dec = Decoder()
    assert dec.feed(encode_raw(MotorCommand.ID, bytes(payload), 0)) == []
    assert dec.counters.invalid_fields == 1
    assert "throttle_permille = 2000" in dec.last_rejection.detail


def test_payload_limit_is_enforced_on_encode():
    with pytest.raises(ValueError, match="MAX_PAYLOAD"):
        encode_raw(0x7F, bytes(p.MAX_PAYLOAD + 1), 0)
    assert len(encode_raw(0x7F, b"\x01" * p.MAX_PAYLOAD, 0)) <= p.MAX_ENCODED


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=700))
def test_crc_is_the_table_definition_and_cobs_round_trips_without_zeros(data):
    from eeec.protocol import framing

    assert framing.crc16(data) == framing.crc16_reference(data)
    enc = framing.cobs_encode(data)
    assert 0 not in enc and framing.cobs_decode(enc) == data
    # COBS's overhead: one code byte per 254 data bytes, plus one
    assert len(enc) <= len(data) + len(data) // 254 + 1
