"""A second DDS participant for a process that takes both the vehicle's topics and the others.

Why: Fast DDS delivers over shared memory into one port per receiving participant, and every
writer that pushes a sample into a port takes that port's lock. A process with one participant
subscribed to the vehicle's topics and to the road's, the brake's or the metrics node's shares
that port among all their writers, and a realtime vehicle's publication waits, 0.5-1 ms, behind
a listener that is itself waiting on one of those processes (the scheduler trace of held
publications, 2026-12-24, docs/BENCHMARKS.md). With the vehicle's topics taken by one
participant and every other topic by a second one, only the vehicle pushes into the port it
delivers to. pitch-record and pitch-foxglove both split so.

The second participant is a second rclpy context with an executor and a thread of its own; an
exception in that thread is kept for the main thread to raise (:meth:`SideParticipant.check`):
the process stops as it would have with one participant, never runs on with half its topics
silently gone.
"""

from __future__ import annotations

import threading
from typing import Any, Sequence

import rclpy
from rclpy.signals import SignalHandlerOptions

from pitch_sim_pkg.bags import normalize_type
from pitch_sim_pkg.contract.topics import VEHICLE_TYPES
from pitch_sim_pkg.nodes.runner import make_executor

#: The second participant's node is named after the first's with this suffix.
SIDE_SUFFIX = "_inputs"

_NAME_RULES = ("__node", "__name")


def on_vehicle_side(msgtype: str) -> bool:
    """Whether a topic of ``msgtype`` is taken by the vehicle's participant (the process's
    first), else by the :class:`SideParticipant`: see the module docstring."""
    return normalize_type(msgtype) in VEHICLE_TYPES


def without_node_name_remaps(args: Sequence[str]) -> list[str]:
    """``args`` without the node-name remaps (``-r [node:]__node:=NAME``, ``--remap``,
    ``__name:=``): the second participant's node is named from the first's (SIDE_SUFFIX), and a
    remap kept there would give both nodes the one name."""
    out, skip = [], False
    items = list(args)
    for k, arg in enumerate(items):
        if skip:
            skip = False
            continue
        if arg in ("-r", "--remap") and k + 1 < len(items):
            # "[node:]from:=to": the name rule's "from" is __node or __name, after any "node:"
            target = items[k + 1].partition(":=")[0].rpartition(":")[2]
            if target in _NAME_RULES:
                skip = True
                continue
        out.append(arg)
    return out


def spin_while(executor: Any, spinning: threading.Event, failed: list[BaseException]) -> None:
    """The second participant's thread: spin until ``spinning`` is cleared. An exception ends
    it into ``failed``, for the main thread to raise (module docstring)."""
    try:
        while spinning.is_set():
            executor.spin_once(timeout_sec=0.1)
    except BaseException as exc:  # noqa: BLE001 - handed to the main thread
        failed.append(exc)


class SideParticipant:
    """A second rclpy context (its own DDS participant) and its executor, spun by a thread of
    its own once :meth:`start` is given its node. ``args``: the process's command line (its ROS
    arguments apply here too, but the node-name remaps: :func:`without_node_name_remaps`)."""

    def __init__(self, args: Sequence[str] | None, thread_name: str) -> None:
        self.context = rclpy.Context()
        rclpy.init(args=without_node_name_remaps(args or []), context=self.context,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.executor = make_executor(self.context)
        self.thread_name = thread_name
        self.spinning = threading.Event()
        self.failed: list[BaseException] = []
        self.thread: threading.Thread | None = None

    @staticmethod
    def node_name(first: str) -> str:
        """The second participant's node name, from the first node's (``recorder`` ->
        ``recorder_inputs``)."""
        return first + SIDE_SUFFIX

    def start(self, node: Any) -> None:
        """Spin ``node`` (made with ``context=self.context``) in the thread."""
        self.executor.add_node(node)
        self.spinning.set()
        self.thread = threading.Thread(target=spin_while, name=self.thread_name, daemon=True,
                                       args=(self.executor, self.spinning, self.failed))
        self.thread.start()

    def check(self) -> None:
        """Raise the thread's exception, if it ended on one."""
        if self.failed:
            raise self.failed[0]

    def stop(self, timeout_s: float = 5.0) -> None:
        """End the thread (idempotent); the executor is then the caller's to spin, e.g. to drain."""
        self.spinning.clear()
        if self.thread is not None:
            self.thread.join(timeout=timeout_s)

    def shutdown(self) -> None:
        """Stop the thread and shut the context down (its nodes destroyed first, by their owner)."""
        self.stop()
        self.context.try_shutdown()
