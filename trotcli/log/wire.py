"""Protobuf wire format by hand, for messages whose encoded size never changes.

The control loop logs one message per 500 Hz tick and cannot afford building protobuf objects
(tens of µs each). A message made only of singular fixed-width scalars and fixed-count packed
repeated fields has the same byte layout every time: constant key/length prefixes with the
values at constant offsets. So one precompiled ``struct.Struct`` encodes it, and one numpy
structured dtype decodes a whole array of them without a parse loop.

Proto3 decoders accept every byte this produces: a scalar equal to its default is simply
written explicitly (canonical encoders would omit it), which the spec allows.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np
from google.protobuf import descriptor_pb2

_VARINT, _I64, _LEN, _I32 = 0, 1, 2, 5

# kind -> (struct code, numpy dtype, size in bytes, wire type when singular, proto field type)
_KINDS = {
    "double": ("d", "<f8", 8, _I64, descriptor_pb2.FieldDescriptorProto.TYPE_DOUBLE),
    "float": ("f", "<f4", 4, _I32, descriptor_pb2.FieldDescriptorProto.TYPE_FLOAT),
    # bool and uint32 are varints, one byte each for values 0..127: a packed array of them
    # keeps a fixed size only while every value stays below 128 (the writer clamps). Only
    # repeated forms are offered, which keeps the fixed-size argument simple.
    "bool": ("?", "u1", 1, None, descriptor_pb2.FieldDescriptorProto.TYPE_BOOL),
    "small_uint32": ("B", "u1", 1, None, descriptor_pb2.FieldDescriptorProto.TYPE_UINT32),
}


def varint(value: int) -> bytes:
    """Base-128 varint of a non-negative int (protobuf's, least significant group first)."""
    if value < 0x80:
        if value < 0:
            raise ValueError("varint() encodes non-negative ints only")
        return bytes((value,))
    out = bytearray()
    while value > 0x7F:
        out.append(value & 0x7F | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


def key(number: int, wire_type: int) -> bytes:
    """A field's key: its number and wire type."""
    return varint(number << 3 | wire_type)


def len_field(number: int, payload: bytes) -> bytes:
    """A length-delimited field (string, bytes, sub-message, packed array)."""
    return key(number, _LEN) + varint(len(payload)) + payload


def string_field(number: int, text: str) -> bytes:
    return len_field(number, text.encode())


def double_field(number: int, value: float) -> bytes:
    return key(number, _I64) + struct.pack("<d", value)


def varint_field(number: int, value: int) -> bytes:
    return key(number, _VARINT) + varint(value)


@dataclass(frozen=True)
class Field:
    """One field of a fixed layout. ``count`` None is a singular scalar, else a packed
    repeated field that always holds exactly ``count`` values."""

    name: str
    number: int
    kind: str  # a key of _KINDS
    count: int | None = None


class FixedLayout:
    """A protobuf message whose encoding has the same size and key bytes every time.

    ``struct`` packs ``prefix[0], value(s) of field 0, prefix[1], value(s) of field 1, ...``:
    the prefixes (key, and length for packed fields) are passed as ``bytes`` arguments because
    ``struct`` has no way to embed constant bytes in a format.
    """

    def __init__(self, full_name: str, fields: list[Field]) -> None:
        self.full_name = full_name
        self.fields = tuple(fields)
        fmt = ["<"]
        prefixes: list[bytes] = []
        names, formats, offsets = [], [], []
        offset = 0
        for f in self.fields:
            code, np_type, size, wire_type, _ = _KINDS[f.kind]
            if f.count is None:
                if wire_type is None:
                    raise ValueError(f"{f.name}: kind {f.kind!r} must be repeated")
                prefix = key(f.number, wire_type)
                n = 1
            else:
                prefix = key(f.number, _LEN) + varint(f.count * size)
                n = f.count
            prefixes.append(prefix)
            fmt.append(f"{len(prefix)}s{n}{code}")
            offset += len(prefix)
            names.append(f.name)
            formats.append(np_type if f.count is None else (np_type, (f.count,)))
            offsets.append(offset)
            offset += n * size
        self.struct = struct.Struct("".join(fmt))
        self.prefixes: tuple[bytes, ...] = tuple(prefixes)
        self.size: int = self.struct.size
        assert self.size == offset
        self.dtype = np.dtype(
            {"names": names, "formats": formats, "offsets": offsets, "itemsize": self.size}
        )
        # Positions and values of every prefix byte, to tell our own layout from any other
        # encoding of the same schema (a canonical encoder omitting a zero field, say).
        pos = []
        val = []
        offset = 0
        for f, prefix in zip(self.fields, prefixes, strict=True):
            for i, b in enumerate(prefix):
                pos.append(offset + i)
                val.append(b)
            n = 1 if f.count is None else f.count
            offset += len(prefix) + n * _KINDS[f.kind][2]
        self._prefix_pos = np.array(pos, dtype=np.intp)
        self._prefix_val = np.array(val, dtype=np.uint8)

    def mantissa_mask(self, drop: dict[str, int]) -> int:
        """An int to AND with the little-endian message that clears the lowest ``drop[name]``
        mantissa bits of every float32 of the named fields (8 bits: relative 3e-5)."""
        mask = bytearray(b"\xff" * self.size)
        for name, bits in drop.items():
            f = next(f for f in self.fields if f.name == name)
            if f.kind != "float" or not 0 <= bits <= 16:
                raise ValueError(f"{name}: only float fields, up to 16 bits, can be rounded")
            word = ((0xFFFFFFFF << bits) & 0xFFFFFFFF).to_bytes(4, "little")
            start = self.dtype.fields[name][1]
            for i in range(f.count or 1):
                mask[start + 4 * i : start + 4 * i + 4] = word
        return int.from_bytes(mask, "little")

    def matches(self, rows: np.ndarray) -> np.ndarray:
        """Which rows (uint8, shape (n, size)) carry exactly this layout's prefix bytes."""
        return np.all(rows[:, self._prefix_pos] == self._prefix_val, axis=1)

    def descriptor(self) -> descriptor_pb2.DescriptorProto:
        """The message's proto3 descriptor (repeated scalars are packed by default)."""
        msg = descriptor_pb2.DescriptorProto(name=self.full_name.rsplit(".", 1)[-1])
        for f in self.fields:
            label = (
                descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL
                if f.count is None
                else descriptor_pb2.FieldDescriptorProto.LABEL_REPEATED
            )
            msg.field.add(name=f.name, number=f.number, type=_KINDS[f.kind][4], label=label)
        return msg
