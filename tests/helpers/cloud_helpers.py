"""Test help for the cloud, operator and recorder actors (not a test module).

`Probe` is a test actor on its own loopback session: it records every message on the
deployment's keys and publishes scripted ones. `small_swarm()` is a two-group swarm config
whose groups can each do every task of the chemical-plant domain.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from contextlib import asynccontextmanager, suppress
from typing import Any

from ltlswarm.actors.runtime.actor import Actor
from ltlswarm.actors.runtime.bus import ZenohBus
from ltlswarm.actors.runtime.bus_types import Bus, loopback_peer
from ltlswarm.actors.swarm_config import EdgeSpec, RobotSpec, SwarmConfig
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.codec import decode
from ltlswarm.protocols.keys import KeySpace
from ltlswarm.protocols.messages import Position, TaskInstance
from ltlswarm.protocols.mission import TaskStatus
from ltlswarm.protocols.schema import Message, MessageError

from helpers.zenoh_ports import free_port

ROBOT_TYPES = ("uav", "uav", "dog", "dog", "tugv", "tugv", "ugv")


def small_swarm(deployment: str, groups: tuple[str, ...] = ("g1", "g2")) -> SwarmConfig:
    """Groups g1, g2 (bases 100 m apart), each with 2 uav, 2 dog, 2 tugv, 1 ugv."""
    robots = []
    for index, group in enumerate(groups):
        for k, robot_type in enumerate(ROBOT_TYPES):
            robots.append(
                RobotSpec(f"{group}_{robot_type}{k}", robot_type, group,
                          (100.0 * index + k, 0.0, 0.0), 2.0)
            )
    return SwarmConfig(
        deployment=deployment,
        cloud_id="cloud",
        edges=tuple(EdgeSpec(f"edge-{g}", g) for g in groups),
        robots=tuple(robots),
    )


def fast_clock(speedup: float = 10.0) -> SimClock:
    """A clock starting now at `speedup` simulated seconds per wall second."""
    import time

    return SimClock(wall_start=time.time(), speedup=speedup)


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
        """Wait until `predicate()` is truthy; return its value (AssertionError on timeout)."""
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
        """Report a task's state as its edge would."""
        self.publish(
            self.keys.task_status(group),
            TaskStatus(task_id=task_id, group_id=group, state=state,  # type: ignore[arg-type]
                       time=max(0.0, self.now()), **fields),
        )


@asynccontextmanager
async def two_sessions():
    """Two connected loopback peer sessions (multicast scouting off), closed at the end."""
    port = free_port()
    first = await ZenohBus.open(loopback_peer(listen_port=port))
    second = await ZenohBus.open(loopback_peer(connect_ports=[port]))
    await asyncio.sleep(0.3)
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
