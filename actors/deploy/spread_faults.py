"""The scenario's faults when the robots are spread over processes (`ProcessRun`).

Each robots process applies the part of `[faults]` that touches its robots
(`ProcessRun.faults_of`): a `kill_robot` entry runs in its robot's process; every other
fault (e.g. `malformed_observation_at_s`) in the process of the swarm's first robot; and
`kill_busy_robot_at_s` in every robots process: each looks at its own robots and at the
others' last RobotState, and the host of the first busy robot in swarm order stops it.
Applied faults are appended to `<run dir>/faults.txt` (the recorder reads them into the
report). `link_down` is not simulated across processes (no simulated radio there).
"""

from __future__ import annotations

import asyncio
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import structlog

from ltlswarm.actors.deploy.builder import MissionSetup
from ltlswarm.actors.deploy.faults import NOBODY_BUSY, apply_faults, fault_schedule
from ltlswarm.actors.runtime.bus_types import Bus, BusSample
from ltlswarm.actors.runtime.supervisor import RestartPolicy, Supervisor
from ltlswarm.protocols.codec import decode
from ltlswarm.protocols.rendezvous import RendezvousPlan
from ltlswarm.protocols.schema import MessageError
from ltlswarm.protocols.telemetry import RobotState

log = structlog.get_logger("ltlswarm.deploy")
FAULTS_LOG = "faults.txt"


class ProcessRun:
    """The actors of one deployment process on one bus (what faults and the report need
    of a run: setup, bus, supervisor, actor(), faults_done)."""

    def __init__(self, setup: MissionSetup, bus: Bus, run_dir: Path) -> None:
        self.setup, self.bus, self.run_dir = setup, bus, run_dir
        self.supervisor = Supervisor(bus, setup.roster.keys, RestartPolicy(max_restarts=3))
        self.plan = RendezvousPlan()  # this process's planned contacts
        self.links = None  # no simulated radio across processes
        self.faults_done: list[str] = []
        self.remote_states: dict[str, tuple[str, str]] = {}

    def actor(self, actor_id: str) -> Any:
        """The running actor of this process."""
        return self.supervisor.actors.get(actor_id)

    def faults_of(self, hosted: list[str]) -> dict[str, Any]:
        """The part of the scenario's [faults] this process applies (see the module)."""
        table = dict(self.setup.faults)
        first = self.setup.roster.robots[0].robot_id
        mine: dict[str, Any] = {}
        if first in hosted:  # everything not aimed at a named robot
            mine.update({key: value for key, value in table.items() if key != "kill_robot"})
        elif "kill_busy_robot_at_s" in table:  # every process looks; the busy robot's host
            for key in ("kill_busy_robot_at_s", "kill_busy_robot_types"):
                if key in table:
                    mine[key] = table[key]
        kills = [k for k in table.get("kill_robot", [])
                 if isinstance(k, Mapping) and k.get("id") in hosted]
        if kills:
            mine["kill_robot"] = kills
        return mine

    async def run_faults(self, table: Mapping[str, Any], stop: asyncio.Event) -> None:
        """Apply `table`'s faults at their simulated times; log each to faults.txt."""
        schedule = fault_schedule(table, self)
        if "kill_busy_robot_at_s" in table:
            types = tuple(table.get("kill_busy_robot_types", ()))
            self.bus.subscribe(self.setup.roster.keys.robot_state(), self._on_state)
            schedule = [(at, name, (lambda: self.kill_busy_robot(types))
                         if name == "kill_busy_robot" else action)
                        for at, name, action in schedule]
        first = self.setup.roster.robots[0].robot_id

        def record(name: str, at: float, detail: str) -> None:
            if detail.startswith(NOBODY_BUSY) and self.supervisor.actors.get(first) is None:
                return  # the first robot's host says it, once for the deployment
            line = f"{name} at {at:g} s: {detail}"
            self.faults_done.append(line)
            with open(self.run_dir / FAULTS_LOG, "a", encoding="utf-8") as handle:
                handle.write(line + "\n")
            log.info("mission.fault", fault=name, at=at, detail=detail)

        await apply_faults(schedule, self.setup.clock, stop, record)

    def _on_state(self, sample: BusSample) -> None:
        """Keep every robot's last (mode, current subtask) from the traffic."""
        try:
            msg = decode(sample.payload, RobotState)
        except MessageError:
            return
        self.remote_states[msg.robot_id] = (msg.mode, msg.current_subtask)

    async def kill_busy_robot(self, types: tuple[str, ...]) -> str:
        """The first robot in swarm order (of `types`, if given) executing a subtask — own
        robots by their actor, the others by their last RobotState — is stopped by its
        host. Returns "" in the other processes (nothing to log), and `NOBODY_BUSY` in
        every process when none was (apply_faults looks again)."""
        for spec in self.setup.roster.robots:
            if types and spec.robot_type not in types:
                continue
            robot = self.supervisor.actors.get(spec.robot_id)
            if robot is not None:
                current = getattr(robot, "current", None)
                if current is not None and getattr(robot, "mode", "idle") in ("moving", "working"):
                    await self.supervisor.stop(spec.robot_id)
                    return f"stopped {spec.robot_id} during {current.subtask.subtask_id}"
                continue
            mode, subtask = self.remote_states.get(spec.robot_id, ("idle", ""))
            if subtask and mode in ("moving", "working"):
                return ""  # its own process stops it
        return NOBODY_BUSY
