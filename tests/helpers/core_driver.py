"""Test help: drive a sans-IO core (`planners.effects.Core`) by hand (not a test module).

`CoreDriver(core)` plays the shell without any I/O: `feed(event)` hands one input to
`core.handle(event, now)` and runs every `Job` it asks for inline — `compute.work(*args)`,
its result (or exception) back through `core.job_done` — until no job is left, in the
order a sequential shell keeps (a job's effects come before the effects queued after it).
`Later` timers are kept on a simulated clock: `advance(seconds)` moves `now` and fires
those that fall due, in time order. Every other effect is returned and kept in `effects`
for the test to look at; `sent(kind)` picks out the messages of one type put or sent.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Callable
from typing import Any

from ltlswarm.planners.effects import Core, Effect, Job, Later, Publish, Send


class CoreDriver:
    """A core with a hand-cranked clock (see the module docstring)."""

    def __init__(self, core: Any, now: float = 0.0) -> None:
        self.core: Core = core
        self.now = now
        self.effects: list[Effect] = []  # every effect but jobs, in order
        self._timers: list[tuple[float, int, Any]] = []  # (due, seq, event)
        self._seq = itertools.count()

    def feed(self, event: Any) -> list[Effect]:
        """One input at `now`, its jobs run inline; the effects it caused (jobs excluded)."""
        return self._carry_out(self.core.handle(event, self.now))

    def advance(self, seconds: float, then: Any = None) -> list[Effect]:
        """Move the clock by `seconds`, firing the timers due on the way (each at its own
        time); then feed `then` if given. The effects of all that."""
        until = self.now + seconds
        out: list[Effect] = []
        while self._timers and self._timers[0][0] <= until:
            due, _, event = heapq.heappop(self._timers)
            self.now = max(self.now, due)
            out += self.feed(event)
        self.now = until
        if then is not None:
            out += self.feed(then)
        return out

    @property
    def timers(self) -> list[tuple[float, Any]]:
        """Pending timers as (due, event), earliest first."""
        return [(due, event) for due, _, event in sorted(self._timers)]

    def sent(self, kind: type, effects: list[Effect] | None = None,
             where: Callable[[Any], bool] = lambda m: True) -> list[Any]:
        """Messages of type `kind` among `effects` (default: all so far), put or sent."""
        return [e.message for e in (self.effects if effects is None else effects)
                if isinstance(e, Publish | Send) and isinstance(e.message, kind)
                and where(e.message)]

    def of(self, kind: type, effects: list[Effect] | None = None) -> list[Any]:
        """Effects of one type among `effects` (default: all so far)."""
        return [e for e in (self.effects if effects is None else effects) if isinstance(e, kind)]

    def _carry_out(self, effects: list[Effect]) -> list[Effect]:
        queue, out = list(effects), []
        while queue:
            effect = queue.pop(0)
            if isinstance(effect, Job):
                queue[:0] = self._run(effect)
                continue
            if isinstance(effect, Later):
                heapq.heappush(self._timers,
                               (self.now + effect.delay_s, next(self._seq), effect.event))
            out.append(effect)
        self.effects += out
        return out

    def _run(self, job: Job) -> list[Effect]:
        compute = job.compute
        assert not compute.awaitable, "an awaitable job needs an event loop"
        try:
            result, error = compute.work(*compute.args), None
        except Exception as exc:  # the process that asked decides what a failure means
            result, error = None, exc
        return self.core.job_done(job.job_id, result, error, self.now)
