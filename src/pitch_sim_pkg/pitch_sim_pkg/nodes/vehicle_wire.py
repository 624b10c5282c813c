"""The vehicle's messages as serialized bytes, packed from the stepper with one struct call each.

/sprung/pitch, /vehicle/state, /vehicle/state_batch and /clock are published as CDR bytes
(``publisher.publish(bytes)``), not as rclpy message objects: the layout of each type comes from
its generated class (``get_fields_and_field_types``) through contract/cdr.py, and each sample is
packed where the old fillers set ~40 message attributes one by one (why: contract/cdr.py). What
goes into which field is the graph contract's (contract/fields.py, contract/clock.py); a test
deserializes every packed message with rclpy and compares it field by field.

The packing functions are generated from the layout's field list (one ``exec`` per run, at
start-up), so the per-step code is one ``divmod`` and one ``pack`` with the values in place.
"""

from __future__ import annotations

import struct
from typing import Any, Callable, Iterable, Mapping

from pitch_sim_pkg.contract.cdr import (
    ENCAPSULATION, ORIGIN, Layout, count_at, layout_at, sequence_starts)
from pitch_sim_pkg.contract.clock import NS_PER_S, STEP_NS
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
        sec, nsec = divmod(last_step * STEP_NS, NS_PER_S)
        self._header.pack_into(buf, ORIGIN, sec, nsec, *self._header_constants)
        buf[self._count_at:self._count_at + 4] = n.to_bytes(4, "little")
        return bytes(buf) if n == self.batch_size else bytes(buf[:self._ends[n - 1]])


def _with_encapsulation(layout: Layout) -> struct.Struct:
    """The layout's struct with the 4 encapsulation bytes in front (a whole message)."""
    return struct.Struct("<4s" + layout.fmt[1:])


def _short(typename: str) -> str:
    """'pkg/msg/Name' -> 'pkg/Name', as rclpy spells a field's type."""
    pkg, _, name = typename.split("/")
    return f"{pkg}/{name}"
