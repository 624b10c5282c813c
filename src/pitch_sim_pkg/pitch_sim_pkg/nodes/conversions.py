"""Every message <-> core conversion of pitch_sim, in one place.

The vehicle node, the metrics node, the recorder, the replay and the offline bag tools agree on
every field through this module: topic names, QoS profiles, the mapping of ``VehicleState``
fields to stepper attributes, and the fill/read functions.

Importing this module does not import rclpy: the field lists and topic names are plain data, so
the offline tools (no ROS) can use them too. Functions that build QoS profiles or messages import
rclpy / the generated message classes lazily.
"""

from __future__ import annotations

import math
from typing import Any, Iterable, Mapping, Sequence

from pitch_sim_pkg.core.params import ParameterError
# re-exported: the loop's constants, for the users of this module
from pitch_sim_pkg.core.sim_loop import ROAD_COVERAGE_MARGIN_M, STALE_BRAKE, STALE_ROAD  # noqa: F401

# --- topics (absolute names; every node can remap them with `-r /old:=/new`) -------------------
PITCH_TOPIC = "/sprung/pitch"  # pitch_msgs_pkg/SprungPitch, every 1 ms step
STATE_TOPIC = "/vehicle/state"  # pitch_msgs_pkg/VehicleState, at `state_rate_hz` (sim time)
STATE_BATCH_TOPIC = "/vehicle/state_batch"  # pitch_msgs_pkg/VehicleStateBatch, every step, batched
ROAD_TOPIC = "/road/profile"  # pitch_msgs_pkg/RoadProfile segments (transient local)
BRAKE_TOPIC = "/brake/command"  # pitch_msgs_pkg/BrakeCommand (transient local)
BRAKE_DEMAND_TOPIC = "/brake/demand"  # std_msgs/Empty: "brake now"
BRAKE_DEMAND_SERVICE = "/brake/demand_now"  # std_srvs/Trigger: "brake now"
METRICS_TOPIC = "/metrics/ride"  # pitch_msgs_pkg/RideMetrics
PROGRESS_TOPIC = "/flow/progress"  # pitch_msgs_pkg/ConsumerProgress (lockstep flow control)
# The flow-control contract of a declared consumer (vehicle_node `consumers`): publish
# ConsumerProgress(consumer=<its name>, last_step=<last step fully processed>) on PROGRESS_TOPIC
# - at most every ~PROGRESS_EVERY_STEPS steps (every ack costs the vehicle ~100 us of CPU), and
# - again every PROGRESS_RESEND_S of wall time even without news: an ack sent before the
#   vehicle's subscription matched is lost, and a vehicle waiting for it would wait forever.
# The vehicle stays at most `max_lead_steps` (default 2000) ahead of the slowest consumer.
PROGRESS_EVERY_STEPS = 100
PROGRESS_RESEND_S = 0.1
CLOCK_TOPIC = "/clock"  # rosgraph_msgs/Clock, simulation time

# ROAD_COVERAGE_MARGIN_M (imported above from core.sim_loop, where road_covers uses it): road
# the vehicle wants ahead of its front axle.

#: Every topic of the graph with its message type, e.g. for the recorder's default topic list.
GRAPH_TOPICS: dict[str, str] = {
    PITCH_TOPIC: "pitch_msgs_pkg/msg/SprungPitch",
    STATE_TOPIC: "pitch_msgs_pkg/msg/VehicleState",
    STATE_BATCH_TOPIC: "pitch_msgs_pkg/msg/VehicleStateBatch",
    ROAD_TOPIC: "pitch_msgs_pkg/msg/RoadProfile",
    BRAKE_TOPIC: "pitch_msgs_pkg/msg/BrakeCommand",
    METRICS_TOPIC: "pitch_msgs_pkg/msg/RideMetrics",
    PROGRESS_TOPIC: "pitch_msgs_pkg/msg/ConsumerProgress",
    CLOCK_TOPIC: "rosgraph_msgs/msg/Clock",
}

#: Fixed integration step of the vehicle node (s) and in integer nanoseconds (exact stamps).
STEP_S = 1e-3
STEP_NS = 1_000_000

# --- VehicleState <-> stepper ---------------------------------------------------------------------
#: VehicleState field -> attribute of the core stepper (BrakingStepper / RideStepper), in the
#: order of VehicleState.msg. The names are the same on both sides on purpose.
STEPPER_FIELDS: tuple[str, ...] = (
    "distance", "speed", "accel_x",
    "bounce", "bounce_rate", "bounce_accel",
    "pitch", "pitch_rate", "pitch_accel",
    "unsprung_front", "unsprung_rear",
    "wheel_speed_front", "wheel_speed_rear",
    "deflection_front", "deflection_rear",
    "tire_load_front", "tire_load_rear",
    "brake_force_front", "brake_force_rear",
    "slip_front", "slip_rear",
    "brake_torque_front", "brake_torque_rear",
    "road_front", "road_rear",
)
VEHICLE_STATE_TO_STEPPER: dict[str, str] = {f: f for f in STEPPER_FIELDS}

#: VehicleState fields that come from the vehicle's parameters (constant over a run).
PARAM_FIELDS: dict[str, str] = {
    "tire_load_static_front": "static_tire_front",
    "tire_load_static_rear": "static_tire_rear",
    "cg_to_front": "Lf",
    "cg_to_rear": "Lr",
}

#: Brake-input fields written by the vehicle node (the program it follows).
BRAKE_FIELDS: tuple[str, ...] = ("brake_pressure", "brake_demand_time")

#: Input-health fields written by the vehicle node itself.
HEALTH_FIELDS: tuple[str, ...] = ("stale_inputs", "stale_road_steps", "stale_brake_steps")

#: Bits of VehicleState.stale_inputs (same values as the constants in VehicleState.msg).
STALE_NONE = 0  # STALE_ROAD, STALE_BRAKE: imported above from core.sim_loop


def vehicle_state_fields() -> tuple[str, ...]:
    """Every data field of VehicleState besides the header, in .msg order: ``step``, the stepper
    fields, the parameter fields, the health fields."""
    return (("step",) + STEPPER_FIELDS[:17] + ("tire_load_static_front", "tire_load_static_rear")
            + STEPPER_FIELDS[17:] + BRAKE_FIELDS + ("cg_to_front", "cg_to_rear") + HEALTH_FIELDS)


def _check_order() -> None:
    # Guard against the .msg and this module drifting apart (cheap, at import).
    fields = vehicle_state_fields()
    assert len(fields) == len(set(fields)) == (1 + len(STEPPER_FIELDS) + len(PARAM_FIELDS)
                                               + len(BRAKE_FIELDS) + len(HEALTH_FIELDS))


_check_order()


def stamp_from_step(step: int) -> tuple[int, int]:
    """(sec, nanosec) of the simulation time of ``step`` (1 ms steps), exact integers."""
    ns = step * STEP_NS
    return ns // 1_000_000_000, ns % 1_000_000_000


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
    return (sec * 1_000_000_000 + nanosec) // STEP_NS


def every_steps(rate_hz: float) -> int:
    """Steps between two messages sent at ``rate_hz`` of simulation time (0 for 0 Hz: off)."""
    return int(round(1.0 / (rate_hz * STEP_S))) if rate_hz > 0 else 0


def check_lockstep_periods(max_lead_steps: int, periods_steps: Mapping[str, int]) -> None:
    """Lockstep: a consumer may count every topic the vehicle publishes in its progress (the
    recorder does), so each topic's next message must fit in the lead, or the vehicle would
    wait for a progress report that needs it. Raises ParameterError naming the first that
    does not (``periods_steps``: the parameter's text, e.g. 'batch_size = 10' -> steps)."""
    for what, steps in periods_steps.items():
        if steps > max_lead_steps:
            raise ParameterError(f"{what} is a message every {steps} steps, more than "
                                 f"max_lead_steps = {max_lead_steps}: in lockstep with consumers "
                                 f"it must be at most max_lead_steps")


def stamp_to_s(stamp: Any) -> float:
    """A builtin_interfaces/Time (or anything with sec, nanosec) in seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def step_time_s(step: int) -> float:
    """Simulation time of ``step`` (s), computed as the library does: k·dt."""
    return step * STEP_S


def make_state_filler(stepper: Any, params: Any):
    """A function ``fill(msg, step, stale_mask, stale_road, stale_brake, pressure, demand_time)``
    copying the stepper's current state into a VehicleState ``msg`` (header stamp included).

    The stepper fields are copied by explicit attribute reads of the bound stepper (no per-step
    dictionary or getattr loop: this runs every 1 ms). Fields a stepper does not have (the linear
    ride model has no wheels or brakes) are filled once by :func:`prepare_state_msg`.
    """
    present = tuple(f for f in STEPPER_FIELDS if hasattr(stepper, f))
    lines = ["def fill(m, step, stale_mask, stale_road, stale_brake, pressure, demand_time):",
             "    s = stepper",
             "    ns = step * STEP_NS",
             "    st = m.header.stamp",
             "    st.sec = ns // 1000000000",
             "    st.nanosec = ns % 1000000000",
             "    m.step = step"]
    lines += [f"    m.{f} = s.{f}" for f in present]
    lines += ["    m.brake_pressure = pressure",
              "    m.brake_demand_time = demand_time",
              "    m.stale_inputs = stale_mask",
              "    m.stale_road_steps = stale_road",
              "    m.stale_brake_steps = stale_brake"]
    scope: dict[str, Any] = {"stepper": stepper, "STEP_NS": STEP_NS}
    exec("\n".join(lines), scope)  # noqa: S102 - generated from the fixed field tuple above
    return scope["fill"]


def prepare_state_msg(msg: Any, stepper: Any, params: Any) -> Any:
    """Set the constant fields of a VehicleState ``msg`` once: frame, geometry, static loads, and
    0.0 for any stepper field the model does not have (e.g. brake forces in the ride model)."""
    msg.header.frame_id = "sprung_cg"
    for f, attr in PARAM_FIELDS.items():
        setattr(msg, f, float(getattr(params, attr)))
    for f in STEPPER_FIELDS:
        if not hasattr(stepper, f):
            setattr(msg, f, 0.0)
    return msg


def state_dict(msg: Any) -> dict[str, float]:
    """A VehicleState message as a flat dict (``t`` in s plus every data field)."""
    out: dict[str, float] = {"t": stamp_to_s(msg.header.stamp)}
    for f in vehicle_state_fields():
        out[f] = getattr(msg, f)
    return out


def batch_columns(batches: Iterable[Any], fields: Sequence[str] | None = None) -> dict[str, list]:
    """Columns (field -> list) from VehicleStateBatch messages, in order; ``t`` included."""
    names = tuple(fields) if fields is not None else vehicle_state_fields()
    cols: dict[str, list] = {"t": []}
    for f in names:
        cols[f] = []
    for b in batches:
        for s in b.samples:
            cols["t"].append(stamp_to_s(s.header.stamp))
            for f in names:
                cols[f].append(getattr(s, f))
    return cols


# --- SprungPitch ----------------------------------------------------------------------------------
SPRUNG_PITCH_FIELDS: tuple[str, ...] = ("step", "pitch", "pitch_rate", "pitch_accel")


def make_pitch_filler(stepper: Any):
    """A function ``fill(msg, step)`` copying pitch, its rate and acceleration into SprungPitch."""
    def fill(m, step, s=stepper, step_ns=STEP_NS):
        ns = step * step_ns
        st = m.header.stamp
        st.sec = ns // 1_000_000_000
        st.nanosec = ns % 1_000_000_000
        m.step = step
        m.pitch = s.pitch
        m.pitch_rate = s.pitch_rate
        m.pitch_accel = s.pitch_accel
    return fill


# --- BrakeCommand <-> core.brake_actuation --------------------------------------------------------
def brake_command_fields(act: Any) -> dict[str, float]:
    """BrakeCommand program fields for a ``BrakeActuation`` (NaN for 'none' values)."""
    from pitch_sim_pkg.core.brake_actuation import demand_time_or_nan

    return {
        "demand_time": demand_time_or_nan(act),
        "reaction_lag": float(act.reaction_lag_s),
        "rise_time": float(act.rise_time_s),
        "target_pressure": float(act.target_pressure_kpa),
        "torque_gain": float(act.torque_gain_nm_per_kpa),
        "front_share": math.nan if act.front_share is None else float(act.front_share),
    }


def fill_brake_command(msg: Any, act: Any, t_s: float, valid_until_s: float,
                       share_front: float | None) -> Any:
    """Fill a BrakeCommand from a ``BrakeActuation`` evaluated at simulation time ``t_s``.

    ``share_front`` is the front torque share to report in torque_front/torque_rear (the vehicle's
    static split when the program leaves it to the vehicle); None leaves the torques NaN.
    """
    from pitch_sim_pkg.core import brake_actuation as ba

    for k, v in brake_command_fields(act).items():
        setattr(msg, k, v)
    p = ba.pressure_kpa(t_s, act)
    msg.phase = ba.phase(t_s, act)
    msg.pressure = p
    share = act.front_share if act.front_share is not None else share_front
    total = act.torque_gain_nm_per_kpa * p
    msg.torque_front = math.nan if share is None else total * share
    msg.torque_rear = math.nan if share is None else total * (1.0 - share)
    msg.valid_until = valid_until_s
    sec, nsec = divmod(int(round(t_s * 1e9)), 1_000_000_000)
    msg.header.stamp.sec = sec
    msg.header.stamp.nanosec = nsec
    msg.header.frame_id = ""
    return msg


def check_brake_command(msg: Any) -> None:
    """Reject a BrakeCommand whose reported values are impossible (ParameterError naming the
    first bad value and the allowed range): pressure finite and >= 0, torques finite and >= 0
    or NaN ("not reported"), valid_until not NaN (+inf: valid for ever). The program fields are
    checked by the core (BrakeActuation)."""
    from pitch_sim_pkg.core.params import ParameterError

    p = msg.pressure
    if not (math.isfinite(p) and p >= 0.0):
        raise ParameterError(f"pressure = {p:g} kPa is out of range: must be finite and >= 0")
    for name in ("torque_front", "torque_rear"):
        v = getattr(msg, name)
        if not math.isnan(v) and not (math.isfinite(v) and v >= 0.0):
            raise ParameterError(f"{name} = {v:g} N m is out of range: must be finite and >= 0 "
                                 "(NaN: not reported)")
    if math.isnan(msg.valid_until):
        raise ParameterError("valid_until = nan s is not a number (+inf: valid for ever)")


def actuation_from_command(msg: Any):
    """The ``BrakeActuation`` a BrakeCommand describes (checked by :func:`check_brake_command`,
    validated by the core)."""
    from pitch_sim_pkg.core.brake_actuation import BrakeActuation

    check_brake_command(msg)
    demand = msg.demand_time
    return BrakeActuation(
        demand_time_s=None if math.isnan(demand) else demand,
        reaction_lag_s=msg.reaction_lag,
        rise_time_s=msg.rise_time,
        target_pressure_kpa=msg.target_pressure,
        torque_gain_nm_per_kpa=msg.torque_gain,
        front_share=None if math.isnan(msg.front_share) else msg.front_share,
    )


# --- RoadProfile <-> core.road --------------------------------------------------------------------
def fill_road_segment(msg: Any, road: Any, i0: int, i1: int, index: int, road_class: str,
                      gd_n0: float, waviness: float) -> Any:
    """Fill a RoadProfile with samples ``i0..i1`` (inclusive) of a ``SampledRoad``."""
    msg.segment_index = index
    msg.start_distance = road.start_distance + i0 * road.spacing
    msg.spacing = road.spacing
    msg.elevation = road.elevation[i0:i1 + 1].tolist()
    msg.road_class = road_class
    msg.gd_n0 = float(gd_n0)
    msg.waviness = float(waviness)
    msg.seed = int(road.seed)
    return msg


def check_road_segment(msg: Any, spacing: float | None = None) -> None:
    """Raise ValueError (one line) if a RoadProfile segment cannot be part of a road: fewer than
    2 samples, non-finite values, spacing <= 0 or different from ``spacing``."""
    import numpy as np

    n = len(msg.elevation)
    if n < 2:
        raise ValueError(f"road segment {msg.segment_index}: {n} samples, need >= 2")
    if not (math.isfinite(msg.spacing) and msg.spacing > 0):
        raise ValueError(f"road segment {msg.segment_index}: spacing = {msg.spacing!r} m must be > 0")
    if spacing is not None and abs(msg.spacing - spacing) > 1e-12 * spacing:
        raise ValueError(f"road segment {msg.segment_index}: spacing {msg.spacing:g} m differs "
                         f"from the road's {spacing:g} m")
    if not math.isfinite(msg.start_distance):
        raise ValueError(f"road segment {msg.segment_index}: start_distance = {msg.start_distance!r} m")
    elev = np.asarray(msg.elevation, dtype=float)
    bad = np.flatnonzero(~np.isfinite(elev))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"road segment {msg.segment_index}: elevation[{i}] = {elev[i]:g} m is "
                         f"not finite ({bad.size} such sample{'s' if bad.size > 1 else ''})")


def check_road_join(msg: Any, segments: Mapping[int, Any]) -> None:
    """Raise ValueError (one line) if segment ``msg`` does not join its neighbours by index in
    ``segments`` (index -> RoadProfile): it must start where segment i-1 ends and end where
    segment i+1 starts (consecutive segments share one sample)."""
    i, dx = msg.segment_index, msg.spacing
    prev = segments.get(i - 1)
    if prev is not None:
        end = prev.start_distance + (len(prev.elevation) - 1) * prev.spacing
        if abs(msg.start_distance - end) > 1e-6 * dx:
            raise ValueError(f"road segment {i}: start_distance = {msg.start_distance:.6g} m does "
                             f"not join segment {i - 1}, which ends at {end:.6g} m")
    nxt = segments.get(i + 1)
    if nxt is not None:
        end = msg.start_distance + (len(msg.elevation) - 1) * dx
        if abs(nxt.start_distance - end) > 1e-6 * dx:
            raise ValueError(f"road segment {i}: its end at {end:.6g} m does not join segment "
                             f"{i + 1}, which starts at {nxt.start_distance:.6g} m")


def first_nonfinite(msg: Any, fields: Sequence[str]) -> tuple[str, float] | None:
    """(field, value) of the first non-finite float among ``fields`` of ``msg``, else None."""
    for f in fields:
        v = getattr(msg, f)
        if not math.isfinite(v):
            return f, v
    return None


def road_from_segments(segments: Sequence[Any]):
    """One ``SampledRoad`` from consecutive RoadProfile segments (sorted by start distance; each
    segment's last sample is the next one's first). Raises ValueError on a gap."""
    import numpy as np

    from pitch_sim_pkg.core.road import SampledRoad

    segs = sorted(segments, key=lambda s: s.start_distance)
    parts = []
    dx = segs[0].spacing
    for a, b in zip(segs, segs[1:]):
        end_a = a.start_distance + (len(a.elevation) - 1) * dx
        if abs(b.start_distance - end_a) > 1e-6 * dx:
            raise ValueError(f"road segments {a.segment_index} and {b.segment_index} do not join: "
                             f"{end_a:.6g} m vs {b.start_distance:.6g} m")
        parts.append(np.asarray(a.elevation)[:-1])
    parts.append(np.asarray(segs[-1].elevation))
    return SampledRoad(start_distance=segs[0].start_distance, spacing=dx,
                       elevation=np.concatenate(parts), name=segs[0].road_class,
                       seed=int(segs[0].seed))


# --- QoS --------------------------------------------------------------------------------------------
#: Depth of the per-step streams in realtime mode (1 s of /sprung/pitch): a reliable reader
#: descheduled for less than that (a loaded 2-core machine) loses nothing.
STREAM_DEPTH = 1000
#: History of /vehicle/state_batch kept by the writer in realtime mode (s of simulation).
BATCH_HISTORY_S = 5.0


#: Keep-last depth of the event topics (/brake/command, /metrics/ride): what a reliable writer
#: still holds to resend to a reader whose transport dropped samples (Fast DDS repairs after its
#: 3 s heartbeat): 20 s of brake lease renewals, 10 s of simulation of metrics at 10 Hz.
EVENT_DEPTH = 100


def span_depth(span_steps: int, every_steps: int) -> int:
    """Keep-last depth of a topic published every ``every_steps`` steps that holds the last
    ``span_steps`` steps of it (+2 for a partial sample at each end; at least 10)."""
    return max(10, span_steps // every_steps + 2)


def stream_qos(depth: int = STREAM_DEPTH):
    """Reliable, volatile, keep-last ``depth``: /clock, the flow-control progress, state readers.

    A reliable writer matches both reliable (rclpy's default) and best-effort (sensor-data)
    readers."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=int(depth), history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)


def latched_qos(depth: int = 1):
    """Reliable, transient-local, keep-last ``depth``: the brake command and the road segments,
    so a node that starts late still gets the current program / road window."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=int(depth), history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def control_qos(depth: int = 100):
    """Reliable, volatile: flow-control progress reports and metrics."""
    return stream_qos(depth)


def ride_statistics_to_dict(stats: Any) -> dict[str, Any]:
    """A RideStatistics message as a flat dict (the 5 points as a list)."""
    names = ("duration", "sample_count", "rms_pitch_accel", "rms_vertical_accel",
             "dlc_front", "dlc_rear", "rms_travel_front", "rms_travel_rear", "peak_pitch",
             "peak_travel_front", "peak_travel_rear")
    out: dict[str, Any] = {n: getattr(stats, n) for n in names}
    out["rms_vertical_accel_points"] = [float(v) for v in stats.rms_vertical_accel_points]
    return out


def fill_ride_statistics(msg: Any, summary: Mapping[str, Any]) -> Any:
    """Fill a RideStatistics message from an ``online_stats`` summary dict."""
    msg.duration = float(summary["duration"])
    msg.sample_count = int(summary["sample_count"])
    msg.rms_pitch_accel = float(summary["rms_pitch_accel"])
    msg.rms_vertical_accel = float(summary["rms_vertical_accel"])
    msg.rms_vertical_accel_points = [float(v) for v in summary["rms_vertical_accel_points"]]
    msg.dlc_front = float(summary["dlc_front"])
    msg.dlc_rear = float(summary["dlc_rear"])
    msg.rms_travel_front = float(summary["rms_travel_front"])
    msg.rms_travel_rear = float(summary["rms_travel_rear"])
    msg.peak_pitch = float(summary["peak_pitch"])
    msg.peak_travel_front = float(summary["peak_travel_front"])
    msg.peak_travel_rear = float(summary["peak_travel_rear"])
    return msg
