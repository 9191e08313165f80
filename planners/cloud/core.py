"""The cloud's decisions as a sans-IO core: `CloudCore.handle(event, now) -> effects`.

Inputs (events): `Received(key, message)` for every message the cloud listens to
(TaskInstance, TaskStatus, ResourceReport, MissionSpec, OperatorResponse, GroupStatus,
edge Heartbeats), `Liveliness(key, alive)`, `Tick()` (the shell's period: operator
deadlines, batches, stale edges), the timers the core set (`lifecycle.EvacuateIfLost`), and
`Restored` once at start. Outputs: the effects of `planners.effects` plus `base.Persist`
(repository writes). The flows live in `intake` (new input), `batches` (allocation),
`lifecycle` (task statuses, monitor, escalation) and `restore`; membership of the edges
is `protocols.membership`. The core runs one input at a time: its shell finishes every
job an input started before it hands over the next (as the cloud always did).
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from dataclasses import dataclass
from typing import Any

from ltlswarm.planners.cloud import batches, intake, lifecycle
from ltlswarm.planners.cloud.base import CloudBase
from ltlswarm.planners.cloud.restore import Restored, restore
from ltlswarm.planners.effects import Effect, Liveliness, Received
from ltlswarm.protocols.keys import KeySpaceError
from ltlswarm.protocols.membership import MemberChange
from ltlswarm.protocols.messages import MissionSpec, OperatorResponse, TaskInstance
from ltlswarm.protocols.mission import ResourceReport, TaskStatus
from ltlswarm.protocols.telemetry import GroupStatus, Heartbeat


@dataclass(frozen=True)
class Tick:
    """The shell's periodic wake-up."""


class CloudCore(CloudBase):
    """The mission cloud's decisions (see the module docstring)."""

    def handle(self, event: Any, now: float) -> list[Effect]:
        """Take one input at simulated time `now`; return what to do, in order."""
        self.now = max(self.now, now)
        route: dict[type, Callable[[Any], None]] = {
            Received: self._received, Liveliness: self._liveliness, Tick: self._tick,
            lifecycle.EvacuateIfLost: self._evacuate_if_lost,
            Restored: lambda e: self.start(restore(self, e), "restore"),
        }
        handler = route.get(type(event))
        if handler is None:
            self.log("warning", "cloud.unknown_input", input=type(event).__name__)
        else:
            self.guarded(type(event).__name__, lambda: handler(event))
        return self.take_effects()

    # ------------------------------------------------------------------ inputs
    def _received(self, event: Received) -> None:
        msg = event.message
        flows: dict[type, Callable[[Any, Any], Generator[Any, Any, None] | None]] = {
            TaskInstance: intake.on_task_instance,
            TaskStatus: lifecycle.on_task_status,
            ResourceReport: intake.on_resource,
            MissionSpec: intake.on_mission_spec,
            OperatorResponse: intake.on_operator_response,
        }
        flow = flows.get(type(msg))
        if flow is not None:
            process = flow(self, msg)
            if process is not None:
                self.start(process, msg.TAG)
        elif isinstance(msg, GroupStatus):
            self.groups[msg.group_id] = msg
        elif isinstance(msg, Heartbeat) and msg.role == "edge":
            self._changed(self.members.report(msg.actor_id, self.now, self._expected_back))

    def _liveliness(self, event: Liveliness) -> None:
        try:
            role, actor_id = self.keys.parse_alive(event.key)
        except KeySpaceError:
            return
        change = self.members.token(actor_id, role, event.alive, self.now, self._expected_back)
        self._changed(change)

    def _tick(self, _: Tick) -> None:
        now = max(0.0, self.now)
        for change in self.members.stale_check(now, self._expected_back):
            self._changed(change)
        self.start(self._deadlines_and_batches(now), "tick")

    def _deadlines_and_batches(self, now: float) -> Generator[Any, Any, None]:
        for resolution in self.flow.tick(now):
            yield from intake.apply_resolution(self, resolution)
        yield from batches.form_batches(self, now)

    # ------------------------------------------------------------------ membership
    def _expected_back(self, edge_id: str, now: float) -> bool:
        """A silent edge whose token is present is expected at its next planned contact
        (e.g. backhaul passes); True until that contact is missed."""
        due = self.expected_by.get(edge_id)
        if due is None:
            contact = self.contacts.next_contact(self.actor_id, edge_id, max(0.0, now))
            if contact is None:
                return False
            due = contact.time + contact.duration + self.settings.contact_grace_s
            self.expected_by[edge_id] = due
            self.log("warning", "cloud.edge_unreachable", edge=edge_id, expected_by=round(due, 1))
        return now <= due

    def _changed(self, change: MemberChange | None) -> None:
        if change is None:
            return
        if change.change in ("joined", "back", "contact"):
            self.expected_by.pop(change.member, None)
        if change.change == "joined":
            self.log("info", "cloud.member_joined", member=change.member, member_role=change.role)
        elif change.change == "back":
            self.log("info", "cloud.member_back", member=change.member, member_role=change.role)
            if change.role == "edge":
                self.raise_event("edge_recovered", change.member, change.why)
        elif change.change == "lost":
            self.expected_by.pop(change.member, None)
            self.log("warning", "cloud.member_lost", member=change.member,
                     member_role=change.role, why=change.why)
            if change.role == "edge":
                self.raise_event("edge_failure", change.member, change.why)
                group = self.roster.group_of_edge(change.member)
                if group is not None:
                    self.later(self.settings.edge_grace_s,
                               lifecycle.EvacuateIfLost(change.member, group))

    def _evacuate_if_lost(self, event: lifecycle.EvacuateIfLost) -> None:
        if event.edge_id in self.members.lost:
            self.start(lifecycle.evacuate_group(self, event.group), "evacuate")

    # ------------------------------------------------------------------ status
    def status_detail(self) -> dict[str, str]:
        """Facts for ActorStatus replies: membership, tasks by state, missions, failures."""
        detail = {"alive": str(len(self.members.healthy)),
                  "lost": ",".join(sorted(self.members.lost))}
        for group, status in sorted(self.groups.items()):
            detail[f"group.{group}"] = f"{status.alive_count}/{len(status.members)}"
        states: dict[str, int] = {}
        for task in self.tasks.values():
            states[task.state] = states.get(task.state, 0) + 1
        detail.update({f"tasks.{k}": str(v) for k, v in sorted(states.items())})
        detail["missions"] = str(len(self.missions))
        for name, mission in self.monitor.missions.items():
            verdict = self.monitor.verdict(name)
            detail[f"mission.{name}"] = (
                f"{verdict.verdict} ({verdict.counts['violated']} violated, "
                f"{verdict.counts['pending']} pending of {sum(verdict.counts.values())} "
                f"bindings; {mission.source}): {mission.formula[:300]}")
        detail["handler_failures"] = str(self.failures)
        return detail

    def alive_view(self) -> tuple[str, ...]:
        """Ids the cloud believes alive."""
        return tuple(sorted(self.members.healthy))
