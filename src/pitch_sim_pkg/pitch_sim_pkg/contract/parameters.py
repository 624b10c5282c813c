"""Each node's parameters (``contract.schema.Param`` specs) and the core objects they describe.

Derived from the core dataclasses where one exists: the vehicle's fields from
``core.params.VehicleParams`` (defaults of the configuration and tuning), the brake program
from ``core.brake_actuation.BrakeActuation``, the braking options (``gravity_term``,
``stop_speed_mps``) from ``core.braking_model.BrakingOptions``. Each default is written once, in
the core; the nodes declare these specs, the launcher validates a scenario with them
(:func:`check_scenario`), the docs table and ``pitch-tables`` read them. Sentinels: NaN / ""
(``contract.schema``).

The ``*_from_values`` functions build the core object a node's values describe, validated by
the core (one-line ParameterError); they are the nodes' group checks, and the launcher's
(the vehicle node's own: :func:`vehicle_node_check`; its stepper: ``contract.steppers``).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from pitch_sim_pkg.contract.clock import every_steps
from pitch_sim_pkg.contract.flow import check_lockstep_periods
from pitch_sim_pkg.contract.schema import (Param, check_values, field_default, is_absent,
                                           params_from_dataclass, to_core)
from pitch_sim_pkg.contract.topics import GRAPH_TOPICS
from pitch_sim_pkg.core import measures
from pitch_sim_pkg.core import params as vp
from pitch_sim_pkg.core import road as rd
from pitch_sim_pkg.core import sim_loop
from pitch_sim_pkg.core.brake_actuation import BrakeActuation
from pitch_sim_pkg.core.braking_model import BrakingOptions
from pitch_sim_pkg.core.params import ParameterError

VEHICLE_NODE = "vehicle_node"
ROAD_NODE = "road_profile_node"
BRAKE_NODE = "brake_node"
METRICS_NODE = "metrics_node"
FOXGLOVE_NODE = "pitch_foxglove"
FOXGLOVE_DEFAULT_PORT = 8765  # Foxglove WebSocket's usual port

MODES = ("realtime", "lockstep")
MODELS = ("eq20", "eq1")
ENDS = sim_loop.ENDS  # the loop's end conditions
ROAD_NAMES = ("flat", "custom", "file") + tuple(rd.ROAD_ALIASES) + tuple(rd.ROAD_CLASSES)
#: The vehicle parameters whose values set the defaults of the others (declared first).
VEHICLE_LABELS = ("config", "tuning")


# --- vehicle_node ---------------------------------------------------------------------------
def _check_config(value: str) -> None:
    vp.vehicle(value)  # the core's sentence for an unknown configuration


def _check_tuning(value: str) -> None:
    if value != "custom" and value not in vp.TUNING_NAMES:
        raise ParameterError(f"unknown tuning {value!r}; allowed: {', '.join(vp.TUNING_NAMES)} "
                             "(or custom with explicit ksf and ksr)")


def _field_check(name: str) -> Any:
    def check(value: Any) -> None:
        vp.check_value(name, None if isinstance(value, float) and math.isnan(value) else value)
    return check


def vehicle_base(config: Any = "I", tuning: Any = "S1") -> vp.VehicleParams:
    """The paper vehicle whose values are the defaults of the other vehicle fields for the given
    ``config``/``tuning`` (configuration I / S1 where they name no paper case)."""
    base = vp.vehicle(config if config in vp.CONFIGURATIONS else "I",
                      tuning if tuning in vp.TUNING_NAMES else "S1")
    try:
        return base.replace(config=str(config), tuning=str(tuning))
    except ParameterError:
        return base  # a bad label: rejected by the label's own check


def vehicle_param_specs(base: vp.VehicleParams | None = None) -> list[Param]:
    """One Param per VehicleParams field, defaults from ``base`` (default: configuration I, S1)."""
    base = base or vehicle_base()
    out = [
        Param("config", base.config, "vehicle configuration of the paper (Sec. 3)", kind="str",
              check=_check_config, runtime=False),
        Param("tuning", base.tuning, "suspension tuning of the paper (Tables 1-3), or custom "
              "(explicit ksf, ksr)", kind="str", check=_check_tuning, runtime=False),
    ]
    for name in vp.FIELD_NAMES:
        if name in VEHICLE_LABELS:
            continue
        r = vp.field_range(name)
        default = getattr(base, name)
        out.append(Param(name, math.nan if default is None else float(default),
                         vp.FIELD_DOCS[name].rsplit(" (", 1)[0], unit=r.unit, lo=r.lo, hi=r.hi,
                         lo_open=not r.lo_inc, hi_open=not r.hi_inc, check=_field_check(name),
                         runtime=False, absent=r.absent))
    return out


def vehicle_node_own_specs() -> list[Param]:
    """The vehicle node's own parameters (besides the vehicle's fields)."""
    return [
        Param("mode", "realtime", "realtime: paced by the wall clock at 1 kHz; lockstep: as fast "
              "as the slowest consumer allows, waiting for every input", kind="str", choices=MODES,
              runtime=False),
        Param("model", "eq20", "eq20: braking model (Eq. 20, 7 DOF); eq1: linear ride model "
              "(Eq. 1, 4 DOF, constant speed)", kind="str", choices=MODELS, runtime=False),
        Param("initial_speed_kmh", 100.0, "initial (eq20) or constant (eq1) forward speed",
              unit="km/h", lo=0.0, hi=300.0, lo_open=True, runtime=False),
        Param("pitch_margin", math.nan, "pitch margin PM = a_k/L; when set the spring rates are "
              "ksf = kb(1-D-2PM)/2, ksr = kb(1+D+2PM)/2 (core.measures.with_pitch_margin)",
              runtime=False, absent="the tuning's spring rates"),
        *params_from_dataclass(BrakingOptions, ("gravity_term", "stop_speed_mps"), runtime=False),
        Param("end", "none", "end of the run: none (until stopped), stop (V < stop_speed_mps), "
              "duration (after duration_s)", kind="str", choices=ENDS),
        Param("duration_s", 60.0, "simulated duration when end = duration", unit="s", lo=0.0,
              hi=1e6, lo_open=True),
        Param("road_input", "topic", "topic: road segments from /road/profile (flat until the "
              "first arrives in realtime); flat: ignore the topic", kind="str",
              choices=("topic", "flat"), runtime=False),
        Param("brake_input", "topic", "topic: brake program from /brake/command (no brake until "
              "the first arrives in realtime); none: never brake", kind="str",
              choices=("topic", "none"), runtime=False),
        Param("state_rate_hz", 50.0, "rate of /vehicle/state in simulation time (0: off)",
              unit="Hz", lo=0.0, hi=1000.0, runtime=False),
        Param("batch_size", 10, "samples per /vehicle/state_batch message", kind="int", lo=1,
              hi=1000, runtime=False),
        Param("clock_every_steps", 10, "publish /clock every this many steps", kind="int", lo=1,
              hi=1000, runtime=False),
        Param("consumers", "", "lockstep: comma-separated names of the consumers "
              "(ConsumerProgress.consumer) the vehicle waits for; also drained at the end of a run",
              kind="str", runtime=False, absent="none"),
        Param("max_lead_steps", 2000, "lockstep: most steps the vehicle may run ahead of its "
              "slowest consumer", kind="int", lo=1, hi=1_000_000, runtime=False),
        Param("drain_timeout_s", 5.0, "at the end of a run, wait this long (wall) for the "
              "consumers to report the last step", unit="s", lo=0.0, hi=600.0),
        Param("spin_us", 200, "realtime: spin-wait this long before each deadline instead of "
              "sleeping", unit="us", kind="int", lo=0, hi=1000, runtime=False),
        Param("nice", -10, "scheduling niceness of the stepping thread, in both modes (lower = "
              "more CPU share; needs privileges below 0, else left unchanged with a warning)", kind="int",
              lo=-20, hi=19, runtime=False),
        Param("fifo_priority", 10, "realtime: SCHED_FIFO priority of the stepping thread, its "
              "other threads (executor, DDS) one below (with a CPU of its own: only they, at this "
              "priority), when the OS permits it (CAP_SYS_NICE or an rtprio limit; else normal "
              "scheduling, said once); 0: normal scheduling", kind="int", lo=0, hi=99, runtime=False),
        Param("cpu", -1, "realtime: give the stepping thread this CPU to itself and busy-wait "
              "between steps (no sleep: an idle virtual CPU can wake ms late); the node's other "
              "threads, and under pitch-graph the other nodes, run on the remaining CPUs. "
              "-1: no pinning; -2: the last CPU, if there are at least two", kind="int", lo=-2,
              hi=4095, runtime=False),
        Param("timing_json", "", "write the timing statistics of the run to this file at the end",
              kind="str", absent="don't"),
    ]


def vehicle_node_specs(config: Any = "I", tuning: Any = "S1") -> list[Param]:
    """Every vehicle_node parameter, the vehicle's defaults those of ``config``/``tuning``."""
    return vehicle_param_specs(vehicle_base(config, tuning)) + vehicle_node_own_specs()


def vehicle_label_specs() -> list[Param]:
    """config and tuning: declared first, their values set the other fields' defaults."""
    return [p for p in vehicle_param_specs() if p.name in VEHICLE_LABELS]


def vehicle_specs_after_labels(given: Mapping[str, Any]) -> list[Param]:
    """Every other vehicle_node parameter, with the defaults of the ``given`` config/tuning."""
    return [p for p in vehicle_node_specs(given.get("config", "I"), given.get("tuning", "S1"))
            if p.name not in VEHICLE_LABELS]


def vehicle_from_values(values: Mapping[str, Any]) -> vp.VehicleParams:
    """The VehicleParams a vehicle node's parameter values describe (validated by the core).

    The configuration and tuning fill the paper's values; every field that differs from them is
    an override (so explicit spring rates give a custom tuning); a ``pitch_margin`` that is set
    then replaces the spring rates (``core.measures.with_pitch_margin``)."""
    config = values.get("config", "I")
    tuning = values.get("tuning", "S1")
    base = vp.vehicle(config, tuning if tuning in vp.TUNING_NAMES else "S1")
    overrides: dict[str, Any] = {}
    for name in vp.FIELD_NAMES:
        if name in VEHICLE_LABELS or name not in values:
            continue
        v = values[name]
        if isinstance(v, float) and math.isnan(v) and name in ("csf", "csr"):
            v = None  # the sentinel: from damping_ratio
        elif v is not None:
            v = float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v
        if v != getattr(base, name):
            overrides[name] = v
    if tuning not in vp.TUNING_NAMES and not ("ksf" in overrides and "ksr" in overrides):
        # custom tuning named but the rates equal the base's: still explicit rates
        overrides.setdefault("ksf", base.ksf)
        overrides.setdefault("ksr", base.ksr)
    params = vp.vehicle(config, tuning, **overrides)
    pm = values.get("pitch_margin", math.nan)
    if not (isinstance(pm, float) and math.isnan(pm)):
        params = measures.with_pitch_margin(params, pm)
    return params


def consumer_names(value: str) -> tuple[str, ...]:
    """The ``consumers`` parameter ('metrics_node, recorder') as names."""
    return tuple(c.strip() for c in value.split(",") if c.strip())


def vehicle_node_check(values: Mapping[str, Any]) -> vp.VehicleParams:
    """The vehicle node's group check: in lockstep with consumers, each topic's period fits in
    the lead (``flow.check_lockstep_periods``); then the vehicle of ``values``
    (:func:`vehicle_from_values`: the core validates, PM applied once)."""
    if values["mode"] == "lockstep" and consumer_names(values["consumers"]):
        periods = {f"{name} = {values[name]:g}": steps for name, steps in (
            ("batch_size", values["batch_size"]),
            ("clock_every_steps", values["clock_every_steps"]),
            ("state_rate_hz", every_steps(values["state_rate_hz"]))) if steps}
        check_lockstep_periods(values["max_lead_steps"], periods)
    return vehicle_from_values(values)


# --- brake_node -----------------------------------------------------------------------------
def brake_node_specs() -> list[Param]:
    """The brake node's parameters: the BrakeActuation fields, then the lease."""
    return [
        # inf (a demand that never comes) is the "no demand" value, as in the core: no NaN
        *params_from_dataclass(BrakeActuation, demand_time_s={"absent": ""}),
        Param("lease_s", 1.0, "simulation time a command stays valid beyond the latest vehicle "
              "time seen (valid_until)", unit="s", lo=0.0, hi=3600.0, lo_open=True),
        Param("republish_period_s", 0.2, "wall-clock period of re-publishing the command",
              unit="s", lo=0.0, hi=60.0, lo_open=True, runtime=False),
    ]


_ACTUATION_SPECS = {p.name: p for p in params_from_dataclass(BrakeActuation)}


def actuation_from_values(values: Mapping[str, Any]) -> BrakeActuation:
    """The core's BrakeActuation for brake_node values (missing names: the core's defaults)."""
    return BrakeActuation(**{n: to_core(p, values[n]) for n, p in _ACTUATION_SPECS.items()
                             if n in values})


# --- road_profile_node ----------------------------------------------------------------------
def road_node_specs() -> list[Param]:
    """The road node's parameters."""
    return [
        Param("road", "flat", "road: flat, an ISO 8608 class A..H or smooth/medium/rough "
              "(A/B/C), custom (gd_n0 and waviness) or file (profile_file)", kind="str",
              choices=ROAD_NAMES, runtime=False),
        Param("gd_n0", rd.road_spec("B").gd_n0, "ISO 8608 displacement PSD Gd(n0) at n0 = 0.1 "
              "cycle/m (road = custom)", unit="m^3", lo=0.0, lo_open=True, runtime=False),
        Param("waviness", field_default(rd.RoadSpec, "waviness"), "ISO 8608 exponent w (road = custom)",
              lo=0.0, hi=5.0, lo_open=True, runtime=False),
        Param("seed", 0, "random seed of the synthesized profile", kind="int", lo=0,
              hi=2 ** 32 - 1, runtime=False),
        Param("spacing_m", 0.05, "distance between road samples", unit="m", lo=0.0, hi=10.0,
              lo_open=True, runtime=False),
        Param("length_m", 5000.0, "length of the synthesized road from road distance 0",
              unit="m", lo=0.0, hi=1e6, lo_open=True, runtime=False),
        Param("period_m", math.nan, "period of the synthesized profile; the study's time-domain "
              "roads use V*record_s (core.study.study_roads)", unit="m", lo=0.0, hi=1e6,
              lo_open=True, runtime=False, absent="the FFT length"),
        Param("profile_file", "", "CSV file of distance,elevation rows (road = file)", kind="str",
              runtime=False, absent="none"),
        Param("look_ahead_m", 100.0, "road published ahead of the rear axle (must exceed the "
              "wheelbase)", unit="m", lo=1.0, hi=1e5),
        Param("segment_length_m", 25.0, "length of one RoadProfile segment", unit="m", lo=0.0,
              hi=1e4, lo_open=True, runtime=False),
    ]


_ROAD_SPECS = {p.name: p for p in road_node_specs()}


def road_from_values(v: Mapping[str, Any]) -> tuple[rd.SampledRoad, str, float, float]:
    """(road, class label, Gd(n0), w) for road node values; the core validates."""
    name = v["road"]
    dx, length, seed = v["spacing_m"], v["length_m"], v["seed"]
    if name == "file":
        if is_absent(_ROAD_SPECS["profile_file"], v["profile_file"]):
            raise ParameterError("road = file needs profile_file (a CSV of distance,elevation)")
        return rd.load_csv(v["profile_file"], spacing_m=dx), "file", 0.0, 0.0
    if name == "flat":
        n = int(math.ceil(length / dx - 1e-9)) + 1
        return rd.SampledRoad(0.0, dx, np.zeros(n), name="flat"), "flat", 0.0, 0.0
    if name == "custom":
        spec = rd.RoadSpec(gd_n0=v["gd_n0"], waviness=v["waviness"], name="custom")
    else:
        spec = rd.road_spec(name)
    label = rd.ROAD_ALIASES.get(name, name)
    period = to_core(_ROAD_SPECS["period_m"], v.get("period_m", math.nan))
    return (rd.synthesize(spec, length, dx, seed, 0.0, period_m=period), label, spec.gd_n0,
            spec.waviness)


def check_road_values(v: Mapping[str, Any]) -> None:
    """Group check without synthesizing a long road: the core's checks on a short one."""
    short = dict(v)
    if v["road"] != "file" and is_absent(_ROAD_SPECS["period_m"], v.get("period_m", math.nan)):
        short["length_m"] = min(v["length_m"], 100 * v["spacing_m"])
    road, *_ = road_from_values(short)
    if int(round(v["segment_length_m"] / road.spacing)) < 1:
        raise ParameterError(f"segment_length_m = {v['segment_length_m']:g} m is shorter than "
                             f"the spacing {road.spacing:g} m")


# --- metrics_node ---------------------------------------------------------------------------
def metrics_node_specs() -> list[Param]:
    """The metrics node's parameters."""
    return [
        Param("window_s", 10.0, "length of the sliding window", unit="s", lo=0.0, hi=3600.0,
              lo_open=True, runtime=False),
        Param("publish_rate_hz", 10.0, "RideMetrics rate in simulation time", unit="Hz",
              lo=0.0, hi=1000.0, lo_open=True),
        *params_from_dataclass(BrakingOptions, ("stop_speed_mps",), runtime=False),
        Param("warmup_s", 0.0, "ride measures ignore the samples before this simulation time "
              "(the study's time-domain warm-up); braking measures do not", unit="s", lo=0.0,
              hi=1e6, runtime=False),
        Param("pitch_source", "batch", "where pitch samples come from: batch (/vehicle/state_batch) "
              "or topic (/sprung/pitch, 1 message per step)", kind="str",
              choices=("batch", "topic"), runtime=False),
        Param("consumer_name", "", "report progress on /flow/progress under this name "
              "(lockstep flow control)", kind="str", runtime=False, absent="don't"),
        Param("ack_every_steps", 100, "report progress at least every this many steps",
              kind="int", lo=1, hi=1_000_000),
        Param("log_period_s", 1.0, "log a one-line progress report every this much simulation "
              "time (0: never)", unit="s", lo=0.0, hi=3600.0),
        Param("summary_json", "", "write the final summary to this file at shutdown",
              kind="str", absent="don't"),
    ]


# --- the graph ------------------------------------------------------------------------------
def node_specs(config: Any = "I", tuning: Any = "S1") -> dict[str, dict[str, Param]]:
    """node -> {param name: Param} of every node the launcher starts (vehicle defaults those of
    ``config``/``tuning``)."""
    return {
        VEHICLE_NODE: {p.name: p for p in vehicle_node_specs(config, tuning)},
        ROAD_NODE: {p.name: p for p in road_node_specs()},
        BRAKE_NODE: {p.name: p for p in brake_node_specs()},
        METRICS_NODE: {p.name: p for p in metrics_node_specs()},
    }


def defaults(node: str, values: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """``node``'s defaults updated with ``values`` (the vehicle's follow its config/tuning)."""
    values = dict(values or {})
    specs = node_specs(values.get("config", "I"), values.get("tuning", "S1"))[node]
    return {**{n: p.default for n, p in specs.items()}, **{n: v for n, v in values.items() if n in specs}}


def check_scenario(params: Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """A scenario's node -> values, each value checked alone and each node's values together
    (the core objects built once from them); the normalized values. ParameterError, one line.
    The section ``/**`` (every node) may hold only rclpy's own ``use_sim_time``."""
    out: dict[str, dict[str, Any]] = {}
    for node, values in params.items():
        if node == "/**":
            out[node] = dict(values)
            continue
        v = dict(values)
        specs = node_specs(v.get("config", "I"), v.get("tuning", "S1")).get(node)
        if specs is None:
            raise ParameterError(f"unknown node {node!r} in the parameters; nodes: "
                                 + ", ".join(sorted(node_specs())) + " (and /** for all)")
        out[node] = check_values(specs, v, node)
    group = {VEHICLE_NODE: vehicle_from_values, BRAKE_NODE: actuation_from_values,
             ROAD_NODE: check_road_values}
    for node, check in group.items():
        check(defaults(node, out.get(node)))
    return out

def _check_foxglove_topics(topics: list[str]) -> None:
    for t in topics:
        if t not in GRAPH_TOPICS:
            raise ParameterError(f"topics: {t!r} is not a topic of the graph; allowed: "
                                 + ", ".join(GRAPH_TOPICS))
    if len(set(topics)) != len(topics):
        raise ParameterError(f"topics = {topics!r} names a topic twice")


def foxglove_node_specs() -> list[Param]:
    """pitch-foxglove's parameters (host, port, topics: at the next start; max_rate_hz: at once)."""
    return [
        Param("host", "127.0.0.1", "address the WebSocket server listens on (0.0.0.0: every "
              "interface, e.g. in Docker)", kind="str", runtime=False),
        Param("port", FOXGLOVE_DEFAULT_PORT, "TCP port of the WebSocket server (0: any free port, "
              "logged)", kind="int", lo=0, hi=65535, runtime=False),
        Param("topics", list(GRAPH_TOPICS), "topics served (each a topic of the graph)",
              kind="str_array", check=_check_foxglove_topics, runtime=False),
        Param("max_rate_hz", 0.0, "most messages per second of wall time forwarded on each "
              "per-step topic (/sprung/pitch, /vehicle/state, /vehicle/state_batch, /clock); "
              "0: every message", unit="Hz", lo=0.0),
    ]


# --- pitch-record's options -------------------------------------------------------------------
#: pitch-record --duration-s (the writer's --chunk-size and --flush-interval-s: bags.WRITER_SPECS).
RECORD_DURATION_S = Param("duration_s", 0.0, "stop by itself after this wall time", unit="s",
                          lo=0.0, lo_open=True, hi=1e6)


# --- pitch-replay's options -------------------------------------------------------------------
REPLAY_RATE = Param("rate", 1.0, "speed factor (1: as recorded)", lo=0.0, lo_open=True, hi=1e6)
REPLAY_START_S = Param("start", 0.0, "skip this many seconds of the bag", unit="s", lo=0.0, hi=1e9)
REPLAY_WAIT_TIMEOUT_S = Param("wait_timeout_s", 10.0, "longest wait for --wait-subscribers",
                              unit="s", lo=0.0, lo_open=True, hi=3600.0)


# --- pitch-graph's and pitch-study run's options --------------------------------------------------
#: pitch-graph --foxglove-port: the port it waits on, so 0 (any free port) is the node's only.
GRAPH_FOXGLOVE_PORT = Param("foxglove_port", FOXGLOVE_DEFAULT_PORT, "TCP port of the live view",
                            kind="int", lo=1, hi=65535)
#: pitch-study run --duration-s (ride: = --record-s; braking: the longest stop).
RUN_DURATION_S = Param("duration_s", None, "ride: the measured seconds after the warm-up; "
                       "braking: the longest stop", unit="s", lo=0.0, lo_open=True, hi=1e5)


# --- pitch-study explore's refinement options -------------------------------------------------
#: pitch-study explore --refine: generations of differential evolution after the sample (0: none).
EXPLORE_REFINE = Param("refine", 0, "generations of differential evolution after the sample "
                       "(0: no refinement)", kind="int", lo=0, hi=10_000)
#: --refine-popsize: designs a generation (scipy needs at least 5; core.explore.MIN_POPSIZE).
EXPLORE_REFINE_POPSIZE = Param("refine_popsize", None, "designs a generation (default 15 per free "
                               "design variable)", kind="int", lo=5, hi=100_000)
