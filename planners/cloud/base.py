"""The cloud core's state and the small acts every part of it shares (no I/O).

`CloudBase` holds what the cloud knows — tasks, batch missions, the declared missions'
monitor over the global trace, the approved task types, plan revisions, the operator
flow of its own requests, edge membership — and the acts the flows (`intake`, `batches`,
`lifecycle`, `restore`, `declared`) build on: publishing a task's status, a mission's
verdict, a group's plan, an adaptation event, and asking the operator. Writes to the
repository are `Persist` effects, carried out by the shell in order.
`planners.cloud.core.CloudCore` adds the event routing.
"""

from __future__ import annotations

import math
from collections.abc import Generator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ltlswarm.planners.allocation.instance import MIN_SPEED, Group, Task
from ltlswarm.planners.cloud.missions import PropositionNamer, abbreviation_of
from ltlswarm.planners.cloud.state import CloudTask, MissionRun, plan_tasks
from ltlswarm.planners.effects import Compute, Core
from ltlswarm.planners.ltl.parametric import ParametricMonitor
from ltlswarm.protocols.membership import Membership
from ltlswarm.protocols.messages import AdaptationEvent, GroupPlan, OperatorRequest, TaskInstance
from ltlswarm.protocols.mission import MissionStatus, ModuleTiming, TaskStatus
from ltlswarm.protocols.operator_flow import OperatorFlow
from ltlswarm.protocols.records import MissionRecord, ResourceRecord, TaskRecord
from ltlswarm.protocols.rendezvous import RendezvousPlan
from ltlswarm.protocols.roster import RobotSpec, Roster
from ltlswarm.protocols.schema import Message
from ltlswarm.protocols.telemetry import GroupStatus

MAX_DETAIL = 2000  # characters of an event's detail kept


@dataclass(frozen=True)
class CloudSettings:
    """What the cloud core needs beyond the roster (times in simulated seconds)."""

    domain: Any  # planners.subtasks Domain: type abbreviations, skills, robot types
    batch_size: int = 7  # tasks per batch mission (the paper: about 7)
    batch_window_s: float = 3.0  # mission seconds a batch waits for more tasks
    batch_by_group: bool = True  # one batch per detecting group (False: one for all)
    allocation_budget_s: float = 0.5  # wall seconds of tree search per batch
    escalation_budget_s: float = 0.2  # wall seconds of search per escalated task
    group_bases: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    operator_timeouts: Mapping[str, float] = field(default_factory=dict)  # OperatorFlow
    ask_operator_new_types: bool = True  # False: new types are approved at once
    edge_grace_s: float = 10.0  # a lost edge may take this long to come back
    group_parallelism: int = 0  # tasks a group works on at once; 0: a third of its members
    seed: int = 0  # seed of the allocation search
    heartbeat_stale_s: float = 36.0  # an edge without a heartbeat this long is stale
    silent_after_s: float = 18.0  # ... and silent (its reports may be in flight) after this
    contact_grace_s: float = 30.0  # past a planned contact's end before a silent edge is lost


@dataclass(frozen=True)
class Persist:
    """Effect: write these to the repository in one transaction. With a `trigger` the
    write counts as one invocation of module data_management."""

    trigger: str = ""
    tasks: tuple[TaskRecord, ...] = ()
    missions: tuple[tuple[MissionRecord, dict[str, Any]], ...] = ()
    meta: tuple[tuple[str, Any], ...] = ()
    events: tuple[tuple[float, str, str, dict[str, Any]], ...] = ()  # time, kind, source, data
    resources: tuple[ResourceRecord, ...] = ()


class CloudBase(Core):
    """The cloud's state and shared acts (see the module docstring)."""

    def __init__(self, roster: Roster, settings: CloudSettings, *, incarnation: str,
                 contacts: RendezvousPlan | None = None, **core: Any) -> None:
        super().__init__(roster.cloud_id, **core)
        self.roster, self.settings, self.domain = roster, settings, settings.domain
        self.keys = roster.keys
        self.incarnation = incarnation  # random per start: ids never repeat across restarts
        self.contacts = contacts or RendezvousPlan()
        self.tasks: dict[str, CloudTask] = {}
        self.missions: dict[str, MissionRun] = {}
        self.known_types: dict[str, str] = {}  # approved abbreviation -> category
        # the declared missions over the global trace (module declared)
        self.monitor = ParametricMonitor(getattr(settings.domain, "missions", ()))
        self.unkeepable: set[tuple[str, str]] = set()  # (task, reason) reported
        self.precedence: frozenset[tuple[str, str]] = frozenset()  # type order (Fig. S2)
        self.revisions: dict[str, int] = {}  # group -> plan revision
        self.flow = OperatorFlow(settings.operator_timeouts or None)
        self.requests: dict[str, str] = {}  # operator request id -> abbreviation asked about
        self.pending_since: float | None = None  # mission time the oldest pending task waits
        self.fresh_types: set[str] = set()  # approved since the last batch
        self.namer = PropositionNamer()
        self.groups: dict[str, GroupStatus] = {}  # group -> latest status
        self.members = Membership(settings.heartbeat_stale_s, reports=lambda r: r == "edge")
        self.expected_by: dict[str, float] = {}  # silent edge -> when it is expected back
        self.mission_seq = 0
        self.request_seq = 0
        self.event_seq = 0

    # ------------------------------------------------------------------ messages out
    def publish_timing(self, timing: ModuleTiming) -> None:
        self.publish(self.keys.metrics(self.actor_id), timing)

    def compute(self, module: str, trigger: str, work: Any, *args: Any
                ) -> Generator[Compute, Any, Any]:
        """`result = yield from cloud.compute(...)`: `work(*args)` in a worker thread."""
        return (yield Compute(module, trigger, work, args))

    def persist(self, trigger: str, tasks: Sequence[CloudTask] = (),
                runs: Sequence[MissionRun] = ()) -> None:
        """Write tasks and missions in one transaction (module data_management)."""
        self.emit(Persist(
            trigger=trigger,
            tasks=tuple(t.to_record() for t in tasks),
            missions=tuple((r.to_record(), r.meta()) for r in runs),
        ))

    def remember(self, name: str, value: Any) -> None:
        """Write one meta value (no module invocation)."""
        self.emit(Persist(meta=((name, value),)))

    def raise_event(self, kind: str, subject: str, detail: str, group: str = "") -> None:
        """Publish an AdaptationEvent and log it to the repository."""
        self.event_seq += 1
        event = AdaptationEvent(
            event_id=f"{self.actor_id}.{self.incarnation}.{self.event_seq}",
            kind=kind,  # type: ignore[arg-type]
            source=self.actor_id, subject=subject, time=max(0.0, self.now),
            group_id=group, detail=detail[:MAX_DETAIL],
        )
        self.publish(self.keys.event(kind), event)
        data = {"subject": subject, "detail": detail}
        self.emit(Persist(events=((event.time, kind, self.actor_id, data),)))

    def send_to_group(self, group: str, key: str, msg: Message) -> None:
        """Reliably to the group's edge (acknowledged, resent); else a plain put."""
        edge = self.roster.edge_of(group)
        if edge is None:
            self.publish(key, msg)
        else:
            self.send(key, msg, to=edge)

    def publish_status(self, task: CloudTask, state: str, detail: str) -> None:
        """A TaskStatus for `task` on its group's key (withdrawals, failures)."""
        group = task.group or task.source_group or self.default_group()
        self.send_to_group(group, self.keys.task_status(group), TaskStatus(
            task_id=task.task_id, group_id=group, state=state,  # type: ignore[arg-type]
            time=max(0.0, self.now), proposition=task.proposition, detail=detail[:2000]))

    def publish_mission(self, run: MissionRun, detail: str = "") -> None:
        """The MissionStatus of one mission."""
        status, distance = run.verdict()
        self.publish(self.keys.mission_status(), MissionStatus(
            mission_id=run.mission_id, status=status,  # type: ignore[arg-type]
            time=max(0.0, self.now), distance=None if distance == float("inf") else distance,
            trace=tuple(run.trace), detail=detail[:2000]))

    def publish_plans(self, groups: set[str]) -> None:
        """A new GroupPlan revision for each group in `groups` (all its open tasks)."""
        for group in sorted(groups):
            revision = self.revisions.get(group, 0) + 1
            self.revisions[group] = revision
            planned = plan_tasks(self.tasks.values(), group)
            missions = [self.tasks[p.task_id].mission for p in planned]
            mission_id = next((m for m in reversed(missions) if m), None) or "none"
            self.send_to_group(group, self.keys.group_plan(group), GroupPlan(
                plan_id=f"{group}.r{revision}", group_id=group, mission_id=mission_id,
                tasks=planned, issued_at=max(0.0, self.now), revision=revision))
            self.remember(f"plan_revision:{group}", revision)

    def ask_operator(self, group: str, subject: str, abbreviation: str, prompt: str) -> str:
        """Open a new_task_type request (the cloud owns its deadline) and publish it."""
        self.request_seq += 1
        request_id = f"{self.actor_id}.ntt.{self.request_seq}.{self.incarnation}"
        now = max(0.0, self.now)
        opened = self.flow.open(request_id, "new_task_type", group, now, {"type": abbreviation})
        self.requests[request_id] = abbreviation
        self.publish(self.keys.operator_requests(group), OperatorRequest(
            request_id=request_id, group_id=group, kind="new_task_type", prompt=prompt,
            subject=subject, time=now, options=opened.options, deadline=opened.deadline))
        return request_id

    def next_mission_id(self) -> str:
        """A fresh batch mission id (persisted)."""
        self.mission_seq += 1
        self.remember("mission_seq", self.mission_seq)
        return f"m{self.mission_seq}"

    # ------------------------------------------------------------------ views
    def default_group(self) -> str:
        """The first group (for messages about tasks of no group)."""
        return self.roster.edges[0].group if self.roster.edges else "none"

    def edge_silent(self, edge_id: str) -> bool:
        """No fresh word from the edge: out of reach with a contact to come, or no
        heartbeat for `silent_after_s` (what it sent meanwhile may still be in flight). An
        edge never heard from is not silent: nothing of it can be in flight."""
        last = self.members.last_report.get(edge_id)
        return edge_id in self.members.unreachable or (
            last is not None and self.now - last > self.settings.silent_after_s)

    def group_views(self, now: float, exclude: set[str] | None = None) -> list[Group]:
        """Live groups: edge alive, skills of members not lost.

        A group starts from its base; it is free once its backlog (tasks allocated but not
        started) is worked off with `group_parallelism` tasks at a time; its speed is its
        slowest member's (the ground robots most tasks need). Its `skill_ready` comes from
        the edge's latest GroupStatus: for each skill, when the first live member having it
        is free of the work the edge has dispatched and planned (`skill_ready_of`).
        """
        lost = self.members.lost
        views = []
        for edge in self.roster.edges:
            if edge.edge_id in lost or edge.group in (exclude or set()):
                continue
            members = [r for r in self.roster.members(edge.group) if r.robot_id not in lost]
            skills: set[str] = set()
            for robot in members:
                robot_type = self.domain.robot_types.get(robot.robot_type)
                if robot_type is not None:
                    skills |= set(robot_type.skills)
            if not members or not skills:
                continue
            base = self.settings.group_bases.get(edge.group)
            if base is None:
                base = (sum(r.position[0] for r in members) / len(members),
                        sum(r.position[1] for r in members) / len(members))
            backlog = sum(t.duration for t in self.tasks.values()
                          if t.group == edge.group and t.state in ("allocated", "scheduled"))
            parallel = self.settings.group_parallelism or max(1, len(members) // 3)
            free_at = max(0.0, now) + backlog / parallel
            where = (float(base[0]), float(base[1]))
            speed = max(min(r.speed for r in members), MIN_SPEED)
            ready = self.skill_ready_of(edge.group, members, now)
            views.append(Group(edge.group, frozenset(skills), where, speed, free_at, ready))
        return views

    def skill_ready_of(self, group: str, members: Sequence[RobotSpec], now: float
                       ) -> tuple[tuple[str, float], ...]:
        """(skill, time) for the group's skills whose every live member is busy past `now`,
        from the edge's reported `free_at` (members it did not report count as free)."""
        status = self.groups.get(group)
        reported = {m.robot_id: m.free_at for m in status.members} if status else {}
        first_free: dict[str, float] = {}
        for robot in members:
            robot_type = self.domain.robot_types.get(robot.robot_type)
            if robot_type is None:
                continue
            free = max(now, reported.get(robot.robot_id) or now)
            for skill in robot_type.skills:
                first_free[skill] = min(first_free.get(skill, math.inf), free)
        return tuple(sorted((s, at) for s, at in first_free.items() if at > now))

    def facts_of(self, msg: TaskInstance) -> tuple[str, str, str, frozenset[str], float]:
        """(canonical type, category, abbreviation, required skills, duration) of a report."""
        try:
            feature = self.domain.task(msg.task_type)
        except KeyError:
            feature = None
        if feature is None:
            listed = msg.attributes.get("required_skills", "").split(",")
            skills = frozenset(s.strip() for s in listed if s.strip())
            abbreviation = abbreviation_of(msg.task_type, msg.category, None)
            return msg.task_type, msg.category, abbreviation, skills, 60.0
        skills = frozenset(skill for skill, _ in feature.required_skills)
        duration = sum(
            self.domain.skills[s].duration_s for s in skills if s in self.domain.skills
        ) or 60.0
        category = feature.category or msg.category
        abbreviation = abbreviation_of(feature.name, category, self.domain)
        return feature.name, category, abbreviation, skills, duration

    @staticmethod
    def to_allocate(task: CloudTask) -> Task:
        """The allocation view of a task."""
        return Task(task.task_id, task.proposition, task.site, task.duration, task.skills,
                    task.task_type)
