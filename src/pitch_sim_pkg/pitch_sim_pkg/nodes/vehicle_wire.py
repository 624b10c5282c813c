"""The vehicle's messages as serialized bytes, packed from the stepper with one struct call each,
and read back the same way by its consumers (:class:`WireReader`).

/sprung/pitch, /vehicle/state, /vehicle/state_batch and /clock are published as CDR bytes
(``publisher.publish(bytes)``), not as rclpy message objects: the layout of each type comes from
its generated class (``get_fields_and_field_types``) through contract/cdr.py, and each sample is
packed where the old fillers set ~40 message attributes one by one (why: contract/cdr.py). What
goes into which field is the graph contract's (contract/fields.py, contract/clock.py); a test
deserializes every packed message with rclpy and compares it field by field.

The metrics node subscribes raw and reads /vehicle/state_batch and /sprung/pitch with
:class:`WireReader`: rclpy's own conversion to Python objects cost ~28 us per VehicleState sample
and ~20 us per SprungPitch measured here, a struct unpack ~1 us. Only bytes in the layout the
vehicle writes take that path (frame ids as it sets them, lengths exact); anything else a
publisher sends goes through rclpy's deserializer, and bytes it cannot read raise ValueError.

The packing functions are generated from the layout's field list (one ``exec`` per run, at
start-up), so the per-step code is one ``divmod`` and one ``pack`` with the values in place.
"""

from __future__ import annotations

import struct
from collections import namedtuple
from typing import Any, Callable, Iterable, Mapping, NamedTuple

from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message

from pitch_sim_pkg.contract.cdr import (
    ENCAPSULATION, ORIGIN, Layout, count_at, layout_at, sequence_starts)
from pitch_sim_pkg.contract.clock import NS_PER_S, STEP_NS, stamp_from_step
from pitch_sim_pkg.contract.fields import PARAM_FIELDS, STEPPER_FIELDS
from pitch_sim_pkg.contract.topics import (
    CLOCK_TOPIC, GRAPH_TOPICS, PITCH_TOPIC, STATE_BATCH_TOPIC, STATE_TOPIC)
from pitch_sim_pkg.nodes.messages import message_class

#: header.frame_id of the vehicle's stamped messages (a batch's own header has none).
FRAME_ID = "sprung_cg"
_STAMP = ("header.stamp.sec", "header.stamp.nanosec")
_HEALTH_ARGS = "stale_mask, stale_road, stale_brake, pressure, demand_time"


def rclpy_fields(typename: str) -> Iterable[tuple[str, str]]:
    """contract.cdr's ``resolve``: the (name, type) fields of a message type, from rclpy."""
    return message_class(typename).get_fields_and_field_types().items()


def _compile(signature: str, call: str, layout: Layout, exprs: Mapping[str, str],
             scope: dict[str, Any]) -> Callable[..., Any]:
    """``def f(<signature>): sec, nsec = <stamp of step>; return <call>(<the layout's values>)``:
    each slot's value is its constant or its expression in ``exprs``."""
    values = []
    for i, slot in enumerate(layout.slots):
        if slot in layout.constants:
            scope[f"_c{i}"] = layout.constants[slot]
            values.append(f"_c{i}")
        else:
            values.append(exprs[slot])
    # contract.clock.stamp_from_step's arithmetic inlined: no extra call at 1 kHz
    src = (f"def f({signature}):\n    sec, nsec = divmod(step * {STEP_NS}, {NS_PER_S})\n"
           f"    return {call}{', '.join(values)})\n")
    exec(src, scope)  # noqa: S102 - generated from the message's own field list
    return scope["f"]


class VehicleWire:
    """Packs the vehicle's topics from ``stepper`` (its fields read as attributes) and
    ``params`` (the constant geometry and static loads); a batch of ``batch_size`` samples is
    filled sample by sample (:meth:`sample`) and taken whole or in part (:meth:`batch`)."""

    def __init__(self, stepper: Any, params: Any, batch_size: int) -> None:
        types = {t: GRAPH_TOPICS[t] for t in (PITCH_TOPIC, STATE_TOPIC, STATE_BATCH_TOPIC, CLOCK_TOPIC)}
        frame = {"header.frame_id": FRAME_ID}
        stamp = dict(zip(_STAMP, ("sec", "nsec")))
        scope: dict[str, Any] = {"s": stepper}

        pitch = layout_at(types[PITCH_TOPIC], rclpy_fields, frame, ORIGIN)
        self.pitch: Callable[[int], bytes] = _compile(
            "step", "_P(_ENC, ", pitch, {**stamp, "step": "step", "pitch": "s.pitch",
                                         "pitch_rate": "s.pitch_rate", "pitch_accel": "s.pitch_accel"},
            {**scope, "_P": _with_encapsulation(pitch).pack, "_ENC": ENCAPSULATION})
        """The serialized SprungPitch of step ``step`` (the stepper's current state)."""

        clock = layout_at(types[CLOCK_TOPIC], rclpy_fields, {}, ORIGIN)
        self.clock: Callable[[int], bytes] = _compile(
            "step", "_P(_ENC, ", clock, {"clock.sec": "sec", "clock.nanosec": "nsec"},
            {"_P": _with_encapsulation(clock).pack, "_ENC": ENCAPSULATION})
        """The serialized rosgraph_msgs/Clock of step ``step``."""

        state_type = types[STATE_TOPIC]
        exprs = {**stamp, "step": "step", "brake_pressure": "pressure",
                 "brake_demand_time": "demand_time", "stale_inputs": "stale_mask",
                 "stale_road_steps": "stale_road", "stale_brake_steps": "stale_brake"}
        for f in STEPPER_FIELDS:  # a field the model does not have (ride: brakes) is 0
            exprs[f] = f"s.{f}" if hasattr(stepper, f) else "0.0"
        for f, attr in PARAM_FIELDS.items():
            exprs[f] = repr(float(getattr(params, attr)))

        def state_at(start: int) -> Layout:
            return layout_at(state_type, rclpy_fields, frame, start)

        single = state_at(ORIGIN)
        pack_into = _compile(f"S, buf, off, step, {_HEALTH_ARGS}", "S.pack_into(buf, off, ",
                             single, exprs, dict(scope))
        self._pack_into = pack_into
        self._single = (single.struct, bytearray(ENCAPSULATION + bytes(single.end - ORIGIN)))

        # The batch: its header (stamped with its last sample), the count, the samples; each
        # sample's padding depends on where it starts, so each has its own struct.
        batch_fields = list(rclpy_fields(types[STATE_BATCH_TOPIC]))
        seq = f"sequence<{_short(state_type)}>"
        if batch_fields != [("header", "std_msgs/Header"), ("samples", seq)]:
            raise ValueError(f"VehicleStateBatch is not (header, {seq}): {batch_fields}")
        header = layout_at("std_msgs/Header", rclpy_fields, {"frame_id": ""}, ORIGIN)
        self._header = header.struct
        self._header_constants = tuple(header.constants[s] for s in header.slots[2:])
        self._count_at = count_at(header.end)
        starts = sequence_starts(self._count_at + 4, lambda st: state_at(st).end, batch_size)
        structs: dict[int, struct.Struct] = {}
        self._samples = [(structs.setdefault(st % 8, state_at(st).struct), st) for st in starts]
        self._ends = [state_at(st).end for st in starts]
        self._batch = bytearray(ENCAPSULATION + bytes(self._ends[-1] - ORIGIN))
        self.batch_size = batch_size

    def state(self, step: int, stale_mask: int, stale_road: int, stale_brake: int,
              pressure_kpa: float, demand_time_s: float) -> bytes:
        """The serialized VehicleState of step ``step``."""
        st, buf = self._single
        self._pack_into(st, buf, ORIGIN, step, stale_mask, stale_road, stale_brake,
                        pressure_kpa, demand_time_s)
        return bytes(buf)

    def sample(self, i: int, step: int, stale_mask: int, stale_road: int, stale_brake: int,
               pressure_kpa: float, demand_time_s: float) -> None:
        """Pack step ``step`` as sample ``i`` of the batch being filled."""
        st, off = self._samples[i]
        self._pack_into(st, self._batch, off, step, stale_mask, stale_road, stale_brake,
                        pressure_kpa, demand_time_s)

    def batch(self, n: int, last_step: int) -> bytes:
        """The serialized VehicleStateBatch of the first ``n`` samples (the last at step
        ``last_step``: the batch's stamp)."""
        buf = self._batch
        self._header.pack_into(buf, ORIGIN, *stamp_from_step(last_step), *self._header_constants)
        buf[self._count_at:self._count_at + 4] = n.to_bytes(4, "little")
        return bytes(buf) if n == self.batch_size else bytes(buf[:self._ends[n - 1]])


def _with_encapsulation(layout: Layout) -> struct.Struct:
    """The layout's struct with the 4 encapsulation bytes in front (a whole message)."""
    return struct.Struct("<4s" + layout.fmt[1:])


def _short(typename: str) -> str:
    """'pkg/msg/Name' -> 'pkg/Name', as rclpy spells a field's type."""
    pkg, _, name = typename.split("/")
    return f"{pkg}/{name}"


class _Header(NamedTuple):
    stamp: Time
    frame_id: str


def _record(name: str, layout: Layout) -> type:
    """A namedtuple over every slot of ``layout`` (``header.stamp.sec`` -> ``header_stamp_sec``),
    read as a message is: ``.step``, ``.pitch``, ``.header.stamp``."""
    fields = [slot.replace(".", "_").replace("#", "_") for slot in layout.slots]
    base = namedtuple(name, fields)  # noqa: PYI024 - fields known only at run time
    sec, nsec, frame = (fields.index(f) for f in
                        ("header_stamp_sec", "header_stamp_nanosec", "header_frame_id"))

    def header(self: tuple) -> _Header:
        return _Header(Time(sec=self[sec], nanosec=self[nsec]), self[frame].decode())
    return type(name, (base,), {"__slots__": (), "header": property(header)})


class WireReader:
    """/vehicle/state_batch and /sprung/pitch bytes (a raw subscription's) back to samples that
    read like the messages: one ``unpack_from`` per sample when the bytes are in the vehicle's
    layout, rclpy's deserializer for any other well-formed message; ValueError for bytes that
    are not one."""

    def __init__(self) -> None:
        frame = {"header.frame_id": FRAME_ID}
        self._state_type = GRAPH_TOPICS[STATE_TOPIC]
        self._batch_type = message_class(GRAPH_TOPICS[STATE_BATCH_TOPIC])
        self._pitch_type = message_class(GRAPH_TOPICS[PITCH_TOPIC])
        pitch = layout_at(GRAPH_TOPICS[PITCH_TOPIC], rclpy_fields, frame, ORIGIN)
        self._pitch = (_with_encapsulation(pitch), pitch.end, pitch.slots.index("header.frame_id"))
        self.Pitch = _record("Pitch", pitch)
        header = layout_at("std_msgs/Header", rclpy_fields, {"frame_id": ""}, ORIGIN)
        self._header = (header.struct, header.slots.index("frame_id#len"))
        self._first = count_at(header.end) + 4
        # A sample's padding depends on its start modulo 8 only (nothing aligns to more).
        self._by_start: dict[int, tuple[struct.Struct, int, int]] = {}
        self.State = _record("State", self._state_at(ORIGIN))

    def _state_at(self, start: int) -> Layout:
        return layout_at(self._state_type, rclpy_fields, {"header.frame_id": FRAME_ID}, start)

    def _sample_struct(self, start: int) -> tuple[struct.Struct, int, int]:
        key = (start - ORIGIN) % 8
        got = self._by_start.get(key)
        if got is None:
            lay = self._state_at(start)
            got = self._by_start[key] = (lay.struct, lay.end - start,
                                         lay.slots.index("header.frame_id"))
        return got

    def pitch(self, data: bytes) -> Any:
        """A SprungPitch's bytes: ``.step``, ``.pitch``, ``.pitch_accel``, ``.header``."""
        st, end, frame = self._pitch
        if len(data) == end:
            values = st.unpack(data)
            if values[0] == ENCAPSULATION and values[frame:frame + 2] == _FRAME:
                return self.Pitch._make(values[1:])
        return self._deserialize(data, self._pitch_type)

    def batch(self, data: bytes) -> Any:
        """A VehicleStateBatch's samples, in order."""
        header, len_at = self._header
        if len(data) >= self._first and data[:ORIGIN] == ENCAPSULATION and \
                header.unpack_from(data, ORIGIN)[len_at] == 1:  # the batch's empty frame id
            n = int.from_bytes(data[self._first - 4:self._first], "little")
            samples, pos, make = [], self._first, self.State._make
            for _ in range(n):
                sst, size, frame = self._sample_struct(pos)
                if pos + size > len(data):
                    break
                values = sst.unpack_from(data, pos)
                if values[frame - 1:frame + 1] != _FRAME:  # its length, then its bytes
                    break
                samples.append(make(values))
                pos += size
            else:
                if pos == len(data):
                    return samples
        return self._deserialize(data, self._batch_type).samples

    @staticmethod
    def _deserialize(data: bytes, cls: type) -> Any:
        try:
            return deserialize_message(data, cls)
        except RuntimeError as exc:  # rclpy's RMWError: not a message of this type
            raise ValueError(f"{len(data)} bytes that are not a {cls.__name__}") from exc


#: The frame id's slots as the vehicle writes them: its length (the NUL included), its bytes.
_FRAME = (len(FRAME_ID) + 1, FRAME_ID.encode())
