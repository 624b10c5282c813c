"""Run many independent cases on Dask: batches of cases as tasks, results in case order.

No physics and no ROS here: the engine maps a picklable callable over batches of cases (a
module-level function of the core, possibly wrapped in ``functools.partial``) and flattens the
batches' results back into case order. Where the batches run is chosen by :func:`engine`:

- ``"none"``: in this process, one batch after the other (debugging, profiling, tests);
- ``"local"`` (the default when neither ``--scheduler`` nor ``DASK_SCHEDULER_ADDRESS`` names
  one): an embedded ``distributed.LocalCluster`` with one single-threaded worker process per core,
  created on entry and closed on exit;
- an address (``tcp://host:8786``): an existing ``dask scheduler`` and its workers, reached within
  ``timeout_s`` or an :class:`EngineError`.

Results never depend on where or how many workers ran them: the batches are cut from the case
list by :func:`batch_size` alone (never from the number of workers), every case carries its own
seed, and a batch whose worker dies is rerun by the scheduler on another worker (a pure
function of its cases gives the same result). Ctrl-C cancels the outstanding futures and the
context manager closes the embedded cluster, so nothing is left running.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator, Sequence

import dask
from distributed import Client, LocalCluster, as_completed

#: Environment variable naming a scheduler when ``--scheduler`` is not given (Dask's own name).
SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"
SERIAL = "none"
LOCAL = "local"
#: A task should run at least this long so that scheduling (~1–5 ms a task, docs/SCALE.md)
#: stays under 5 % of it, and at most this long so that a lost worker costs little.
MIN_TASK_S = 0.2
MAX_TASK_S = 10.0
#: Tasks a run is cut into when the cases are many (load balance on up to ~100 workers).
TARGET_TASKS = 256
#: Environment of the embedded cluster's worker processes: distributed's default
#: (``distributed.nanny.pre-spawn-environ``) without MALLOC_TRIM_THRESHOLD_, whose explicit value
#: turns off glibc's dynamic mmap threshold, so every numpy temporary over 128 KiB is a fresh
#: mmap and its page faults: the frequency- and time-domain cases ran 2× slower (measured,
#: docs/SCALE.md). Single-threaded BLAS stays: one worker per core.
WORKER_ENVIRON = {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1}


class EngineError(Exception):
    """A scheduler that cannot be used (unreachable, bad address): one line for the user."""


def resolve_scheduler(scheduler: str | None) -> str:
    """``--scheduler`` value → ``"none"``, ``"local"`` or an address: an explicit value wins,
    else ``$DASK_SCHEDULER_ADDRESS``, else ``"local"``."""
    value = scheduler if scheduler else os.environ.get(SCHEDULER_ENV, "")
    value = value.strip()
    if not value:
        return LOCAL
    return value.lower() if value.lower() in (SERIAL, LOCAL) else value


def batch_size(n_cases: int, case_cost_s: float, min_task_s: float = MIN_TASK_S,
               max_task_s: float = MAX_TASK_S, target_tasks: int = TARGET_TASKS,
               min_cases: int = 1) -> int:
    """Cases per task: about ``n_cases / target_tasks``, but each task between ``min_task_s`` and
    ``max_task_s`` long at ``case_cost_s`` seconds a case, and at least ``min_cases`` (a
    vectorized evaluation that needs many cases per call to be efficient). Depends on the cases
    only, never on the workers, so a run's batches (and results) are the same everywhere."""
    if n_cases <= 0:
        return 1
    cost = max(float(case_cost_s), 1e-9)
    lo = max(1, int(min_cases), math.ceil(min_task_s / cost))
    hi = max(lo, math.floor(max_task_s / cost))
    return int(min(max(math.ceil(n_cases / target_tasks), lo), hi, n_cases))


def batches(cases: Sequence, size: int) -> list[Sequence]:
    """``cases`` cut into consecutive slices of ``size`` (the last one shorter)."""
    size = max(1, int(size))
    return [cases[i:i + size] for i in range(0, len(cases), size)]


@dataclass
class Engine:
    """Where batches run: ``client`` is None for the serial engine. Use :func:`engine`."""

    scheduler: str
    client: Client | None = None
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def n_workers(self) -> int:
        """Workers now connected (1 for the serial engine)."""
        if self.client is None:
            return 1
        return len(self.client.scheduler_info(n_workers=-1).get("workers", {}))

    def info(self) -> dict[str, Any]:
        """The engine as plain data (the ``engine`` object of a JSON result): over every
        :meth:`map_batches` so far, the ``maps``, ``cases``, ``batches`` and ``wall_s`` in all
        and the largest ``batch_size``."""
        stats = dict(self.stats)
        if "wall_s" in stats:
            stats["wall_s"] = round(stats["wall_s"], 3)
        return {"scheduler": self.scheduler, "workers": self.n_workers, **stats}

    def map_batches(self, fn: Callable[[Sequence], list], cases: Sequence, size: int,
                    progress: Callable[[int, int], None] | None = None) -> list:
        """``fn(batch)`` for every batch of ``size`` consecutive cases; the flattened results in
        case order (``fn`` returns one result per case). ``progress(done_cases, total)`` is called
        as batches finish."""
        parts = batches(cases, size)
        total = len(cases)
        t0 = time.perf_counter()
        if self.client is None:
            out: list = []
            for part in parts:
                out.extend(fn(part))
                if progress is not None:
                    progress(len(out), total)
        else:
            out = self._run_distributed(fn, parts, total, progress)
        s = self.stats  # summed over the maps (an explore refinement maps once a generation)
        s.update(maps=s.get("maps", 0) + 1, cases=s.get("cases", 0) + total,
                 batches=s.get("batches", 0) + len(parts),
                 batch_size=max(s.get("batch_size", 0), int(size)),
                 wall_s=s.get("wall_s", 0.0) + time.perf_counter() - t0)
        return out

    def _run_distributed(self, fn, parts, total, progress) -> list:
        futures = [self.client.submit(fn, part, pure=False) for part in parts]
        index = {f.key: i for i, f in enumerate(futures)}
        results: list = [None] * len(parts)
        done = 0
        try:
            with self.client.as_current():  # as_completed finds its client as the current one
                finished = as_completed(futures)
            for fut in finished:
                results[index[fut.key]] = fut.result()
                done += len(parts[index[fut.key]])
                if progress is not None:
                    progress(done, total)
        except BaseException:  # Ctrl-C or a failed task: nothing of this run keeps running
            self.client.cancel(futures)
            raise
        out: list = []
        for r in results:
            out.extend(r)
        return out


@contextlib.contextmanager
def engine(scheduler: str | None = None, n_workers: int | None = None,
           timeout_s: float = 10.0) -> Iterator[Engine]:
    """The engine named by ``scheduler`` (:func:`resolve_scheduler`), closed on exit.

    ``n_workers``: size of the embedded cluster (default: one per core). ``timeout_s``: how long
    to try a scheduler address before :class:`EngineError`.
    """
    name = resolve_scheduler(scheduler)
    if name == SERIAL:
        yield Engine(SERIAL)
        return
    if name == LOCAL:
        n = n_workers or os.cpu_count() or 1
        if n < 1:
            raise EngineError(f"workers = {n} is out of range: must be >= 1")
        with dask.config.set({"distributed.nanny.pre-spawn-environ": WORKER_ENVIRON}):
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   dashboard_address=":0", silence_logs=logging.ERROR)
            try:
                with Client(cluster, set_as_default=False) as client:
                    yield Engine(LOCAL, client)
            finally:
                cluster.close()
        return
    try:
        client = Client(name, timeout=f"{float(timeout_s)}s", set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise EngineError(f"scheduler {name!r} is unreachable within {timeout_s:g} s ({msg})") from None
    try:
        yield Engine(name, client)
    finally:
        client.close()
