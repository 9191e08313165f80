"""The edge's operator desk: its requests' `OperatorFlow`, without futures or clocks.

`open(kind, now, payload)` opens a request (id `<edge>.<kind>.<n>`) and returns it with
its deadline and options; `answer(...)` applies an operator response and `tick(now)` the
safe defaults of passed deadlines, both returning the `Resolution`s that settle requests.
The edge core wakes the process that asked (`Await(("answer", request_id))`) with each.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ltlswarm.protocols.operator_flow import (
    KIND_SPECS,
    OperatorFlow,
    OperatorRequest,
    Resolution,
    choice_for_decision,
    parse_kind,
)


class OperatorDesk:
    """Open operator requests of one edge (see the module docstring)."""

    def __init__(self, timeouts: Mapping[str, float] | None, group: str, owner: str) -> None:
        self.flow = OperatorFlow(timeouts)
        self.group, self.owner = group, owner
        self.resolutions: list[Resolution] = []
        self._open: set[str] = set()
        self._seq = 0

    def open(self, kind: str, now: float, payload: Mapping[str, Any]) -> OperatorRequest:
        """Open a request; returns it (id, deadline, options)."""
        self._seq += 1
        request_id = f"{self.owner}.{parse_kind(kind).value}.{self._seq}"
        request = self.flow.open(request_id, kind, self.group, now, payload)
        self._open.add(request_id)
        return request

    def answer(self, request_id: str, decision: str, choice: str | None, value: Any,
               now: float) -> tuple[str, list[Resolution]]:
        """Apply an operator response: (a note, the resolutions it settles)."""
        if request_id not in self._open:
            return f"unknown request {request_id}", []
        kind = self.flow.request(request_id).kind
        if choice is None or choice not in KIND_SPECS[kind].options:
            choice = choice_for_decision(kind, decision)
        outcome = self.flow.answer(request_id, choice, now, value)
        settled = [r for r in (outcome.applied_default,
                               outcome.resolution if outcome.accepted else None) if r]
        return outcome.note, self._settle(settled)

    def tick(self, now: float) -> list[Resolution]:
        """The safe defaults of every passed deadline."""
        return self._settle(self.flow.tick(now))

    def _settle(self, resolutions: list[Resolution]) -> list[Resolution]:
        """The first resolution of each still open request settles it."""
        fresh = []
        for resolution in resolutions:
            if resolution.request_id in self._open:
                self._open.discard(resolution.request_id)
                self.resolutions.append(resolution)
                fresh.append(resolution)
        return fresh
