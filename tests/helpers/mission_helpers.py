"""Test help for the edge, robot, world and demo tests (not a test module).

- `ScriptedCloud`: a minimal cloud for edge tests: every new TaskInstance goes to the
  group of the robot that found it (or `assign_to`), with `after` taken from `precedence`;
  it publishes the group's GroupPlan and records every TaskStatus, MissionStatus-free.
- `AnsweringOperator`: answers every operator request at once.
- `small_scenario(tmp, features, swarm)`: a 400 x 400 m plant with hand-placed features and
  a one- or two-group swarm, so a mission is short.
- `run_mission(setup, replace, until)`: every actor of the setup on an in-memory network
  (`actors.runtime.memory`), the scripted ones swapped in; waits until `until(run)` or the
  mission's duration, stops everything, returns the run. Call it from a test marked
  `virtual_time`: the mission then runs on the lockstep loop, its waits cost no wall time.

The scripted actors read the setup's clock when they start (`on_start`), so a clock the
setup restarts after they were made (`run_mission` does) is the one they use.
"""

from __future__ import annotations

import asyncio
import textwrap
from collections import defaultdict
from collections.abc import Callable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

from ltlswarm.actors.deploy.builder import SCENARIOS, MissionSetup
from ltlswarm.actors.deploy.run import MissionRun
from ltlswarm.actors.runtime.actor import Actor, Envelope
from ltlswarm.actors.runtime.memory import MemoryNetwork
from ltlswarm.actors.runtime.timebase import monotonic, wall_time
from ltlswarm.protocols.messages import (
    AdaptationEvent,
    GroupPlan,
    OperatorRequest,
    OperatorResponse,
    PlannedTask,
    TaskInstance,
)
from ltlswarm.protocols.mission import ModuleTiming, TaskStatus
from ltlswarm.protocols.schema import Message


class ScriptedCloud(Actor):
    """Allocates each task to the finder's group; records statuses, events and timings."""

    role = "cloud"

    def __init__(
        self,
        setup: MissionSetup,
        *,
        assign_to: str | None = None,
        precedence: Mapping[str, tuple[str, ...]] | None = None,
    ) -> None:
        super().__init__(setup.roster.cloud_id, keys=setup.roster.keys, clock=setup.clock)
        self.setup = setup
        self.assign_to = assign_to
        self.precedence = dict(precedence or {})
        self.blocks: dict[str, int] = {}  # task id -> PlannedTask.blocks (default 0)
        self.group_of_robot = {r.robot_id: r.group for r in setup.roster.robots}
        self.plans: dict[str, list[PlannedTask]] = defaultdict(list)
        self.revision: dict[str, int] = defaultdict(int)
        self.instances: dict[str, TaskInstance] = {}
        self.statuses: list[TaskStatus] = []
        self.events: list[AdaptationEvent] = []
        self.timings: list[ModuleTiming] = []
        self.completed_order: list[str] = []

    async def on_start(self) -> None:
        self.clock = self.setup.clock
        self.listen(self.keys.tasks(), TaskInstance)
        self.listen(self.keys.task_status(), TaskStatus)
        self.listen(self.keys.event(), AdaptationEvent)
        self.listen(self.keys.metrics(), ModuleTiming)

    async def on_receive(self, envelope: Envelope) -> Message | None:
        msg = envelope.message
        if isinstance(msg, TaskInstance) and msg.task_id not in self.instances:
            self.instances[msg.task_id] = msg
            group = self.assign_to or self.group_of_robot.get(msg.detected_by, "g1")
            self.plans[group].append(
                PlannedTask(
                    task_id=msg.task_id,
                    proposition=msg.proposition,
                    earliest_start=max(0.0, self.now()),
                    expected_end=max(0.0, self.now()) + 100.0,
                    after=self.precedence.get(msg.task_id, ()),
                    blocks=self.blocks.get(msg.task_id, 0),
                )
            )
            self.publish_plan(group)
        elif isinstance(msg, TaskStatus):
            self.statuses.append(msg)
            if msg.state == "completed":
                self.completed_order.append(msg.task_id)
        elif isinstance(msg, AdaptationEvent):
            self.events.append(msg)
        elif isinstance(msg, ModuleTiming):
            self.timings.append(msg)
        return None

    def publish_plan(self, group: str) -> None:
        """Publish the group's current plan (a new revision, with the current `blocks`)."""
        self.plans[group] = [
            replace(p, blocks=self.blocks.get(p.task_id, 0)) for p in self.plans[group]
        ]
        self.revision[group] += 1
        self.publish(
            self.keys.group_plan(group),
            GroupPlan(
                plan_id=f"plan-{group}-{self.revision[group]}",
                group_id=group,
                mission_id="m1",
                tasks=tuple(self.plans[group]),
                issued_at=max(0.0, self.now()),
                revision=self.revision[group],
            ),
        )

    def states(self) -> dict[str, str]:
        """Latest state of each task."""
        return {s.task_id: s.state for s in self.statuses}

    def event_kinds(self) -> set[str]:
        return {e.kind for e in self.events}


class AnsweringOperator(Actor):
    """Answers every operator request at once with `choices[kind]` (else the first option)."""

    role = "operator"

    def __init__(self, setup: MissionSetup, choices: Mapping[str, str] | None = None) -> None:
        super().__init__("operator", keys=setup.roster.keys, clock=setup.clock)
        self.setup = setup
        self.choices = dict(choices or {})
        self.requests: list[Any] = []

    async def on_start(self) -> None:
        self.clock = self.setup.clock
        self.listen(self.keys.operator_requests(), OperatorRequest)

    async def on_receive(self, envelope: Envelope) -> Message | None:
        request = envelope.message
        self.requests.append(request)
        choice = self.choices.get(request.kind, request.options[0] if request.options else None)
        self.publish(
            self.keys.operator_responses(request.group_id),
            OperatorResponse(
                request_id=request.request_id,
                operator_id="tester",
                decision="accept",
                time=max(0.0, self.now()),
                choice=choice,
            ),
        )
        return None


SWARM_ONE = """
[swarm]
name = "one"
[groups.g1]
base = [100.0, 100.0]
robots = { uheli = 1, uav = 2, dog = 2, tugv = 2, ugv = 2 }
"""

SWARM_TWO = (
    SWARM_ONE
    + """
[groups.g2]
base = [300.0, 300.0]
robots = { uheli = 1, uav = 2, dog = 1, tugv = 2, ugv = 2 }
"""
)


def small_scenario(
    tmp: Path,
    features: str,
    *,
    swarm: str = SWARM_ONE,
    duration: float = 400.0,
    extra: str = "",
    rate: float = 0.0,
) -> Path:
    """A small plant with the given [[feature]] tables (see module docstring)."""
    (tmp / "swarm.toml").write_text(textwrap.dedent(swarm))
    text = (
        textwrap.dedent(f"""
        [scenario]
        name = "small"
        difficulty = "easy"
        seed = 3
        duration_s = {duration}
        speedup = 20.0
        swarm = "swarm.toml"
        effects = "{SCENARIOS / "effects_plant.toml"}"
        [plant]
        size_m = [400.0, 400.0]
        features = 0
        layout = "even"
        [resources]
        weights = {{ water = 1 }}
        [perception]
        misclassification_rate = {rate}
        range_m = {{ uheli = 200.0, uav = 100.0, ugv = 25.0, tugv = 25.0, dog = 20.0 }}
        [action]
        action_range_m = 25.0
        control_radius_m = 150.0
        enforce_robot_counts = true
        [operator]
        policy = "scripted"
        low_confidence_threshold = 0.7
        """)
        + textwrap.dedent(extra)
        + textwrap.dedent(features)
    )
    path = tmp / "scenario.toml"
    path.write_text(text)
    return path


def feature(fid: str, ftype: str, x: float, y: float, appear: float = 0.0) -> str:
    """One [[feature]] table."""
    return (
        f'\n[[feature]]\nid = "{fid}"\ntype = "{ftype}"\nposition = [{x}, {y}]\n'
        f"appear_s = {appear}\n"
    )


async def run_mission(
    setup: MissionSetup,
    replace: Mapping[str, Callable[[], Actor]],
    until: Callable[[MissionRun], bool],
    *,
    run_dir: Path | None = None,
    limit_s: float = 60.0,
    faults: bool = False,
) -> MissionRun:
    """Run the setup's actors (the `replace`d ones scripted) on an in-memory network until
    `until(run)`, the mission's duration, or `limit_s` loop seconds (virtual seconds on the
    lockstep loop)."""
    network = MemoryNetwork()
    bus = network.session()
    setup.restart_clock(wall_time())
    run = MissionRun(setup, bus, run_dir, replace=replace)
    stop = asyncio.Event()
    try:
        run.start()
        fault_task = asyncio.ensure_future(run.run_faults(stop)) if faults else None
        deadline = monotonic() + limit_s
        while monotonic() < deadline and not until(run):
            if setup.clock.now(wall_time()) > setup.duration_s:
                break
            await asyncio.sleep(0.1)
        stop.set()
        if fault_task is not None:
            await fault_task
    finally:
        await run.stop()
        await bus.close()
    return run
