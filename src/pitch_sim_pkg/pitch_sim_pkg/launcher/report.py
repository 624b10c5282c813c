"""pitch-graph's summary: the metrics, timing and CPU rows printed at the end of a run."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

from pitch_sim_pkg.contract.validate import counts_text, inputs_text
from pitch_sim_pkg.output import json_safe, render
from pitch_sim_pkg.launcher.supervise import Child

#: The summaries the nodes write into the run directory (metrics_node / vehicle_node).
METRICS_JSON = "metrics_summary.json"
TIMING_JSON = "vehicle_timing.json"


def cpu_percent(c: Child) -> float | None:
    """CPU time of a finished node in % of one core over its wall time, or None."""
    return c.cpu_s / c.wall_s * 100.0 if c.wall_s and c.wall_s > 0 else None


def summary_rows(metrics: dict[str, Any], timing: dict[str, Any], children: list[Child]) -> list[dict[str, Any]]:
    """(measure, value, unit) rows of a run: metrics summary, vehicle timing, CPU per node."""
    rows: list[dict[str, Any]] = []

    def row(name: str, value: Any, unit: str = "") -> None:
        rows.append({"measure": name, "value": value, "unit": unit})

    b = metrics.get("braking") or {}
    r = metrics.get("ride") or {}
    row("simulated time", metrics.get("sim_time_s"), "s")
    if b.get("demand_time") is not None:
        row("peak pitch (nose-down)", b.get("peak_pitch"), "rad")
        row("peak travel", b.get("peak_travel"), "m")
        row("stop time", b.get("stop_time"), "s")
        row("stop distance", b.get("stop_distance"), "m")
        row("max deceleration", b.get("max_decel"), "m/s^2")
    if r:
        row("rms pitch accel", r.get("rms_pitch_accel"), "rad/s^2")
        row("rms vertical accel (5 pts)", r.get("rms_vertical_accel"), "m/s^2")
        row("DLC front", r.get("dlc_front"))
        row("DLC rear", r.get("dlc_rear"))
        row("rms travel front", r.get("rms_travel_front"), "m")
        row("rms travel rear", r.get("rms_travel_rear"), "m")
        if b.get("demand_time") is None:
            row("peak pitch (nose-down)", r.get("peak_pitch"), "rad")
            row("peak travel front", r.get("peak_travel_front"), "m")
            row("peak travel rear", r.get("peak_travel_rear"), "m")
    row("samples missed by metrics", metrics.get("samples_missed"))
    if "pitch_samples_missed" in metrics:  # pitch_source = topic: samples without their /sprung/pitch
        row("/sprung/pitch samples missed by metrics", metrics["pitch_samples_missed"])
    row("stale road / brake steps", f"{metrics.get('stale_road_steps')} / {metrics.get('stale_brake_steps')}")
    if "rejected" in metrics:  # per reason; none folded into the measures
        row("inputs rejected by metrics", counts_text(metrics["rejected"]))
    if "rejected" in timing:  # per input and reason; the vehicle kept its last good input
        row("inputs rejected by the vehicle", inputs_text(timing["rejected"]))
    if timing:
        row("real-time factor", timing.get("rtf"))
        if "within_deadline_pct" in timing:
            row("steps within 1 ms of deadline", timing.get("within_deadline_pct"), "%")
    for c in children:
        row(f"CPU {c.name}", cpu_percent(c), "% of a core")
    return [{k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in r_.items()}
            for r_ in rows]


def read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def report(scenario: str, mode: str, status: int, run_dir: Path, bag_path: Path | None,
           children: list[Child], summary_json: str | None) -> int:
    """Print the run's summary table (and the bag), write ``summary_json`` if given; the exit
    status (1 if the run went well but the metrics node wrote no summary)."""
    metrics = read_json(run_dir / METRICS_JSON)
    timing = read_json(run_dir / TIMING_JSON)
    result = {"scenario": scenario, "mode": mode, "status": status, "run_dir": str(run_dir),
              "bag": str(bag_path) if bag_path else None, "metrics": metrics, "vehicle_timing": timing,
              "cpu_percent": {c.name: cpu_percent(c) for c in children},
              "cpu_s": {c.name: c.cpu_s for c in children},
              "exit_status": {c.name: c.returncode for c in children}}
    if metrics or timing:
        print(render(summary_rows(metrics, timing, children), "table",
                     title=f"pitch-graph: {scenario} ({mode}) summary"), flush=True)
    if bag_path:
        print(f"pitch-graph: bag {bag_path}", flush=True)
    if summary_json:
        Path(summary_json).write_text(json.dumps(json_safe(result), indent=1), encoding="utf-8")
    if status == 0 and not metrics:
        print("pitch-graph: the metrics node wrote no summary", file=sys.stderr)
        return 1
    return status
