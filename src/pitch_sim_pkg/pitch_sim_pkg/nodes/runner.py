"""The entry-point boilerplate every pitch_sim node shares (demo_nodes_py style).

``with rclpy.init()``, build the node, spin; Ctrl-C and an external shutdown end quietly; a bad
parameter at start-up is one line on stderr and exit status 2.
"""

from __future__ import annotations

import inspect
import os
import sys
from typing import Any, Callable, TypeVar

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from pitch_sim_pkg.core.params import ParameterError

N = TypeVar("N", bound=Node)


#: ``PITCH_SIM_EXECUTOR=single`` falls back to rclpy's SingleThreadedExecutor (e.g. to rule out
#: the experimental executor when debugging); anything else, or unset, is the EventsExecutor.
EXECUTOR_ENV = "PITCH_SIM_EXECUTOR"


def make_executor(context: Any = None) -> Any:
    """The executor of every pitch_sim node: rclpy's EventsExecutor (C++, no wait set).

    Measured here (TOOLCHAIN.md: ~100 us of CPU per received message with the wait-set
    executors): a raw subscription at 3.1 k msg/s costs 27 us/msg with the EventsExecutor and
    143-150 us/msg with SingleThreadedExecutor.spin()/spin_once(); deserialized messages 59 vs
    166 us/msg. That CPU is what decides lockstep throughput and realtime jitter on 2 cores.
    """
    if os.environ.get(EXECUTOR_ENV, "") == "single":
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)
    from rclpy.experimental import EventsExecutor

    return EventsExecutor(context=context)


class WithMessageInfo:
    """A subscription callback ``fn(msg, info)`` that works with every executor.

    rclpy's wait-set executors call a two-argument callback as ``fn(msg, info)``; its
    EventsExecutor (rclpy 9.1.2, Kilted) calls it with one ``(msg, info)`` tuple. rclpy picks the
    calling convention from the callback's signature, so this object declares two positional
    parameters and accepts both forms.
    """

    __signature__ = inspect.Signature(
        [inspect.Parameter(n, inspect.Parameter.POSITIONAL_ONLY) for n in ("msg", "info")])

    def __init__(self, fn: Callable[[Any, Any], None]) -> None:
        self.fn = fn

    def __call__(self, *args: Any) -> None:
        if len(args) == 1:
            args = args[0]
        self.fn(*args)


def make_node(name: str, factory: Callable[[], N]) -> N:
    """Construct a node; a ParameterError becomes ``name: reason`` on stderr and exit 2."""
    try:
        return factory()
    except ParameterError as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        sys.exit(2)


def spin_node(name: str, factory: Callable[[], N], args: list[str] | None = None,
              on_exit: Callable[[N], None] | None = None) -> None:
    """Run a node until Ctrl-C or shutdown; then ``on_exit(node)`` (e.g. a final summary)."""
    node = None
    try:
        with rclpy.init(args=args):
            node = make_node(name, factory)
            executor = make_executor()
            executor.add_node(node)
            # spin_once in a loop, not spin(): the EventsExecutor's spin() does not return when
            # Ctrl-C shuts the context down (it has no guard condition to be woken by).
            ok = node.context.ok
            while ok():
                executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    if node is not None and on_exit is not None:
        on_exit(node)
