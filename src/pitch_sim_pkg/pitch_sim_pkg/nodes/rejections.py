"""The nodes' side of rejected input messages: counted per input and reason, warned, reported.

The checks and the reasons are the contract's (``contract.validate``: ``InputRejected``,
``Rejections``); a node only drops the message, keeps its last good input and says so here:
a WARN line per reason at most once a second, and one line with every count at exit.
"""

from __future__ import annotations

from typing import Any, Iterable

from pitch_sim_pkg.contract.validate import Rejections, counts_text, inputs_text, rejection_reason


class InputRejections:
    """One :class:`Rejections` per input of a node (e.g. "road", "brake", "progress")."""

    def __init__(self, logger: Any, inputs: Iterable[str]) -> None:
        self.log = logger
        self.by_input = {name: Rejections() for name in inputs}

    def reject(self, source: str, exc_or_reason: BaseException | str, text: str) -> None:
        """Count one rejected ``source`` message under its reason (an InputRejected's, or the
        reason given) and warn, rate-limited per reason."""
        reason = exc_or_reason if isinstance(exc_or_reason, str) else rejection_reason(exc_or_reason)
        r = self.by_input[source]
        if r.add(reason):
            self.log.warning(f"{text} (rejected {source} inputs so far: {counts_text(r.counts)}; "
                             "keeping the last good input)")

    def counts(self) -> dict[str, dict[str, int]]:
        """Rejected messages so far, per input and reason."""
        return {name: dict(r.counts) for name, r in self.by_input.items()}

    def exit_line(self, node_name: str) -> str:
        """The line a node prints at exit: 'brake_node: rejected inputs: state: none'."""
        return f"{node_name}: rejected inputs: {inputs_text(self.counts())}"
