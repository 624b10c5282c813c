"""Serialized messages packed straight from values: the layout of a CDR message as a struct format.

Why: rclpy publishes a Python message by reading every field through its Python getter into C
and serializing it, on each call: measured here ~4 us for a SprungPitch and ~60 us for a
10-sample VehicleStateBatch, paid in the vehicle's stepping thread 1000 times a simulated second.
A publisher also takes the serialized bytes (``publish(bytes)``: rcl_publish_serialized_message,
no conversion), so the vehicle packs each message with one ``struct`` call instead.

CDR (XCDR1, as rmw_fastrtps writes it; bags/cdr_arrays.py reads the same layout): a 4-byte
encapsulation header (``ENCAPSULATION``: CDR, little endian), then the fields in order, each
primitive aligned to its size relative to the end of that header; a string is a uint32 length (the
NUL included), the bytes and the NUL; a sequence a uint32 count and the elements. A string's
length moves everything after it, so strings are constants of a layout (the vehicle's frame ids
are fixed), and a sequence is laid out element by element (:func:`layout_at`). No ROS import:
``resolve`` gives the fields of a message type (e.g. from rclpy's
``get_fields_and_field_types()``).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Callable, Iterable, Mapping

#: CDR, little endian, no options (what rmw_fastrtps writes on x86 and ARM).
ENCAPSULATION = b"\x00\x01\x00\x00"
#: Alignment is relative to the end of the encapsulation header.
ORIGIN = len(ENCAPSULATION)

#: ROS IDL primitive (rclpy's spelling in get_fields_and_field_types) -> struct code.
PRIMITIVES: dict[str, str] = {
    "boolean": "?", "octet": "B", "byte": "B", "char": "B", "uint8": "B", "int8": "b",
    "uint16": "H", "int16": "h", "uint32": "I", "int32": "i", "uint64": "Q", "int64": "q",
    "float": "f", "double": "d",
}

#: The fields of a message type, in order: (name, type) pairs as rclpy spells them.
Resolve = Callable[[str], Iterable[tuple[str, str]]]


@dataclass(frozen=True)
class Layout:
    """One message (or one element of a sequence) from byte ``start`` of the serialized message.

    ``fmt``: the struct format of its bytes (little endian, explicit pad bytes); ``slots``: the
    dotted field path of each value the format takes, in order; ``constants``: the values of the
    slots fixed by the layout (string lengths and bytes); ``end``: the byte after it."""

    start: int
    fmt: str
    slots: tuple[str, ...]
    constants: Mapping[str, object]
    end: int

    @property
    def struct(self) -> struct.Struct:
        return struct.Struct(self.fmt)

    def variables(self) -> tuple[str, ...]:
        """The slots the caller gives, in order (the others are ``constants``)."""
        return tuple(s for s in self.slots if s not in self.constants)


def _pad(pos: int, size: int) -> int:
    return (-(pos - ORIGIN)) % size


def layout_at(typename: str, resolve: Resolve, strings: Mapping[str, str], start: int) -> Layout:
    """The layout of a message of ``typename`` starting at byte ``start`` of the serialized
    message (``ORIGIN`` for a whole message, after the encapsulation header).

    ``strings``: the value of every string field by dotted path (``header.frame_id``). Sequences
    are not laid out here (their count varies): lay out their elements with their own start."""
    fmt: list[str] = []
    slots: list[str] = []
    constants: dict[str, object] = {}

    def walk(tname: str, prefix: str, pos: int) -> int:
        for name, ftype in resolve(tname):
            path = prefix + name
            if ftype in PRIMITIVES:
                code = PRIMITIVES[ftype]
                size = struct.calcsize(code)
                fmt.append("x" * _pad(pos, size) + code)
                slots.append(path)
                pos += _pad(pos, size) + size
            elif ftype == "string":
                if path not in strings:
                    raise ValueError(f"string field {path} of {typename} needs a fixed value")
                data = strings[path].encode()
                fmt.append("x" * _pad(pos, 4) + f"I{len(data)}sx")
                slots.extend((path + "#len", path))
                constants[path + "#len"], constants[path] = len(data) + 1, data
                pos += _pad(pos, 4) + 4 + len(data) + 1
            elif "<" in ftype or "[" in ftype:
                raise ValueError(f"field {path} of {typename} is a sequence or array ({ftype}): "
                                 "lay out its elements one by one")
            else:
                pos = walk(ftype, path + ".", pos)
        return pos

    end = walk(typename, "", start)
    return Layout(start, "<" + "".join(fmt), tuple(slots), constants, end)


def sequence_starts(first: int, element_end: Callable[[int], int], count: int) -> list[int]:
    """The start byte of each of ``count`` elements of a sequence whose first element starts at
    ``first``; ``element_end(start)`` is where an element starting at ``start`` ends."""
    starts, pos = [], first
    for _ in range(count):
        starts.append(pos)
        pos = element_end(pos)
    return starts


def count_at(pos: int) -> int:
    """Where a sequence's uint32 count goes when the message so far ends at byte ``pos``."""
    return pos + _pad(pos, 4)
