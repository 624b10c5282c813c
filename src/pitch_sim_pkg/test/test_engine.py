"""The Dask engine (pitch_sim_pkg/engine.py): the same explore cases serially, on the embedded
LocalCluster and on a real ``dask scheduler`` with two ``dask worker`` processes on 127.0.0.1
give identical results; a worker killed with SIGKILL mid-run changes nothing; an unreachable
scheduler fails within its timeout."""

import functools
import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from pitch_sim_pkg import engine as eng
from pitch_sim_pkg.core import explore as ex
from pitch_sim_pkg.core.params import vehicle

DASK = os.path.join(os.path.dirname(sys.executable), "dask")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _study() -> tuple[ex.Study, list]:
    """A small robust exploration: 12 designs × 2 load cases × 2 uncertainty draws (freq ride)."""
    v = vehicle("I", "S1")
    space = ex.design_space({"ksf": [150e3, 500e3], "ksr": [400e3, 800e3]}, v)
    st = ex.Study(vehicle=v, loads=ex.load_cases([{"name": "a"}, {"name": "b", "payload_kg": 1500,
                                                                   "payload_x_m": -1.0}], v),
                  baseline=ex.Point(v.ksf, v.ksr),
                  uncertainty=ex.uncertainty({"draws": 2, "seed": 3, "spread": {"ms": 0.05, "h": 0.05}}))
    return st, ex.cases(st, space.points(12, 5, v))


STUDY, CASES = _study()
TASK = functools.partial(ex.evaluate_batch, STUDY)
SIZE = 4  # 13 tasks


@pytest.fixture(scope="module")
def serial_result():
    with eng.engine("none") as e:
        return e.map_batches(TASK, CASES, SIZE)


@pytest.fixture(scope="module")
def dask_cluster():
    """A real scheduler and two single-threaded workers (no nanny: SIGKILL ends the worker)."""
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ)
    procs = [subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)]
    for name in ("w1", "w2"):
        procs.append(subprocess.Popen([DASK, "worker", addr, "--nthreads", "1", "--no-nanny",
                                       "--no-dashboard", "--name", name, "--host", "127.0.0.1"],
                                      env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    try:
        with eng.engine(addr, timeout_s=30.0) as e:
            e.client.wait_for_workers(2, timeout=60)
        yield addr, procs
    finally:
        for p in reversed(procs):
            p.kill()
        for p in procs:
            p.wait(timeout=10)


def test_batches_in_order_and_sizes_independent_of_workers():
    assert eng.batches(list(range(10)), 4) == [[0, 1, 2, 3], [4, 5, 6, 7], [8, 9]]
    # cost 1 ms: at least 0.2 s a task (200 cases), about n/256 for many cases, at most 10 s
    assert eng.batch_size(1000, 1e-3) == 200
    assert eng.batch_size(1_000_000, 1e-3) == 3907
    assert eng.batch_size(10_000_000, 1e-3) == 10_000
    assert eng.batch_size(100, 1e-3) == 100
    assert eng.batch_size(1000, 1e-3, min_cases=256) == 256


def test_resolve_scheduler(monkeypatch):
    monkeypatch.delenv(eng.SCHEDULER_ENV, raising=False)
    assert eng.resolve_scheduler(None) == "local"
    assert eng.resolve_scheduler("None") == "none"
    monkeypatch.setenv(eng.SCHEDULER_ENV, "tcp://10.1.2.3:8786")
    assert eng.resolve_scheduler(None) == "tcp://10.1.2.3:8786"
    assert eng.resolve_scheduler("none") == "none"


def test_serial_equals_direct_evaluation(serial_result):
    assert len(serial_result) == len(CASES)
    assert serial_result == ex.evaluate_batch(STUDY, CASES)


def test_embedded_cluster_identical(serial_result):
    with eng.engine("local", n_workers=2) as e:
        assert e.n_workers == 2
        got = e.map_batches(TASK, CASES, SIZE)
        assert e.info()["batches"] == len(eng.batches(CASES, SIZE)) and e.info()["scheduler"] == "local"
    assert got == serial_result


def test_real_scheduler_two_workers_identical(dask_cluster, serial_result):
    addr, _ = dask_cluster
    with eng.engine(addr) as e:
        assert e.n_workers == 2
        assert e.map_batches(TASK, CASES, SIZE) == serial_result


def test_unreachable_scheduler_fails_within_timeout():
    port = _free_port()  # nothing listens there
    t0 = time.monotonic()
    with pytest.raises(eng.EngineError, match="unreachable within 2 s") as exc:
        with eng.engine(f"tcp://127.0.0.1:{port}", timeout_s=2.0):
            pass
    assert time.monotonic() - t0 < 10.0
    assert "\n" not in str(exc.value)


def test_worker_killed_mid_run_changes_nothing(dask_cluster, serial_result):
    """Last in the module: it leaves the cluster with one worker."""
    addr, procs = dask_cluster
    killed = []

    def progress(done, total):
        if not killed and done < total:
            procs[2].send_signal(signal.SIGKILL)  # worker w2, with tasks still outstanding
            killed.append(done)
    with eng.engine(addr) as e:
        got = e.map_batches(TASK, CASES, 2, progress)  # 2 cases a task: many tasks in flight
        assert procs[2].wait(timeout=10) == -signal.SIGKILL
        assert killed and killed[0] < len(CASES)
        deadline = time.monotonic() + 30
        while e.n_workers != 1 and time.monotonic() < deadline:
            time.sleep(0.1)
        assert e.n_workers == 1
    assert got == serial_result
