"""The eeec serial protocol, host side (definition: protocol/messages.toml).

    from eeec.protocol import encode, Decoder, MotorCommand, MotorMode
    wire = encode(MotorCommand(mode=MotorMode.DRIVE, throttle_permille=300), seq=0)
    frames = Decoder().feed(wire)
"""
import enum as _enum

from . import _generated
from ._base import FieldError, FieldSpec, Message
from ._generated import *  # noqa: F401,F403  (enums, messages, constants)
from ._generated import (CONFIG_KEYS, HEADER_SIZE, MAX_ENCODED, MAX_FRAME, MAX_PAYLOAD, MESSAGES,
                         MESSAGES_BY_NAME, SCHEMA_HASH, SCHEMA_HASH16)
from .codec import Decoder, DecoderCounters, Frame, Rejection, SchemaMismatch, decode_one, encode, encode_raw
from .framing import CobsError, cobs_decode, cobs_encode, crc16

__all__ = [
    "CONFIG_KEYS", "HEADER_SIZE", "MAX_ENCODED", "MAX_FRAME", "MAX_PAYLOAD", "MESSAGES", "MESSAGES_BY_NAME",
    "SCHEMA_HASH", "SCHEMA_HASH16", "CobsError", "Decoder", "DecoderCounters", "FieldError", "FieldSpec",
    "Frame", "Message", "Rejection", "SchemaMismatch", "cobs_decode", "cobs_encode", "crc16", "decode_one",
    "encode", "encode_raw",
    *[m.__name__ for m in MESSAGES.values()],
    *[n for n, v in vars(_generated).items() if isinstance(v, type) and issubclass(v, _enum.Enum) and v.__module__ == _generated.__name__],
    "PROTOCOL_VERSION", "ConfigKeyInfo",
]
