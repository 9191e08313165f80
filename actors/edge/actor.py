"""The edge actor of one robot group: the shell of `planners.edge.core.EdgeCore`.

It listens to every robot's state (the core keeps its members'), observations and
progress, the group's plans, every task instance, task status and resource report, and the
group's operator responses; watches the robots' liveliness tokens; answers
`query/robot/<id>/state` with a member's latest `RobotState`; and wakes its core on three
periods: `StatusTick` (GroupStatus, at the roster's status rate), `StaleCheck` (4 Hz wall:
members gone silent) and `Tick` (every `tick_s` simulated seconds: operator deadlines, a
re-plan for idle robots). Its jobs — scheme generation and the dispatcher's solves — run
in the background (`concurrent_jobs`), their results coming back in inbox order.
"""

from __future__ import annotations

import uuid
from typing import Any

from ltlswarm.actors.runtime.core_actor import CoreActor
from ltlswarm.actors.runtime.envelope import Envelope
from ltlswarm.planners.edge.base import EdgeSettings
from ltlswarm.planners.edge.core import EdgeCore, StaleCheck, StatusTick, Tick
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.messages import (
    GroupPlan,
    OperatorResponse,
    Progress,
    TaskInstance,
)
from ltlswarm.protocols.mission import ResourceReport, TaskStatus
from ltlswarm.protocols.rendezvous import RendezvousPlan
from ltlswarm.protocols.roster import EdgeSpec, Roster
from ltlswarm.protocols.schema import Message
from ltlswarm.protocols.telemetry import ErrorReply, Observation, RobotState

STALE_CHECK_WALL_S = 0.25


class EdgeActor(CoreActor):
    """The edge of one group (see the module docstring)."""

    role = "edge"
    concurrent_jobs = True

    def __init__(self, spec: EdgeSpec, roster: Roster, settings: EdgeSettings, *,
                 clock: SimClock, contacts: RendezvousPlan | None = None) -> None:
        super().__init__(spec.edge_id, keys=roster.keys, clock=clock)
        self.spec, self.roster, self.group = spec, roster, spec.group
        self.core: EdgeCore = EdgeCore(spec.edge_id, spec.group, roster, settings,
                                       incarnation=uuid.uuid4().hex[:10], contacts=contacts)

    async def on_start(self) -> None:
        keys, group = self.keys, self.group
        self.listen(keys.robot_state(), RobotState)
        for robot_id in self.core.member_ids:
            self.serve(keys.robot_state_query(robot_id))
        self.watch_members(keys.alive("robot", "*"))
        self.listen(keys.robot_observation(), Observation)
        self.listen(keys.robot_progress(), Progress)
        self.listen(keys.group_plan(group), GroupPlan)
        self.listen(keys.tasks(), TaskInstance)
        self.listen(keys.task_status(), TaskStatus)
        self.listen(keys.resources(), ResourceReport)
        self.listen(keys.operator_responses(group), OperatorResponse)
        period = 1.0 / self.roster.status_hz
        self.periodically(period, StatusTick)
        self.periodically(STALE_CHECK_WALL_S, StaleCheck)
        self.periodically(self.clock.wall_delay(self.core.settings.tick_s), Tick)
        self.start_heartbeat(period)

    async def on_receive(self, envelope: Envelope) -> Message | None:
        if envelope.is_request and envelope.key.startswith(self.keys.prefix + "/query/robot/"):
            robot_id = self.keys.robot_of(envelope.key)
            state = self.core.latest.get(robot_id)
            return state or ErrorReply(code="unknown", message=f"no state of {robot_id} yet")
        return await super().on_receive(envelope)


def settings_for(roster: Roster, **options: Any) -> EdgeSettings:
    """Edge settings with the wall-clock bounds turned into simulated seconds at the
    roster's speed-up: a member is stale after 20 state periods (at least 2 s) of wall time."""
    stale_wall_s = max(2.0, 20.0 / roster.state_hz)
    options.setdefault("stale_after_s", stale_wall_s * roster.speedup)
    return EdgeSettings(**options)
