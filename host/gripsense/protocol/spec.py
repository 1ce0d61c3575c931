"""Data types that describe messages; generated.py fills them from protocol/gripsense.toml."""

from __future__ import annotations

import struct
from dataclasses import dataclass, field


@dataclass(frozen=True)
class FieldSpec:
    """One payload field: kind is "scalar", "array" or "text"; code is the struct format letter."""

    name: str
    kind: str
    code: str
    count: int
    enum: type | None
    unit: str

    @property
    def size(self) -> int:
        return self.count if self.kind == "text" else struct.calcsize("<" + self.code) * self.count


@dataclass(frozen=True)
class MessageSpec:
    """One message: its id, direction, the reply it expects (requests only) and its fields."""

    id: int
    name: str
    direction: str
    reply: str | None
    fields: tuple[FieldSpec, ...]
    doc: str
    struct: struct.Struct = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        fmt = "<" + "".join(f"{f.count if f.kind == 'array' else ''}{f.code}" for f in self.fields
                            if f.kind != "text")
        object.__setattr__(self, "struct", struct.Struct(fmt))

    @property
    def text_field(self) -> FieldSpec | None:
        return self.fields[-1] if self.fields and self.fields[-1].kind == "text" else None

    @property
    def fixed_size(self) -> int:
        return self.struct.size

    @property
    def max_size(self) -> int:
        return self.fixed_size + (self.text_field.count if self.text_field else 0)

    @property
    def is_request(self) -> bool:
        return self.direction == "host_to_firmware"


@dataclass(frozen=True)
class ConfigParamSpec:
    """One configuration parameter: value i32 on the wire in the unit its name carries."""

    id: int
    name: str
    default: int
    min: int
    max: int
    doc: str
