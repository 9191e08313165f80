"""Pieces of the mission edge that need no bus: task records, the operator desk, timings.

- `EdgeTask`: what the edge knows about one task it holds (instance, precedence, schemes,
  the scheme in the dispatcher, failures).
- `OperatorDesk`: the edge's `OperatorFlow` plus one future per open request, so a
  coroutine can `await desk.ask(...)` and get the operator's answer or the safe default.
- `ModuleClock`: times module invocations and counts them (table S4).
"""

from __future__ import annotations

import asyncio
import time
from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from ltlswarm.protocols.operator_flow import (
    KIND_SPECS,
    OperatorFlow,
    Resolution,
    choice_for_decision,
    parse_kind,
)


@dataclass
class EdgeTask:
    """One task of this group's plan."""

    task_id: str
    task_type: str
    proposition: str
    position: tuple[float, float]
    after: tuple[str, ...] = ()
    blocks: int = 0  # open tasks waiting for this one (the cloud's plan): its priority
    tried: tuple[str, ...] = ()  # groups that gave it up before (the cloud's plan)
    state: str = "assigned"
    schemes: list[Any] = field(default_factory=list)  # ranked, validated
    scheme_index: int = -1  # the scheme in the dispatcher (index into schemes)
    scheme_ids: list[str] = field(default_factory=list)  # dispatcher scheme ids used
    unavailable: set[str] = field(default_factory=set)  # resources searched for in vain
    failures: Counter[str] = field(default_factory=Counter)  # subtask id -> failed attempts
    released: bool = False  # precedence satisfied and generation started
    staged: bool = False  # generated while waiting: only its observing prefix may run
    generation_round: int = 0
    # every subtask handed to the dispatcher: id -> (skill, resource, kind)
    steps: dict[str, tuple[str, str | None, str]] = field(default_factory=dict)

    @property
    def priority(self) -> float:
        """Weight of its subtasks in the assignment: 1, plus 1 per task waiting for it."""
        return 1.0 + max(0, self.blocks)

    @property
    def open(self) -> bool:
        """Still the group's to do."""
        return self.state not in ("completed", "failed", "escalated", "cancelled")


class OperatorDesk:
    """Open operator requests and wait for their resolution (see module docstring)."""

    def __init__(self, timeouts: Mapping[str, float] | None, group: str, owner: str) -> None:
        self.flow = OperatorFlow(timeouts)
        self.group, self.owner = group, owner
        self.waiting: dict[str, asyncio.Future[Resolution]] = {}
        self.resolutions: list[Resolution] = []
        self._seq = 0

    def open(self, kind: str, now: float, payload: Mapping[str, Any]) -> tuple[str, float]:
        """Open a request; returns (request id, deadline)."""
        self._seq += 1
        request_id = f"{self.owner}.{parse_kind(kind).value}.{self._seq}"
        request = self.flow.open(request_id, kind, self.group, now, payload)
        self.waiting[request_id] = asyncio.get_running_loop().create_future()
        return request_id, request.deadline

    async def wait(self, request_id: str) -> Resolution:
        """The answer or the default of an open request."""
        return await self.waiting[request_id]

    def answer(
        self, request_id: str, decision: str, choice: str | None, value: Any, now: float
    ) -> str:
        """Apply an operator response; returns a note (accepted or why not)."""
        if request_id not in self.waiting:
            return f"unknown request {request_id}"
        kind = self.flow._entry(request_id).request.kind
        if choice is None or choice not in KIND_SPECS[kind].options:
            choice = choice_for_decision(kind, decision)
        outcome = self.flow.answer(request_id, choice, now, value)
        if outcome.applied_default is not None:
            self._resolve(outcome.applied_default)
        if outcome.accepted and outcome.resolution is not None:
            self._resolve(outcome.resolution)
        return outcome.note

    def tick(self, now: float) -> list[Resolution]:
        """Apply the safe defaults of every passed deadline."""
        defaults = self.flow.tick(now)
        for resolution in defaults:
            self._resolve(resolution)
        return defaults

    def _resolve(self, resolution: Resolution) -> None:
        self.resolutions.append(resolution)
        future = self.waiting.get(resolution.request_id)
        if future is not None and not future.done():
            future.set_result(resolution)


class ModuleClock:
    """Times module invocations; `report(module, seconds, trigger)` is called for each."""

    def __init__(self, report: Callable[[str, float, str], None]) -> None:
        self.report = report
        self.counts: Counter[str] = Counter()
        self.by_trigger: Counter[tuple[str, str]] = Counter()

    def record(self, module: str, seconds: float, trigger: str) -> None:
        """Count one invocation and report it."""
        self.counts[module] += 1
        self.by_trigger[(module, trigger)] += 1
        self.report(module, seconds, trigger)

    def timed(self, module: str, trigger: str) -> _Timed:
        """`with clock.timed("context_analysis", "observation"): ...`"""
        return _Timed(self, module, trigger)


class _Timed:
    def __init__(self, clock: ModuleClock, module: str, trigger: str) -> None:
        self.clock, self.module, self.trigger = clock, module, trigger

    def __enter__(self) -> _Timed:
        self.started = time.perf_counter()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.clock.record(self.module, time.perf_counter() - self.started, self.trigger)
