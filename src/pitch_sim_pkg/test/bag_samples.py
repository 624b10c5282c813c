"""Bags for the bag tests, written with bags.BagWriter: /sprung/pitch and /vehicle/state_batch
samples with known steps, stamps and values (helpers, not tests)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from pitch_sim_pkg import bags

SP = "pitch_msgs_pkg/msg/SprungPitch"
VS = "pitch_msgs_pkg/msg/VehicleState"
VSB = "pitch_msgs_pkg/msg/VehicleStateBatch"


def _types():
    ts = bags.typestore()
    return ts, ts.types["std_msgs/msg/Header"], ts.types["builtin_interfaces/msg/Time"]


def pitch_msg(k: int):
    ts, H, T = _types()
    return ts.types[SP](header=H(stamp=T(sec=k // 1000, nanosec=(k % 1000) * 1_000_000),
                                 frame_id="sprung_cg"),
                        step=k, pitch=1e-4 * k, pitch_rate=-2.0 * k, pitch_accel=0.5)


def state_msg(k: int):
    ts, H, T = _types()
    cls = ts.types[VS]
    kwargs = {}
    for f in dataclasses.fields(cls):
        if f.name.startswith("__") or f.name == "header":
            continue
        kwargs[f.name] = 0.0
    kwargs.update(step=k, stale_inputs=0, stale_road_steps=0, stale_brake_steps=0,
                  pitch=0.01 * k, speed=27.0 - 0.001 * k)
    return cls(header=H(stamp=T(sec=k // 1000, nanosec=(k % 1000) * 1_000_000),
                        frame_id="sprung_cg"), **kwargs)


def batch_msg(ks):
    ts, H, T = _types()
    samples = [state_msg(k) for k in ks]
    return ts.types[VSB](header=samples[-1].header, samples=samples)


def write_bag(path: Path, n: int = 3000, batch: int = 10, params=None, **kw) -> Path:
    with bags.BagWriter(path, params=params or {"scenario": "unit", "config": "I"}, **kw) as w:
        w.add_topic("/sprung/pitch", SP)
        w.add_topic("/vehicle/state_batch", VSB)
        for k in range(n):
            w.write("/sprung/pitch", bags.serialize(pitch_msg(k), SP), 10**9 + k * 10**6)
            if (k + 1) % batch == 0:
                w.write("/vehicle/state_batch",
                        bags.serialize(batch_msg(range(k + 1 - batch, k + 1)), VSB),
                        10**9 + k * 10**6)
    return path
