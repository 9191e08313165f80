"""Supervision: run actors, restart a crashed one within a bounded budget, report failures.

`Supervisor(bus, keys)` runs each actor from a factory (a fresh instance per start, so a
restart never inherits corrupt state). When an actor crashes, the supervisor publishes
`ActorFailure` on `events/actor_failure`, and restarts it after `policy.backoff` seconds
unless it already restarted `policy.max_restarts` times within the last `policy.window`
seconds; then it gives up (reported with `gave_up=True`) and leaves the actor down.
`stop(actor_id)` and `stop_all()` stop actors cleanly; nothing is restarted after a stop.
"""

from __future__ import annotations

import asyncio
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import structlog

from ltlswarm.actors.runtime.actor import Actor
from ltlswarm.actors.runtime.bus_types import Bus
from ltlswarm.actors.runtime.timebase import monotonic
from ltlswarm.protocols.codec import encode
from ltlswarm.protocols.keys import KeySpace
from ltlswarm.protocols.telemetry import ActorFailure

log = structlog.get_logger("ltlswarm.supervisor")
ActorFactory = Callable[[], Actor]


@dataclass(frozen=True)
class RestartPolicy:
    """At most `max_restarts` restarts within `window` wall seconds, `backoff` s apart."""

    max_restarts: int = 3  # restarts allowed inside one window
    window: float = 30.0  # wall seconds
    backoff: float = 0.2  # wall seconds before each restart


class Supervisor:
    """Runs and restarts actors on one bus."""

    def __init__(self, bus: Bus, keys: KeySpace, policy: RestartPolicy | None = None) -> None:
        self.bus = bus
        self.keys = keys
        self.policy = policy or RestartPolicy()
        self.actors: dict[str, Actor] = {}  # id -> the instance currently running
        self.failures: list[ActorFailure] = []  # every failure reported, in order
        self._tasks: dict[str, asyncio.Task[None]] = {}
        self._stopping: set[str] = set()

    def start(self, actor_id: str, factory: ActorFactory) -> asyncio.Task[None]:
        """Start supervising `actor_id`, built by `factory()`."""
        if actor_id in self._tasks and not self._tasks[actor_id].done():
            raise ValueError(f"actor {actor_id} is already running")
        self._stopping.discard(actor_id)
        task = asyncio.get_running_loop().create_task(
            self._supervise(actor_id, factory), name=f"actor:{actor_id}"
        )
        self._tasks[actor_id] = task
        return task

    def running(self, actor_id: str) -> bool:
        """True while the actor is supervised (running or about to restart)."""
        task = self._tasks.get(actor_id)
        return task is not None and not task.done()

    async def stop(self, actor_id: str, timeout: float = 5.0) -> None:
        """Stop one actor cleanly (cancel it if it does not stop within `timeout`)."""
        task = self._tasks.get(actor_id)
        if task is None or task.done():
            return
        self._stopping.add(actor_id)
        actor = self.actors.get(actor_id)
        if actor is not None:
            await actor.stop()
        try:
            await asyncio.wait_for(asyncio.shield(task), timeout)
        except TimeoutError:
            task.cancel()
            await asyncio.gather(task, return_exceptions=True)

    async def stop_all(self, timeout: float = 5.0) -> None:
        """Stop every actor."""
        await asyncio.gather(*(self.stop(actor_id, timeout) for actor_id in list(self._tasks)))

    async def wait(self, actor_id: str) -> None:
        """Wait until the actor is no longer supervised."""
        task = self._tasks.get(actor_id)
        if task is not None:
            await asyncio.gather(task, return_exceptions=True)

    async def _supervise(self, actor_id: str, factory: ActorFactory) -> None:
        restarts: deque[float] = deque()
        while actor_id not in self._stopping:
            actor = factory()
            self.actors[actor_id] = actor
            try:
                await actor.run(self.bus)
                return  # stopped cleanly
            except asyncio.CancelledError:
                raise
            except Exception as error:
                now = monotonic()
                while restarts and now - restarts[0] > self.policy.window:
                    restarts.popleft()
                gave_up = len(restarts) >= self.policy.max_restarts
                if not gave_up:
                    restarts.append(now)
                self._report(actor, error, len(restarts), gave_up)
                if gave_up or actor_id in self._stopping:
                    return
                await asyncio.sleep(self.policy.backoff)
            finally:
                if self.actors.get(actor_id) is actor:
                    del self.actors[actor_id]

    def _report(self, actor: Actor, error: BaseException, restarts: int, gave_up: bool) -> None:
        failure = ActorFailure(
            actor_id=actor.actor_id,
            error=f"{type(error).__name__}: {error}"[:2000],
            time=max(0.0, actor.now()),
            restarts=restarts,
            gave_up=gave_up,
        )
        self.failures.append(failure)
        log.warning(
            "supervisor.actor_failed",
            actor_id=actor.actor_id,
            error=failure.error,
            restarts=restarts,
            gave_up=gave_up,
        )
        if not self.bus.closed:
            self.bus.put(self.keys.event("actor_failure"), encode(failure))
