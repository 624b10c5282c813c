"""The entry-point boilerplate every pitch_sim node shares (demo_nodes_py style).

``with rclpy.init()``, build the node, spin; Ctrl-C and an external shutdown end quietly; a bad
parameter at start-up is one line on stderr and exit status 2.
"""

from __future__ import annotations

import sys
from typing import Callable, TypeVar

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from pitch_sim_pkg.core.params import ParameterError

N = TypeVar("N", bound=Node)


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
            rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    if node is not None and on_exit is not None:
        on_exit(node)
