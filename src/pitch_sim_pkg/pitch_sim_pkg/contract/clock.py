"""The step clock of the graph: fixed 1 ms steps, exact integer stamps, rates in steps.

A message's header stamp is the simulation time of the step it describes (a batch: its last
sample's), an exact multiple of STEP_NS; readers recover the step from the stamp.
"""

from __future__ import annotations

from typing import Any

#: Fixed integration step of the vehicle node (s) and in integer nanoseconds (exact stamps).
STEP_S = 1e-3
STEP_NS = 1_000_000
NS_PER_S = 1_000_000_000


def stamp_from_step(step: int) -> tuple[int, int]:
    """(sec, nanosec) of the simulation time of ``step`` (1 ms steps), exact integers."""
    return divmod(step * STEP_NS, NS_PER_S)


def stamp_to_s(stamp: Any) -> float:
    """A builtin_interfaces/Time (or anything with sec, nanosec) in seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def step_of_stamped_cdr(data: bytes) -> int:
    """The step of a serialized message whose first field is a time stamp (a std_msgs/Header,
    or rosgraph_msgs/Clock), read from the CDR bytes without deserializing them.

    CDR: a 4-byte encapsulation header (byte 1 odd: little endian), then int32 sec and uint32
    nanosec. Stamps of the vehicle's topics are exact multiples of STEP_NS."""
    if len(data) < 12:
        raise ValueError(f"a stamped CDR message has at least 12 bytes, got {len(data)}")
    order = "little" if data[1] & 1 else "big"
    sec = int.from_bytes(data[4:8], order, signed=True)
    nanosec = int.from_bytes(data[8:12], order)
    return (sec * NS_PER_S + nanosec) // STEP_NS


def every_steps(rate_hz: float) -> int:
    """Steps between two messages sent at ``rate_hz`` of simulation time (0 for 0 Hz: off)."""
    return int(round(1.0 / (rate_hz * STEP_S))) if rate_hz > 0 else 0
