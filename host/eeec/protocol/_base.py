"""Base class of the generated message dataclasses: validation, pack and unpack.

The generated module only declares data (fields, types, enums, ranges); the
behaviour lives here so it is written, read and tested once.
"""
from __future__ import annotations

import dataclasses
import enum
import operator
import struct
from typing import Any, ClassVar, NamedTuple

_PRIMS = {  # name: (struct code, min, max)
    "u8": ("B", 0, 0xFF),
    "i8": ("b", -0x80, 0x7F),
    "u16": ("H", 0, 0xFFFF),
    "i16": ("h", -0x8000, 0x7FFF),
    "u32": ("I", 0, 0xFFFFFFFF),
    "i32": ("i", -0x80000000, 0x7FFFFFFF),
}

class FieldError(ValueError):
    """A field value the definition does not allow; the message names field and value."""


class FieldSpec(NamedTuple):
    name: str
    prim: str
    enum: type[enum.IntEnum] | type[enum.IntFlag] | None
    min: int | None
    max: int | None
    unit: str
    open: bool = False  # an open enum: unknown values decode as plain ints (e.g. ConfigKey)


_FLAG_MASKS: dict[type, int] = {}


def _flag_mask(e: type) -> int:
    """Every bit an IntFlag defines (computed once per flag type)."""
    mask = _FLAG_MASKS.get(e)
    if mask is None:
        mask = 0
        for member in e:  # type: ignore[attr-defined]
            mask |= member.value
        _FLAG_MASKS[e] = mask
    return mask


_FLAG_SET_MAX_BITS = 12   # flag types up to this many bits get a table of every valid value


def _members(spec: FieldSpec) -> dict[int, Any]:
    """Every value `_check` turns into an enum member without further ado: value -> member
    (what `_check` returns). An IntFlag too wide for a table gets none: always `_check`."""
    e = spec.enum
    assert e is not None
    _, lo, hi = _PRIMS[spec.prim]
    if issubclass(e, enum.IntFlag):
        bits = [1 << i for i in range(_flag_mask(e).bit_length()) if _flag_mask(e) >> i & 1]
        if len(bits) > _FLAG_SET_MAX_BITS:
            return {}
        values = [0]
        for bit in bits:   # every combination of the defined bits
            values += [v | bit for v in values]
        out = {}
        for v in values:
            if lo <= v <= hi:
                try:
                    out[v] = e(v)
                except ValueError:   # a strict flag type refuses it: left to _check
                    pass
        return out
    return {v: m for v, m in e._value2member_map_.items() if type(v) is int and lo <= v <= hi}


def _pack_plan(spec: FieldSpec) -> tuple[type | None, int, int, Any]:
    """(enum type, lo, hi, allowed values or None) for `Message.pack`'s fast path: an int (or a
    member of the field's own enum) in [lo, hi] or in `allowed` is a value `_check` accepts."""
    _, lo, hi = _PRIMS[spec.prim]
    if spec.enum is not None:
        return spec.enum, lo, hi, frozenset(_members(spec))
    if spec.min is not None:
        lo = max(lo, spec.min)
    if spec.max is not None:
        hi = min(hi, spec.max)
    return None, lo, hi, None


def _unpack_plan(index: int, spec: FieldSpec) -> tuple[int, dict[int, Any] | None, int, int] | None:
    """(field index, value -> member or None, lo, hi) for `Message.unpack`'s fast path; None when
    any value struct yields for the field is one `_check` returns unchanged."""
    if spec.enum is not None:
        return index, _members(spec), 0, 0
    if spec.min is None and spec.max is None:
        return None
    _, lo, hi, _ = _pack_plan(spec)
    return index, None, lo, hi


_SPEC_ORDER: dict[type, bool] = {}


def _spec_order(cls: type) -> bool:
    """Whether the dataclass fields are SPECS in order, so that unpack may pass them by position
    (checked once per class: the dataclass decorator runs after __init_subclass__)."""
    ok = _SPEC_ORDER.get(cls)
    if ok is None:
        ok = _SPEC_ORDER[cls] = [f.name for f in dataclasses.fields(cls)] == [s.name for s in cls.SPECS]
    return ok


class Message:
    """A protocol message. Subclasses (generated) are dataclasses with ID, SIZE, SPECS."""

    ID: ClassVar[int]
    SIZE: ClassVar[int]
    SPECS: ClassVar[tuple[FieldSpec, ...]]
    _STRUCT: ClassVar[struct.Struct]

    def __init_subclass__(cls, **kw: Any) -> None:
        super().__init_subclass__(**kw)
        cls._STRUCT = struct.Struct("<" + "".join(_PRIMS[s.prim][0] for s in cls.SPECS))
        assert cls._STRUCT.size == cls.SIZE, cls.__name__
        # Fast paths for pack and unpack, precomputed: every frame of the daemon and of the bench's
        # boards goes through them. They take only values `_check` would pass unchanged (or turn into
        # the same enum member); any other value goes through `_check`, which stays the one
        # definition of what is valid and of the error raised.
        names = [s.name for s in cls.SPECS]
        get = (operator.attrgetter(*names) if len(names) > 1
               else (lambda msg, name=names[0]: (getattr(msg, name),)) if names else (lambda msg: ()))
        cls._GET = staticmethod(get)   # the field values as a tuple
        cls._PACK_PLAN = tuple(_pack_plan(s) for s in cls.SPECS)
        cls._UNPACK_PLAN = tuple(p for p in (_unpack_plan(i, s) for i, s in enumerate(cls.SPECS)) if p is not None)

    @classmethod
    def _check(cls, spec: FieldSpec, value: Any) -> Any:
        """The value as the field stores it (enum member or int); FieldError if not allowed."""
        if isinstance(value, bool) or not isinstance(value, int):
            raise FieldError(f"{cls.__name__}.{spec.name} = {value!r}: expected an integer")
        _, lo, hi = _PRIMS[spec.prim]
        if not lo <= value <= hi:
            raise FieldError(f"{cls.__name__}.{spec.name} = {value}: does not fit {spec.prim} [{lo}, {hi}]")
        e = spec.enum
        if e is None and spec.min is None and spec.max is None:
            return int(value)                  # the common case, on every frame: nothing more to check
        where = f"{cls.__name__}.{spec.name}"
        if e is not None and issubclass(e, enum.IntFlag):
            allowed = _flag_mask(e)
            if value & ~allowed:
                raise FieldError(f"{where} = {value:#x}: undefined {e.__name__} bits {value & ~allowed:#x}")
            return e(value)
        if e is not None:
            member = e._value2member_map_.get(value)   # e(value) without its call overhead
            if member is not None:
                return member
            try:
                return e(value)
            except ValueError:
                if spec.open:
                    return int(value)
                names = ", ".join(f"{m.name}={m.value}" for m in e)
                raise FieldError(f"{where} = {value}: not a {e.__name__} ({names})") from None
        if spec.min is not None and value < spec.min:
            raise FieldError(f"{where} = {value}: below the minimum {spec.min}{' ' + spec.unit if spec.unit else ''}")
        if spec.max is not None and value > spec.max:
            raise FieldError(f"{where} = {value}: above the maximum {spec.max}{' ' + spec.unit if spec.unit else ''}")
        return int(value)

    def validate(self) -> None:
        """Raise FieldError naming the first field that is out of range."""
        for spec in self.SPECS:
            self._check(spec, getattr(self, spec.name))

    def pack(self) -> bytes:
        """The payload bytes (little-endian, definition order); FieldError on a bad value."""
        values = self._GET(self)
        for v, (enum_type, lo, hi, allowed) in zip(values, self._PACK_PLAN):
            t = type(v)   # exact types: a bool, a float or another enum's member takes _check
            if not ((t is int or t is enum_type) and (lo <= v <= hi if allowed is None else v in allowed)):
                break
        else:
            return self._STRUCT.pack(*values)
        values = [self._check(spec, getattr(self, spec.name)) for spec in self.SPECS]
        return self._STRUCT.pack(*values)

    @classmethod
    def unpack(cls, payload: bytes) -> "Message":
        """Inverse of pack; FieldError (a ValueError) on a wrong length or a bad value."""
        if len(payload) != cls.SIZE:
            raise FieldError(f"{cls.__name__}: payload is {len(payload)} bytes, expected {cls.SIZE}")
        raw = cls._STRUCT.unpack(payload)
        # struct yields exact ints in each field's prim range: only enums and min/max need a look
        if _spec_order(cls):
            values = list(raw)
            for i, members, lo, hi in cls._UNPACK_PLAN:
                if members is None:
                    if lo <= values[i] <= hi:
                        continue
                else:
                    m = members.get(values[i])
                    if m is not None:
                        values[i] = m
                        continue
                break   # _check decides: the error, or an open enum's unknown value as a plain int
            else:
                return cls(*values)
        return cls(**{spec.name: cls._check(spec, v) for spec, v in zip(cls.SPECS, raw)})

    def to_dict(self) -> dict[str, Any]:
        """Plain values for logs: enum members by name, flags as lists of names."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            v = getattr(self, f.name)
            if isinstance(v, enum.IntFlag):
                out[f.name] = [m.name.lower() for m in type(v) if m.value and v & m.value]
            elif isinstance(v, enum.IntEnum):
                out[f.name] = v.name.lower()
            else:
                out[f.name] = v
        return out
