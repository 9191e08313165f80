"""Test help for the cloud, operator and recorder actors (not a test module).

`Probe` is a test actor on its own session: it records every message on the deployment's
keys and publishes scripted ones. `small_swarm()` is a two-group `Roster` whose groups can
each do every task of the chemical-plant domain; `cloud_settings(roster, ...)` the cloud's
settings for it, as a deployment derives them. `two_sessions()` gives two sessions of one
in-memory network (`actors.runtime.memory`): with the `virtual_time` marker a test on
them costs no wall time and its order of events does not depend on the machine's load.
The actors are the same on Zenoh; `Probe` and `Running` work on any `Bus`.
"""

from __future__ import annotations

import asyncio
import dataclasses
from collections.abc import Callable
from contextlib import asynccontextmanager, suppress
from functools import cache
from typing import Any

from ltlswarm.actors.cloud.actor import settings_for
from ltlswarm.actors.runtime.actor import Actor
from ltlswarm.actors.runtime.bus_types import Bus
from ltlswarm.actors.runtime.memory import MemoryBus, MemoryNetwork
from ltlswarm.actors.runtime.timebase import wall_time
from ltlswarm.planners.cloud.base import CloudSettings
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.codec import decode
from ltlswarm.protocols.keys import KeySpace
from ltlswarm.protocols.messages import Position, TaskInstance
from ltlswarm.protocols.mission import TaskStatus
from ltlswarm.protocols.roster import EdgeSpec, RobotSpec, Roster
from ltlswarm.protocols.schema import Message, MessageError

ROBOT_TYPES = ("uav", "uav", "dog", "dog", "tugv", "tugv", "ugv")


def small_swarm(deployment: str, groups: tuple[str, ...] = ("g1", "g2"),
                speedup: float = 10.0) -> Roster:
    """Groups g1, g2 (bases 100 m apart), each with 2 uav, 2 dog, 2 tugv, 1 ugv; edges
    `edge-<g>`, cloud `cloud`, 1 Hz status, `speedup` simulated seconds per wall second."""
    robots = []
    for index, group in enumerate(groups):
        for k, robot_type in enumerate(ROBOT_TYPES):
            robots.append(
                RobotSpec(f"{group}_{robot_type}{k}", robot_type, group,
                          (100.0 * index + k, 0.0, 0.0), 2.0)
            )
    return Roster(
        deployment=deployment,
        cloud_id="cloud",
        edges=tuple(EdgeSpec(f"edge-{g}", g) for g in groups),
        robots=tuple(robots),
        speedup=speedup,
    )


@cache
def domain() -> Any:
    """The shipped chemical-plant domain (loaded once per test process)."""
    from ltlswarm.planners.subtasks.domain import load_domain

    return load_domain()


def cloud_settings(roster: Roster, **options: Any) -> CloudSettings:
    """The cloud's settings as a deployment derives them for `roster` (`settings_for`);
    `edge_grace_s`, when given, is kept exactly (settings_for would raise it to at least
    10 wall seconds)."""
    grace = options.pop("edge_grace_s", None)
    settings = settings_for(roster, domain(), **options)
    return settings if grace is None else dataclasses.replace(settings, edge_grace_s=grace)


def fast_clock(speedup: float = 10.0) -> SimClock:
    """A clock starting now at `speedup` simulated seconds per wall second (the virtual
    loop's now inside a `virtual_time` test: call it there, not at import)."""
    return SimClock(wall_start=wall_time(), speedup=speedup)


class Probe(Actor):
    """Records everything on the deployment's keys (decoded; raw keys kept)."""

    role = "tool"

    def __init__(self, keys: KeySpace, clock: SimClock | None = None) -> None:
        super().__init__("probe", keys=keys, clock=clock)
        self.seen: list[tuple[str, Message]] = []

    async def on_start(self) -> None:
        def on_sample(sample: Any) -> None:
            with suppress(MessageError):
                self.seen.append((sample.key, decode(sample.payload)))

        self._declared.append(self.bus.subscribe(self.keys.everything, on_sample))

    def of(self, kind: type, where: Callable[[Any], bool] = lambda m: True) -> list[Any]:
        """Messages of one type seen so far (filtered)."""
        return [m for _, m in self.seen if isinstance(m, kind) and where(m)]

    async def until(self, predicate: Callable[[], Any], timeout: float = 20.0) -> Any:
        """Wait until `predicate()` is truthy; return its value (AssertionError on timeout;
        the loop's seconds: virtual ones under the `virtual_time` marker)."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout
        while True:
            value = predicate()
            if value:
                return value
            assert loop.time() < deadline, "condition not met in time"
            await asyncio.sleep(0.02)

    def task(self, task_id: str, task_type: str, x: float, y: float, robot: str) -> None:
        """Report a confirmed task to the cloud."""
        self.publish(
            self.keys.tasks(),
            TaskInstance(
                task_id=task_id,
                task_type=task_type,
                category="other",
                site="plant",
                position=Position(x=x, y=y),
                proposition="t",
                detected_by=robot,
                detected_at=max(0.0, self.now()),
            ),
        )

    def status(self, task_id: str, group: str, state: str, **fields: Any) -> None:
        """Report a task's state as its edge would (at mission time now, or `time`)."""
        fields.setdefault("time", max(0.0, self.now()))
        self.publish(
            self.keys.task_status(group),
            TaskStatus(task_id=task_id, group_id=group, state=state,  # type: ignore[arg-type]
                       **fields),
        )


@asynccontextmanager
async def two_sessions(network: MemoryNetwork | None = None):
    """Two sessions of one in-memory network (a fresh one by default), closed at the end."""
    network = network or MemoryNetwork()
    first, second = MemoryBus(network), MemoryBus(network)
    try:
        yield first, second
    finally:
        await first.close()
        await second.close()


class Running:
    """Start actors on buses; stop them all at the end."""

    def __init__(self) -> None:
        self.tasks: list[tuple[Actor, asyncio.Task]] = []

    def start(self, actor: Actor, bus: Bus) -> Actor:
        self.tasks.append((actor, asyncio.get_running_loop().create_task(actor.run(bus))))
        return actor

    async def stop(self, actor: Actor) -> None:
        for item in list(self.tasks):
            if item[0] is actor:
                await actor.stop()
                await asyncio.wait_for(item[1], 10.0)
                self.tasks.remove(item)

    async def stop_all(self) -> None:
        for actor, _ in list(self.tasks):
            await self.stop(actor)
