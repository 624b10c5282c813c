"""The entry-point boilerplate every pitch_sim node shares (demo_nodes_py style).

Build the node, spin; Ctrl-C (SIGINT) and SIGTERM end quietly with exit status 0; a bad
parameter at start-up is one line on stderr and exit status 2; ``--help`` (or ``-h``) before
``--ros-args`` prints the node's parameters and exits 0 without starting anything.

A clean stop, in this order: the signal only sets a flag (:class:`StopRequest`; rclpy's own
handler would shut the context down under a node still publishing and logging), the node's work
stops, its last words are logged while the context is up, the node is destroyed, and only then
is the context shut down.
"""

from __future__ import annotations

import faulthandler
import inspect
import os
import signal
import sys
import threading
from pathlib import Path
from typing import Any, Callable, TypeVar

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from pitch_sim_pkg.contract import parameters as cp
from pitch_sim_pkg.contract.schema import spec_table
from pitch_sim_pkg.core.params import ParameterError
from pitch_sim_pkg.nodes import realtime
from pitch_sim_pkg.nodes.ros_params import remember_startup_argv
from pitch_sim_pkg.output import render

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
        return SingleThreadedExecutor(context=context)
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


#: Seconds a process has, from its first stop request, to end cleanly; then it dumps every
#: thread's stack to stderr and exits with status 1. A stop is bounded even if something hangs
#: in C (where Python's own signal handler cannot run), and the hang says where it was.
STOP_GRACE_S = 12.0


class StopRequest:
    """SIGINT and SIGTERM as a request to stop: a flag and callbacks, nothing shut down.

    Python runs the handler in the main thread between two bytecodes, so a callback must only
    set flags or events (e.g. ``SimLoop.stop``). The main thread may be blocked in C at that
    moment, so the signal also reaches a watchdog thread through ``signal.set_wakeup_fd``: it
    arms ``faulthandler.dump_traceback_later(STOP_GRACE_S, exit=True)``."""

    def __init__(self, grace_s: float | None = STOP_GRACE_S) -> None:  # None: no watchdog
        self.requested = False
        self.grace_s = grace_s
        self._callbacks: list[Callable[[], None]] = []

    def install(self) -> "StopRequest":
        """Take over SIGINT and SIGTERM (before ``rclpy.init``, so a start-up Ctrl-C is caught)."""
        signal.signal(signal.SIGINT, self._on_signal)
        signal.signal(signal.SIGTERM, self._on_signal)
        if self.grace_s is None:
            return self
        read_fd, write_fd = os.pipe()
        os.set_blocking(write_fd, False)
        signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)
        threading.Thread(target=self._watchdog, args=(read_fd,), name="stop-watchdog",
                         daemon=True).start()
        return self

    def _watchdog(self, read_fd: int) -> None:
        os.read(read_fd, 1)  # the first SIGINT/SIGTERM, even while the main thread is in C
        faulthandler.dump_traceback_later(self.grace_s, exit=True, file=sys.stderr)

    def _on_signal(self, signum: int, frame: Any) -> None:  # noqa: ARG002 - signal API
        self.requested = True
        for cb in self._callbacks:
            cb()

    def on_stop(self, cb: Callable[[], None]) -> None:
        """Call ``cb`` on the request (at once if it came already)."""
        self._callbacks.append(cb)
        if self.requested:
            cb()


#: node name -> its parameter specs (for --help)
NODE_SPECS: dict[str, Callable[[], list]] = {
    cp.VEHICLE_NODE: cp.vehicle_node_specs, cp.ROAD_NODE: cp.road_node_specs,
    cp.BRAKE_NODE: cp.brake_node_specs, cp.METRICS_NODE: cp.metrics_node_specs,
    cp.FOXGLOVE_NODE: cp.foxglove_node_specs,
}


def node_help(name: str) -> str:
    """The ``--help`` text of node ``name``: usage and a table of its parameters."""
    rows = [{k: r[k] for k in ("name", "type", "default", "unit", "allowed", "description")}
            for r in spec_table(NODE_SPECS[name]())]
    return (f"usage: {name} [--ros-args -p NAME:=VALUE ... | --params-file FILE]\n\n"
            f"The pitch_sim ROS 2 node {name}. Parameters (docs/NODES.md):\n" + render(rows, "table"))


def exit_on_help(args: list[str] | None, name: str | None = None) -> None:
    """Print the node's help and exit 0 when ``--help``/``-h`` comes before ``--ros-args``
    (``args``: the command line, sys.argv when None; ``name``: from argv[0] when None)."""
    argv = sys.argv if args is None else args
    own = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    if "--help" not in own and "-h" not in own:
        return
    if name is None:
        name = os.path.basename(argv[0]).removesuffix(".py").replace("-", "_")
    if name not in NODE_SPECS:
        print(f"usage: {name} [--ros-args ...] (a pitch_sim node; see docs/NODES.md)")
    else:
        print(node_help(name))
    sys.exit(0)


#: The Fast DDS profile of every pitch_sim process: a 50 ms writer heartbeat (why: in the file).
FASTDDS_PROFILES = Path(__file__).with_name("fastdds_profiles.xml")
#: Either names the user's own Fast DDS profile file, which then wins.
FASTDDS_PROFILE_VARS = ("FASTDDS_DEFAULT_PROFILES_FILE", "FASTRTPS_DEFAULT_PROFILES_FILE")


def use_project_dds_profile() -> None:
    """Point Fast DDS at FASTDDS_PROFILES unless the user set a profile file; before rclpy.init
    (Fast DDS reads the variable when the process's first participant is created)."""
    if not any(os.environ.get(v) for v in FASTDDS_PROFILE_VARS):
        os.environ[FASTDDS_PROFILE_VARS[0]] = str(FASTDDS_PROFILES)


def init_quietly(args: list[str] | None = None, name: str | None = None) -> StopRequest:
    """``rclpy.init`` without rclpy's signal handlers, ours installed instead (``--help``: see
    :func:`exit_on_help`), with the project's DDS profile (:func:`use_project_dds_profile`)."""
    exit_on_help(args, name)
    stop = StopRequest().install()
    use_project_dds_profile()
    remember_startup_argv(sys.argv if args is None else args)  # NodeParameters checks its names
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    return stop


def raise_reader_dds_threads() -> str:
    """This process's Fast DDS threads to SCHED_FIFO (``realtime.raise_dds_threads``, at
    ``realtime.reader_dds_priority()``), once its node exists; returns the line to log ("": none).
    Every pitch_sim process but the vehicle (which raises its own threads) calls it."""
    try:
        return realtime.raise_dds_threads(realtime.reader_dds_priority())
    except ValueError as exc:  # a bad PITCH_SIM_DDS_FIFO: said, and nothing changed
        return f"{exc}: ignored; DDS threads at normal scheduling"


def make_node(name: str, factory: Callable[[], N]) -> N:
    """Construct a node; a ParameterError becomes ``name: reason`` on stderr and exit 2."""
    try:
        return factory()
    except ParameterError as exc:
        text = str(exc)
        print(text if text.startswith(f"{name} ") else f"{name}: {text}", file=sys.stderr)
        sys.exit(2)


def spin_node(name: str, factory: Callable[[], N], args: list[str] | None = None,
              on_exit: Callable[[N], None] | None = None) -> None:
    """Run a node until Ctrl-C, SIGTERM or shutdown; then ``on_exit(node)`` (e.g. a final
    summary, logged while the context is still up), the node destroyed, the context shut down."""
    stop = init_quietly(args, name)
    try:
        node = make_node(name, factory)
        said = raise_reader_dds_threads()
        if said:
            node.get_logger().info(said)
        executor = make_executor()
        executor.add_node(node)
        # spin_once in a loop, not spin(): the flag is looked at every 0.1 s at the latest
        ok = node.context.ok
        try:
            while ok() and not stop.requested:
                executor.spin_once(timeout_sec=0.1)
        except ExternalShutdownException:
            pass
        if on_exit is not None:
            on_exit(node)
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
