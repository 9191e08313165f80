"""The shell of a sans-IO core: an actor that feeds its core and carries out the effects.

`CoreActor` turns what arrives — messages (`Received`), liveliness changes, its timers —
into `core.handle(event, now)` calls, in the actor's inbox order, and executes the effects
the core returns (`planners.effects`): puts, reliable sends, timers, log lines, and jobs.
A job runs its work in a worker thread (or awaits it, for async I/O), is timed as its
module (a `ModuleTiming` from the core) and its result goes back with `core.job_done`.

With `concurrent_jobs = False` (the cloud) the shell finishes every job an input started
before it takes the next input, so the core sees one input at a time, as the cloud always
did. With `True` (the edge) jobs run in the background and their results come back through
the inbox like messages; the core orders what must be ordered itself (one dispatcher
update at a time). Effects a subclass knows (the cloud's store writes) go to
`apply_effect`.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable, Iterable
from typing import Any, ClassVar

from ltlswarm.actors.runtime.actor import Actor
from ltlswarm.actors.runtime.envelope import Envelope
from ltlswarm.actors.runtime.timebase import holding_time
from ltlswarm.planners.effects import (
    Core,
    Effect,
    Job,
    Later,
    Liveliness,
    Log,
    Publish,
    Received,
    Send,
)
from ltlswarm.protocols.schema import Message


class CoreActor(Actor):
    """An actor around a `planners.effects.Core` (see the module docstring)."""

    concurrent_jobs: ClassVar[bool] = False
    core: Core

    def __init__(self, actor_id: str, **actor: Any) -> None:
        super().__init__(actor_id, **actor)
        self._queued: set[type] = set()  # coalesced periodic inputs waiting in the inbox

    # ------------------------------------------------------------------ inputs
    async def on_receive(self, envelope: Envelope) -> Message | None:
        if not envelope.is_request:
            await self.deliver(Received(envelope.key, envelope.message))
        return None

    async def deliver(self, event: Any) -> None:
        """Hand one input to the core now and carry out what it says."""
        await self.apply(self.core.handle(event, self.now()))

    def enqueue(self, event: Any, *, coalesce: bool = False) -> None:
        """Queue an input behind what the inbox holds (`coalesce`: at most one of its type
        waiting, for periodic wake-ups)."""
        kind = type(event)
        if self._stopping or (coalesce and kind in self._queued):
            return
        if coalesce:
            self._queued.add(kind)

        async def run() -> None:
            self._queued.discard(kind)
            await self.deliver(event)

        self._inbox.put_nowait(run)

    def periodically(self, period_wall_s: float, make: Callable[[], Any]) -> None:
        """Every `period_wall_s`, queue the input `make()` (coalesced)."""
        self.every(period_wall_s, lambda: self.enqueue(make(), coalesce=True))

    def watch_members(self, key_expr: str) -> None:
        """Liveliness changes on `key_expr` become `Liveliness` inputs."""

        async def changed(key: str, alive: bool) -> None:
            await self.deliver(Liveliness(key, alive))

        self.watch_liveliness(key_expr, changed)

    # ------------------------------------------------------------------ effects
    async def apply(self, effects: Iterable[Effect]) -> None:
        """Carry out `effects` in order (and, with sequential jobs, what their results
        cause, before anything else)."""
        for effect in effects:
            if isinstance(effect, Publish):
                self.publish(effect.key, effect.message)
            elif isinstance(effect, Send):
                self.send(effect.key, effect.message, to=effect.to)
            elif isinstance(effect, Log):
                getattr(self.log, effect.level)(effect.event, **effect.fields)
            elif isinstance(effect, Later):
                self._after(effect.delay_s, effect.event)
            elif isinstance(effect, Job):
                if self.concurrent_jobs:
                    self.spawn(self._background(effect))
                else:
                    await self.apply(await self._run_job(effect))
            else:
                await self.apply_effect(effect)

    async def apply_effect(self, effect: Effect) -> None:
        """An effect only this kind of actor knows (default: refuse it loudly)."""
        raise TypeError(f"{type(self).__name__} cannot carry out {effect!r}")

    async def _run_job(self, job: Job) -> list[Effect]:
        return self._finish(job, *(await self._execute(job)))

    async def _execute(self, job: Job) -> tuple[Any, BaseException | None, float]:
        """Run the job's work: (result, error, wall seconds)."""
        compute = job.compute
        started = time.perf_counter()
        try:
            if compute.awaitable:  # async I/O (an LLM): on a lockstep loop, time passes
                with holding_time():
                    result = await compute.work(*compute.args)
            else:
                result = await asyncio.to_thread(compute.work, *compute.args)
        except Exception as error:  # the process that asked decides what a failure means
            return None, error, time.perf_counter() - started
        return result, None, time.perf_counter() - started

    def _finish(self, job: Job, result: Any, error: BaseException | None,
                seconds: float) -> list[Effect]:
        """Give the result back to the core (with the module's timing)."""
        if job.compute.module:
            self.core.timing(job.compute.module, job.compute.trigger, seconds)
        return self.core.job_done(job.job_id, result, error, self.now())

    async def _background(self, job: Job) -> None:
        """A concurrent job: its result reaches the core in inbox order, like a message."""
        outcome = await self._execute(job)
        if not self._stopping:
            self._inbox.put_nowait(lambda: self.apply(self._finish(job, *outcome)))

    def _after(self, delay_s: float, event: Any) -> None:
        async def later() -> None:
            await asyncio.sleep(self.clock.wall_delay(delay_s))
            self.enqueue(event)

        self.spawn(later())

    # ------------------------------------------------------------------ status
    def status_detail(self) -> dict[str, str]:
        detail = getattr(self.core, "status_detail", None)
        return dict(detail()) if detail is not None else {}

    def alive_view(self) -> tuple[str, ...]:
        view = getattr(self.core, "alive_view", None)
        return tuple(view()) if view is not None else ()
