"""One group's edge as a sans-IO core: `EdgeCore.handle(event, now) -> effects`.

Inputs: `Received(key, message)` (members' Observations, Progress and RobotStates; the
group's GroupPlan; every TaskInstance, TaskStatus and ResourceReport; the operator's
responses), `Liveliness(key, alive)` of robots, and the shell's periodic `Tick` (operator
deadlines, idle re-plans), `StatusTick` (GroupStatus out) and `StaleCheck` (silent
members). The flows live in `observations`, `plans`, `generation`, `assignment` and
`progress`; members' health is `protocols.membership`, with a planned rendezvous (return
to base) for a member whose token is present but whose samples stopped. Jobs (scheme
generation, the dispatcher's solves) may run while the shell hands over further inputs:
the dispatcher takes one update at a time (`assignment.DISPATCHER`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from ltlswarm.planners.assignment import rolling
from ltlswarm.planners.edge import observations, plans, progress
from ltlswarm.planners.edge.assignment import assign
from ltlswarm.planners.edge.base import EdgeBase
from ltlswarm.planners.edge.generation import infeasible
from ltlswarm.planners.edge.policy import missing_skills
from ltlswarm.planners.effects import Effect, Liveliness, Received
from ltlswarm.protocols.keys import KeySpaceError
from ltlswarm.protocols.membership import MemberChange
from ltlswarm.protocols.messages import GroupPlan, OperatorResponse, Progress, TaskInstance
from ltlswarm.protocols.mission import ResourceReport, TaskStatus
from ltlswarm.protocols.rendezvous import return_to_base_contact
from ltlswarm.protocols.telemetry import Observation, RobotState

IDLE_REPLAN_S = 10.0  # simulated seconds between re-plans for idle robots


@dataclass(frozen=True)
class Tick:
    """The edge's own period: operator deadlines, a re-plan for idle robots."""


@dataclass(frozen=True)
class StatusTick:
    """Time to publish the GroupStatus."""


@dataclass(frozen=True)
class StaleCheck:
    """Time to look for members gone silent."""


class EdgeCore(EdgeBase):
    """The edge of one group (see the module docstring)."""

    def handle(self, event: Any, now: float) -> list[Effect]:
        """Take one input at simulated time `now`; return what to do, in order."""
        self.now = max(self.now, now)
        route: dict[type, Callable[[Any], None]] = {
            Received: self._received, Liveliness: self._liveliness, Tick: self._tick,
            StatusTick: lambda _: self.publish(self.keys.group_status(self.group),
                                               self.group_status()),
            StaleCheck: lambda _: self._members_changed(
                self.members.stale_check(max(0.0, self.now), self._expected_back)),
        }
        handler = route.get(type(event))
        if handler is None:
            self.log("warning", "edge.unknown_input", input=type(event).__name__)
        else:
            self.guarded(type(event).__name__, lambda: handler(event))
        return self.take_effects()

    # ------------------------------------------------------------------ inputs
    def _received(self, event: Received) -> None:
        msg, members = event.message, self.member_ids
        if isinstance(msg, RobotState):
            if msg.robot_id in members:
                self.latest[msg.robot_id] = msg
                self.samples[msg.robot_id] += 1
                self._members_changed([self.members.report(msg.robot_id, max(0.0, self.now),
                                                           self._expected_back)])
        elif isinstance(msg, Observation):
            if msg.robot_id in members and self.keys.robot_of(event.key) == msg.robot_id:
                self.start(observations.on_observation(self, msg), "observation")
        elif isinstance(msg, Progress):
            if msg.robot_id in members:
                self.start(progress.on_progress(self, msg), "progress")
        elif isinstance(msg, GroupPlan):
            if msg.group_id == self.group:
                plans.on_plan(self, msg)
        elif isinstance(msg, TaskInstance):
            plans.on_instance(self, msg)
        elif isinstance(msg, TaskStatus):
            plans.on_task_status(self, msg)
        elif isinstance(msg, ResourceReport):
            if msg.group_id != self.group and msg.available:
                xy = (msg.position.x, msg.position.y)
                self.analyzer.add_resource(msg.resource_id, msg.resource_type, xy)
        elif isinstance(msg, OperatorResponse):
            note, settled = self.desk.answer(msg.request_id, msg.decision, msg.choice,
                                             _edit_value(msg), max(0.0, self.now))
            self.log("info", "edge.operator_answer", request=msg.request_id, note=note)
            self.settle(settled)

    def _liveliness(self, event: Liveliness) -> None:
        try:
            _, robot_id = self.keys.parse_alive(event.key)
        except KeySpaceError:
            return
        if robot_id in self.member_ids:
            self._members_changed([self.members.token(
                robot_id, "robot", event.alive, max(0.0, self.now), self._expected_back)])

    def _tick(self, _: Tick) -> None:
        now = max(0.0, self.now)
        self.settle(self.desk.tick(now))
        busy = {r for run in self.dispatcher.running.values() for r in run.robots}
        idle = set(self.dispatcher.robots) - busy
        if idle and self.dispatcher.eligible() and now - self.last_replan >= IDLE_REPLAN_S \
                and not self.dispatcher_busy:
            self.start(assign(self, rolling.Tick(now), "tick"), "idle re-plan")

    # ------------------------------------------------------------------ members
    def _expected_back(self, robot_id: str, now: float) -> bool:
        """A silent member with its token: plan its rendezvous once (it finishes its
        subtask and returns to its base); True until it is late for it."""
        contact = self.planned_contacts.get(robot_id)
        if contact is None:
            spec = self.roster.robot(robot_id)
            state = self.latest.get(robot_id)
            where = (state.position.x, state.position.y) if state else spec.position[:2]
            contact = return_to_base_contact(
                robot_id, self.actor_id, now, where, spec.position[:2], spec.speed,
                self.expected_busy_s(robot_id), window_s=self.settings.contact_grace_s)
            self.planned_contacts[robot_id] = contact
            self.contacts.add(contact)
            self.log("warning", "edge.member_unreachable", robot_id=robot_id, group=self.group,
                     contact_at=round(contact.time, 1), place=contact.place)
        return now <= contact.time + self.settings.contact_grace_s

    def _members_changed(self, changes: Sequence[MemberChange | None]) -> None:
        for change in changes:
            if change is None:
                continue
            robot_id = change.member
            if change.change != "unreachable":
                self.planned_contacts.pop(robot_id, None)
            if change.change == "contact":
                self.contacts_made += 1
                self.log("info", "edge.member_contact", robot_id=robot_id, group=self.group)
            elif change.change == "joined":
                self.log("info", "edge.member_joined", robot_id=robot_id, group=self.group)
                self._member_ready(robot_id, "robot_joined")
            elif change.change == "back":
                self.log("info", "edge.member_back", robot_id=robot_id, group=self.group)
                self.raise_event("robot_recovered", robot_id,
                                 "token present and state fresh again")
                self._member_ready(robot_id, "robot_recovered")
            elif change.change == "lost":
                self.log("warning", "edge.member_lost", robot_id=robot_id, group=self.group,
                         why=change.why)
                self.raise_event("robot_failure", robot_id, change.why)
                self._member_lost(robot_id)

    def _member_ready(self, robot_id: str, trigger: str) -> None:
        joined = rolling.RobotJoined(max(0.0, self.now), self.robot_json(robot_id))
        if trigger == "robot_recovered" or robot_id not in self.dispatcher.robots:
            self.start(assign(self, joined, trigger), trigger)
        self.refresh_reservations()

    def _member_lost(self, robot_id: str) -> None:
        for subtask_id, waiting in list(self.round.items()):
            running = self.dispatcher.running.get(subtask_id)
            if robot_id in waiting or (running is not None and robot_id in running.robots):
                del self.round[subtask_id]
        self.refresh_reservations()  # a member is gone: reserved robots take what is left
        if robot_id in self.dispatcher.robots:
            self.start(assign(self, rolling.RobotFailed(max(0.0, self.now), robot_id),
                              "robot_failure"), "robot_failure")
        for task in list(self.tasks.values()):
            if task.open and task.scheme_index >= 0:
                missing = missing_skills(self, task)
                if missing:
                    self.start(infeasible(self, task, f"{robot_id} lost", missing), "infeasible")

    def alive_view(self) -> tuple[str, ...]:
        """Members the edge believes healthy."""
        return tuple(sorted(self.members.healthy))


def _edit_value(response: OperatorResponse) -> Any:
    for key in ("type", "feature_type", "true_type", "scheme", "value"):
        if key in response.edits:
            return response.edits[key]
    return response.comment or None
