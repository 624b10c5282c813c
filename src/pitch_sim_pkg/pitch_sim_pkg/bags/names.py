"""Names and paths of bags: the UTC stamp, the directory name that says what produced a bag, the
.mcap file of a bag directory."""

from __future__ import annotations

import datetime as _dt
import os
import re
import time
from pathlib import Path

from pitch_sim_pkg.bags.schema import BagError


def utc_stamp(now: float | None = None) -> str:
    """UTC time for bag names (to the second), e.g. 20261214T013000Z."""
    t = _dt.datetime.fromtimestamp(time.time() if now is None else now, tz=_dt.timezone.utc)
    return t.strftime("%Y%m%dT%H%M%SZ")


def bag_name(scenario: str, config: str, tuning: str, road: str, speed_kmh: float, mode: str,
             stamp: str | None = None) -> str:
    """Bag directory name from what produced it: scenario_config_tuning_road_speed_mode_UTC, e.g.
    braking_I_S1_flat_100kmh_lockstep_20260101T000000Z (characters other than letters, digits
    and ``.+-`` in a part become ``-``)."""
    parts = [scenario, config, tuning, road, f"{speed_kmh:g}kmh", mode, stamp or utc_stamp()]
    return "_".join(re.sub(r"[^A-Za-z0-9.+-]", "-", str(p)) for p in parts)


def mcap_file_of(bag: str | os.PathLike) -> Path:
    """The .mcap file of a bag directory (or the path itself if it is a file)."""
    path = Path(bag)
    if path.is_file():
        return path
    files = sorted(path.glob("*.mcap"))
    if not files:
        raise BagError(f"{path}: not a bag: no .mcap file in the directory")
    if len(files) > 1:
        raise BagError(f"{path}: {len(files)} .mcap files; pitch_sim bags have one")
    return files[0]
