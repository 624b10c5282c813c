"""The OS side of a realtime vehicle run: a CPU of its own, niceness, SCHED_FIFO, a quiet GC.

Called once by the stepping thread before its first step (``vehicle_node``'s ``cpu``, ``nice``
and ``fifo_priority`` parameters). Each setting the OS refuses is said once, in one line naming
what to grant, and the run goes on with what it has: a realtime node never exits for want of
privileges. The pacing itself (deadlines, timing statistics) is in :mod:`nodes.pacing`.
"""

from __future__ import annotations

import gc
import os
import sys
from typing import Any, Iterable, Mapping

from pitch_sim_pkg.nodes.pacing import isolate_calling_thread, other_thread_ids, resolve_cpu

#: The GIL switch interval of a realtime run (s): it bounds how long the stepping thread waits
#: for the executor thread after waking up (Python's default is 5 ms, five steps).
SWITCH_INTERVAL_S = 0.0002


def enter_realtime(cpu: int, nice: int, fifo_priority: int, log: Any) -> int | None:
    """Everything a realtime run sets up in the calling (stepping) thread: its CPU
    (:func:`isolate_stepping_thread`), its and its helper threads' priority
    (:func:`raise_priority`, the helpers: every other thread of the process now; later ones
    inherit it), then the interpreter (:func:`quiet_interpreter`). Returns the CPU it has
    alone, or None."""
    isolated = isolate_stepping_thread(cpu, log)
    raise_priority(nice, fifo_priority, isolated is not None, other_thread_ids(), log)
    quiet_interpreter()
    return isolated


def isolate_stepping_thread(cpu: int, log: Any) -> int | None:
    """With ``cpu`` set (the parameter: a CPU, CPU_AUTO or CPU_NONE): pin the calling thread
    alone on its CPU (``pacing.isolate_calling_thread``) and say so; returns that CPU, or None
    (not pinned: CPU_NONE, or the OS refused, warned once)."""
    try:
        resolved = resolve_cpu(cpu)
        if resolved is None:
            return None
        others = isolate_calling_thread(resolved)
    except (ValueError, OSError) as exc:
        log.warning(f"running unpinned: {exc}")
        return None
    log.info(f"stepping thread alone on CPU {resolved} (busy-waiting between steps); "
             f"other threads on CPUs {sorted(others)}")
    return resolved


def raise_priority(nice: int, fifo_priority: int, isolated: bool, helper_tids: Iterable[int],
                   log: Any) -> None:
    """The best scheduling the OS permits, each refusal said once: the calling (stepping)
    thread's niceness ``nice`` (0: unchanged), then SCHED_FIFO ``fifo_priority`` (0: none) for
    the stepping thread (not on an ``isolated`` CPU) and its ``helper_tids`` (the executor's and
    Fast DDS's threads: just below it; on an isolated CPU, at ``fifo_priority``)."""
    if nice != 0:
        try:  # Linux: the calling (stepping) thread's niceness
            os.setpriority(os.PRIO_PROCESS, 0, nice)
        except OSError as exc:
            log.warning(f"could not raise the scheduling priority: nice {nice} not "
                        f"permitted ({exc.strerror}; grant CAP_SYS_NICE, e.g. Docker "
                        "--cap-add SYS_NICE): normal niceness")
    prio = fifo_priority
    if prio <= 0:
        return
    helpers = list(helper_tids)
    # The helpers hold what the stepping thread needs at its deadline: the GIL (the executor,
    # while a callback runs) and each writer's lock (Fast DDS's event and receive threads, for
    # heartbeats and acknowledgements). Preempted there by an ordinary process on a shared CPU,
    # one keeps the stepping thread waiting (priority inversion): so they run at SCHED_FIFO too.
    # They sleep between short bursts, so they are not throttled.
    helper_prio = prio if isolated else max(1, prio - 1)
    try:
        if not isolated:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
        set_fifo(helpers, helper_prio)
    except OSError as exc:
        log.warning(f"could not raise the scheduling priority: SCHED_FIFO {prio} not "
                    f"permitted ({exc.strerror}; {_grant(prio)}): normal scheduling")
        return
    others = f"its {len(helpers)} other threads (executor, DDS) at {helper_prio}"
    if isolated:
        # A thread that never sleeps would hit the kernel's realtime throttling
        # (sched_rt_runtime_us: 950 ms per s) and stall 50 ms every second.
        log.info("stepping thread at normal scheduling on its own CPU (busy-waiting SCHED_FIFO "
                 f"would be throttled); {others} SCHED_FIFO")
    else:
        log.info(f"stepping thread at SCHED_FIFO {prio}, {others}")


#: SCHED_FIFO priority of the Fast DDS threads of every other pitch_sim process (the readers of
#: the vehicle's topics) in a realtime run: PITCH_SIM_DDS_FIFO sets it (unset or 0: normal
#: scheduling); pitch-graph sets it to READER_DDS_FIFO in realtime mode unless the user set it.
#: Not in lockstep: there the readers' DDS threads at SCHED_FIFO preempt the vehicle, which is
#: the bottleneck, at every sample (5 alternating pairs of lockstep braking runs: median 3.22x
#: real time with, 4.84x without).
READER_DDS_FIFO = 1
READER_DDS_FIFO_ENV = "PITCH_SIM_DDS_FIFO"


def dds_thread_ids(threads: Mapping[int, str]) -> list[int]:
    """The ids of Fast DDS's own threads among ``threads`` (id -> name): it names them ``dds.*``
    (``dds.shm.PORT``, ``dds.udp.PORT``, ``dds.ev.N``, ``dds.asyn.*``, ...)."""
    return sorted(t for t, name in threads.items() if name.startswith("dds."))


def process_threads() -> dict[int, str]:
    """This process's threads: kernel id -> name (Linux)."""
    out = {}
    for t in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{t}/comm", encoding="utf-8") as fh:
                out[int(t)] = fh.read().strip()
        except OSError:
            pass  # a thread that ended meanwhile
    return out


def reader_dds_priority(env: Mapping[str, str] = os.environ) -> int:
    """The value of PITCH_SIM_DDS_FIFO (0-99; unset: 0; ValueError naming it if not)."""
    raw = env.get(READER_DDS_FIFO_ENV, "").strip()
    if not raw:
        return 0
    try:
        value = int(raw)
    except ValueError:
        value = -1
    if not 0 <= value <= 99:
        raise ValueError(f"{READER_DDS_FIFO_ENV}={raw!r}: allowed 0 (normal scheduling) to 99")
    return value


def raise_dds_threads(priority: int, threads: Mapping[int, str] | None = None) -> str:
    """Fast DDS's threads of this process (:func:`dds_thread_ids`) to SCHED_FIFO ``priority``
    (0: left as they are); returns the one line to log ("" when there is nothing to say).

    Why: a Fast DDS shared-memory listener holds its port's lock (in memory shared with the
    writer) while it takes a sample; preempted there by an ordinary thread on a busy CPU, it keeps
    the vehicle's stepping thread, which is pushing the next sample to that port, waiting for
    milliseconds: the vehicle's priority does not reach another process (scheduler trace,
    docs/BENCHMARKS.md). At SCHED_FIFO, even 1, no ordinary thread preempts it. The threads sleep
    between short bursts, so they are not throttled."""
    if priority <= 0:
        return ""
    ids = dds_thread_ids(process_threads() if threads is None else threads)
    try:
        set_fifo(ids, priority)
    except OSError as exc:
        return (f"DDS threads at normal scheduling: SCHED_FIFO {priority} not permitted "
                f"({exc.strerror}; {_grant(priority)}; {READER_DDS_FIFO_ENV}=0 silences this)")
    return f"{len(ids)} DDS threads at SCHED_FIFO {priority}"


def set_fifo(tids: Iterable[int], priority: int) -> None:
    """Threads ``tids`` to SCHED_FIFO ``priority``; one that ended meanwhile is skipped, a
    refusal raises OSError."""
    for tid in tids:
        try:
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
        except ProcessLookupError:
            pass  # a thread that ended meanwhile


def _grant(priority: int) -> str:
    """What to grant for SCHED_FIFO ``priority``, in a refusal's line."""
    return (f"grant CAP_SYS_NICE or an rtprio limit, e.g. `ulimit -r {priority}`, Docker "
            "--cap-add SYS_NICE --ulimit rtprio=99")


def quiet_interpreter() -> None:
    """A cyclic-GC pass can stall a step by milliseconds; the loop allocates (almost) nothing,
    so collect now and freeze, then no GC for the rest of the process; and a shorter GIL switch
    interval (SWITCH_INTERVAL_S)."""
    gc.collect()
    gc.freeze()
    gc.disable()
    sys.setswitchinterval(SWITCH_INTERVAL_S)
