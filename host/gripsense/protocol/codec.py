"""Message codec: fields <-> payload bytes, using the generated message tables."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any

from gripsense.protocol import generated as g
from gripsense.protocol.spec import FieldSpec, MessageSpec

_RANGES = {"B": (0, 0xFF), "b": (-0x80, 0x7F), "H": (0, 0xFFFF), "h": (-0x8000, 0x7FFF),
           "I": (0, 0xFFFFFFFF), "i": (-0x80000000, 0x7FFFFFFF)}


class CodecError(ValueError):
    """Fields that cannot be encoded, or a payload that does not decode."""


class FlagValue(int):
    """A decoded flags field (e.g. identify_response.build_options): the wire integer, naming its bits.

    Not an IntFlag member on purpose: IntFlag creates and caches a pseudo-member for every new
    combination of bits, so decoding frames with ever new values (unknown bits, corrupted frames)
    grows memory without bound. This is a plain int (comparisons, bit operations, JSON) that also
    answers `Flag.MEMBER in value` or `"member" in value`, iterates over its known members and lists
    their lower-case `names`; unknown bits are kept in the number.
    """

    __slots__ = ()
    flag_type: type[enum.IntFlag]

    def __contains__(self, member: object) -> bool:
        if isinstance(member, str):
            m = self.flag_type.__members__.get(member.upper())
            return m is not None and int(m) != 0 and (int(self) & int(m)) == int(m)
        if isinstance(member, int) and not isinstance(member, bool):
            return int(member) != 0 and (int(self) & int(member)) == int(member)
        return False

    def __iter__(self):
        return (m for m in self.flag_type.__members__.values() if int(m) and (int(self) & int(m)) == int(m))

    @property
    def names(self) -> list[str]:
        """Lower-case names of the known bits that are set, in declaration order."""
        return [m.name.lower() for m in self]

    @property
    def unknown_bits(self) -> int:
        known = 0
        for m in self.flag_type.__members__.values():
            known |= int(m)
        return int(self) & ~known

    def __repr__(self) -> str:
        parts = [f"{self.flag_type.__name__}.{m.name}" for m in self]
        if self.unknown_bits:
            parts.append(hex(self.unknown_bits))
        return f"<{'|'.join(parts) or self.flag_type.__name__ + '(0)'}: {int(self)}>"

    __str__ = int.__repr__


_FLAG_CLASSES: dict[type, type[FlagValue]] = {}


def flag_value(flag_type: type[enum.IntFlag], value: int) -> FlagValue:
    """`value` as a FlagValue of `flag_type` (one small class per flag type, no per-value cache)."""
    cls = _FLAG_CLASSES.get(flag_type)
    if cls is None:
        cls = _FLAG_CLASSES[flag_type] = type(flag_type.__name__ + "Value", (FlagValue,),
                                              {"__slots__": (), "flag_type": flag_type})
    return cls(value)


@dataclass
class Message:
    """A decoded message: its name, the header's seq and flags, and its field values."""

    name: str
    fields: dict[str, Any]
    seq: int = 0
    flags: int = 0

    @property
    def spec(self) -> MessageSpec:
        return g.MESSAGES[self.name]

    @property
    def is_reply(self) -> bool:
        return bool(self.flags & g.FrameFlag.REPLY)

    def __getitem__(self, key: str) -> Any:
        return self.fields[key]


def spec_for(name: str) -> MessageSpec:
    try:
        return g.MESSAGES[name]
    except KeyError:
        raise CodecError(f"unknown message {name!r}") from None


def _check_scalar(spec: MessageSpec, f: FieldSpec, value: Any) -> Any:
    if f.code == "f":
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise CodecError(f"{spec.name}.{f.name}: {value!r} is not a finite number")
        return float(value)
    if isinstance(value, str) and f.enum is not None:
        try:
            return int(f.enum[value.upper()])
        except KeyError:
            raise CodecError(f"{spec.name}.{f.name}: {value!r} is not a {f.enum.__name__}") from None
    if isinstance(value, bool) or not isinstance(value, int):
        raise CodecError(f"{spec.name}.{f.name}: {value!r} is not an integer")
    lo, hi = _RANGES[f.code]
    if not lo <= value <= hi:
        raise CodecError(f"{spec.name}.{f.name}: {value} outside [{lo}, {hi}]")
    return int(value)


def encode_payload(name: str, fields: dict[str, Any]) -> bytes:
    """Pack `fields` (every field of the message, nothing else) into payload bytes."""
    spec = spec_for(name)
    expected = {f.name for f in spec.fields}
    if set(fields) != expected:
        missing, extra = expected - set(fields), set(fields) - expected
        raise CodecError(f"{name}: " + "; ".join(
            part for part in (f"missing {sorted(missing)}" if missing else "",
                              f"unknown {sorted(extra)}" if extra else "") if part))
    values: list[Any] = []
    text = b""
    for f in spec.fields:
        v = fields[f.name]
        if f.kind == "text":
            text = v.encode("utf-8") if isinstance(v, str) else bytes(v)
            if len(text) > f.count:
                raise CodecError(f"{name}.{f.name}: {len(text)} bytes, at most {f.count}")
        elif f.kind == "array":
            if len(v) != f.count:
                raise CodecError(f"{name}.{f.name}: {len(v)} values, need {f.count}")
            values.extend(_check_scalar(spec, f, x) for x in v)
        else:
            values.append(_check_scalar(spec, f, v))
    return spec.struct.pack(*values) + text


def decode_payload(spec: MessageSpec, payload: bytes) -> dict[str, Any]:
    """Unpack payload bytes; raises CodecError on a length that does not fit the message."""
    fixed = spec.fixed_size
    if len(payload) < fixed or len(payload) > spec.max_size:
        want = f"{fixed}" if fixed == spec.max_size else f"{fixed}-{spec.max_size}"
        raise CodecError(f"{spec.name}: payload is {len(payload)} bytes, expected {want}")
    flat = spec.struct.unpack_from(payload)
    out: dict[str, Any] = {}
    i = 0
    for f in spec.fields:
        if f.kind == "text":
            out[f.name] = payload[fixed:].decode("utf-8", errors="replace")
        elif f.kind == "array":
            out[f.name] = list(flat[i:i + f.count])
            i += f.count
        else:
            v = flat[i]
            if f.enum is not None and issubclass(f.enum, enum.Flag):
                v = flag_value(f.enum, v)
            elif f.enum is not None:
                try:
                    v = f.enum(v)
                except ValueError:
                    pass  # keep the raw number: a receiver must not fail on a value it does not know
            out[f.name] = v
            i += 1
    return out


def fields_to_json(fields: dict[str, Any]) -> dict[str, Any]:
    """Fields with enums as their names (flags as lists of names), for people and JSON output."""
    out: dict[str, Any] = {}
    for k, v in fields.items():
        if isinstance(v, FlagValue):
            out[k] = v.names
        elif isinstance(v, enum.IntFlag):
            out[k] = [m.name.lower() for m in type(v) if m in v]
        elif isinstance(v, enum.IntEnum):
            out[k] = v.name.lower()
        else:
            out[k] = v
    return out
