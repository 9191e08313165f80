"""Every actor of one mission in one process (the demo; system tests use it too).

`MissionRun(setup, bus, run_dir)` makes the actors with the builder's factories
(`actors.deploy.parts.factories`) and runs them under one `Supervisor` on one bus: a
loopback Zenoh peer session for the demo, or an in-memory bus on the lockstep loop
(`actors.runtime.memory`, `actors.runtime.timebase`) for load-independent runs and tests.
The run owns the simulated radio (`links`: where `link_down` faults go) and the planned
contacts (`plan`), shared by every actor's reliable delivery. `run_faults(stop)` applies
the scenario's `[faults]` table at its simulated times (`actors.deploy.faults`). Without a
run directory (`ltlswarm swarm`, most system tests) the cloud's store lies in a temporary
directory that `stop()` removes: nothing is written to the working directory, and no run
restores another's state.
"""

from __future__ import annotations

import asyncio
import tempfile
from collections.abc import Mapping
from pathlib import Path

import structlog

from ltlswarm.actors.deploy.builder import MissionSetup
from ltlswarm.actors.deploy.faults import apply_faults, fault_schedule
from ltlswarm.actors.deploy.parts import Factory, factories, with_delivery
from ltlswarm.actors.runtime.actor import Actor
from ltlswarm.actors.runtime.bus_types import Bus
from ltlswarm.actors.runtime.supervisor import RestartPolicy, Supervisor
from ltlswarm.protocols.links import LinkModel
from ltlswarm.protocols.rendezvous import RendezvousPlan

log = structlog.get_logger("ltlswarm.mission")


class MissionRun:
    """Start the actors of a setup on a bus, run the faults, stop at the end."""

    def __init__(self, setup: MissionSetup, bus: Bus, run_dir: Path | None,
                 replace: Mapping[str, Factory] | None = None) -> None:
        self.setup = setup
        self.bus = bus
        self.supervisor = Supervisor(bus, setup.roster.keys, RestartPolicy(max_restarts=3))
        self.links, self.plan = LinkModel(), RendezvousPlan()
        self.delivery = setup.delivery(run_dir, self.plan, self.links, self._position_of)
        self._scratch: tempfile.TemporaryDirectory[str] | None = None
        if run_dir is None:
            self._scratch = tempfile.TemporaryDirectory(prefix="ltlswarm-run-")
            run_dir = Path(self._scratch.name)
        made = factories(setup, run_dir, self.delivery)
        for actor_id, factory in (replace or {}).items():  # tests swap in scripted actors
            made[actor_id] = with_delivery(factory, self.delivery)
        self.factories = made
        self.faults_done: list[str] = []

    def _position_of(self, robot_id: str) -> tuple[float, float] | None:
        position = getattr(self.actor(robot_id), "position", None)
        return None if position is None else (position.x, position.y)

    def start(self) -> None:
        """Start every actor (world first, robots last)."""
        for actor_id, factory in self.factories.items():
            self.supervisor.start(actor_id, factory)

    def actor(self, actor_id: str) -> Actor | None:
        """The running instance of an actor."""
        return self.supervisor.actors.get(actor_id)

    async def run_faults(self, stop: asyncio.Event) -> None:
        """Apply the scenario's `[faults]` at their simulated times."""

        def record(name: str, at: float, detail: str) -> None:
            self.faults_done.append(f"{name} at {at:g} s: {detail}")
            log.info("mission.fault", fault=name, at=at, detail=detail)

        await apply_faults(fault_schedule(self.setup.faults, self), self.setup.clock, stop,
                           record)

    async def stop(self) -> None:
        """Stop every actor (and remove the temporary store, if the run made one)."""
        await self.supervisor.stop_all()
        if self._scratch is not None:
            self._scratch.cleanup()
            self._scratch = None
