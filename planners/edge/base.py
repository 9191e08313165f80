"""The edge core's state and the acts its flows share (no I/O).

`EdgeBase` holds what one group's edge knows: its tasks, every task instance and status it
heard, the dispatches in flight, the context analyzer (features seen), the operator desk,
the rolling dispatcher and the members' health (`protocols.membership`), and the acts the
flows (`observations`, `plans`, `generation`, `assignment`, `progress`) build on: task
statuses, adaptation events, operator questions (a process waits for the answer or the
safe default), the dispatcher's view of a robot, and the group's profile of skills.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Generator, Mapping
from dataclasses import dataclass, field
from typing import Any

from ltlswarm.planners.assignment import rolling
from ltlswarm.planners.assignment.cpsat_model import SolverOptions
from ltlswarm.planners.edge.context import ContextAnalyzer
from ltlswarm.planners.edge.desk import OperatorDesk
from ltlswarm.planners.edge.schemes import offered_skills
from ltlswarm.planners.edge.tasks import EdgeTask
from ltlswarm.planners.effects import Await, Core
from ltlswarm.planners.ltl.parametric import type_order
from ltlswarm.planners.subtasks.models import GroupProfile, RobotProfile
from ltlswarm.protocols.membership import Membership
from ltlswarm.protocols.messages import AdaptationEvent, OperatorRequest, TaskInstance
from ltlswarm.protocols.mission import ModuleTiming, TaskStatus
from ltlswarm.protocols.operator_flow import Resolution
from ltlswarm.protocols.rendezvous import Contact, RendezvousPlan
from ltlswarm.protocols.roster import Roster
from ltlswarm.protocols.telemetry import GroupStatus, MemberStatus, RobotState

STARTED = ("running", "completed")  # a predecessor seen in one of these lets its waiters start
MAX_DETAIL = 2000


def reserved_skills(domain: Any) -> dict[str, tuple[str, ...]]:
    """Dispatch policy (see offered_skills): robot types offered only their reserved skills
    (the domain's `reserved_skills`) while other robots cover the rest."""
    return {name: kind.reserved_skills for name, kind in domain.robot_types.items()
            if kind.reserved_skills}


@dataclass(frozen=True)
class EdgeSettings:
    """How one edge decides (times in simulated seconds)."""

    domain: Any  # planners.subtasks Domain
    generator: Any  # planners.subtasks SchemeGenerator (its generate_async runs as a job)
    robot_types: Mapping[str, str]  # robot id -> type, for the whole swarm
    operator_timeouts: Mapping[str, float] = field(default_factory=dict)
    confidence_threshold: float = 0.7  # below: the operator confirms the detection
    control_radius_m: float = 150.0  # a fixed resource acts on tasks this close
    uncertainty_budget: float = 1000.0  # eq. S23's budget in the assignment
    solver_seconds: float = 0.2  # wall seconds per CP-SAT solve
    horizon: int = 16  # eligible subtasks per solve
    dispatch_objective: str = "makespan"  # or weighted_ends (levels 2 and 3 swapped)
    dispatch_aging_s: float | None = None
    resource_reach_m: float = math.inf  # portable resources farther are not at hand
    tick_s: float = 1.0  # between the edge's own ticks (deadlines, idle re-plans)
    stale_after_s: float = 24.0  # a member without a state sample this long is stale
    contact_grace_s: float = 60.0  # past a planned contact before a silent member is lost


class EdgeBase(Core):
    """One group's edge: state and shared acts (see the module docstring)."""

    def __init__(self, edge_id: str, group: str, roster: Roster, settings: EdgeSettings, *,
                 incarnation: str, contacts: RendezvousPlan | None = None, **core: Any) -> None:
        super().__init__(edge_id, **core)
        if settings.dispatch_objective not in ("weighted_ends", "makespan"):
            raise ValueError(f"dispatch_objective must be weighted_ends or makespan, "
                             f"got {settings.dispatch_objective!r}")
        self.group, self.roster, self.settings = group, roster, settings
        self.domain, self.keys = settings.domain, roster.keys
        self.incarnation = incarnation
        self.contacts = contacts or RendezvousPlan()
        self.member_ids = tuple(r.robot_id for r in roster.members(group))
        self.robot_types = {r: settings.robot_types[r] for r in self.member_ids
                            if r in settings.robot_types}
        self.reserved_skills = reserved_skills(self.domain)
        self.analyzer = ContextAnalyzer(self.domain, threshold=settings.confidence_threshold)
        self.desk = OperatorDesk(settings.operator_timeouts or None, group, edge_id)
        self.dispatcher = rolling.RollingDispatcher(
            [], uncertainty_budget=settings.uncertainty_budget, seconds=settings.solver_seconds,
            horizon=settings.horizon,
            options=SolverOptions(weighted_ends_first=settings.dispatch_objective
                                  == "weighted_ends"),
            aging_s=settings.dispatch_aging_s)
        self.members = Membership(settings.stale_after_s, reports=lambda role: True)
        self.latest: dict[str, RobotState] = {}  # member -> latest state sample
        self.samples: Counter[str] = Counter()  # member -> state samples received
        self.planned_contacts: dict[str, Contact] = {}  # silent member -> its rendezvous
        self.contacts_made = 0  # unreachable members heard again
        self.tasks: dict[str, EdgeTask] = {}
        self.instances: dict[str, TaskInstance] = {}  # every task instance heard
        # (a, b): a task of type b waits for a newly found one of type a (the domain's
        # declared missions; the cloud's next plan says what it must really wait for)
        self.type_order = type_order(getattr(self.domain, "missions", ()),
                                     getattr(self.domain, "task_propositions", frozenset)())
        self.task_states: dict[str, str] = {}  # task id -> latest state from any group
        self.task_groups: dict[str, tuple[str, str]] = {}  # task -> (group, state), all groups
        self.sent: dict[str, tuple[str, str]] = {}  # dispatch id -> (subtask, robot)
        self.round: dict[str, set[str]] = {}  # running subtask -> robots not yet done
        self.rounds_started: Counter[str] = Counter()  # subtask -> rounds dispatched so far
        self.published: set[str] = set()  # task ids sent to the cloud
        self.world_done: set[str] = set()  # tasks a robot's action completed in the world
        self.busy_until: dict[str, float] = {}  # robot -> end of its work (after each update)
        self.dispatch_seq = 0
        self.event_seq = 0
        self.last_replan = -math.inf
        self.dispatcher_busy = False  # an update's solve is in flight

    @property
    def healthy(self) -> set[str]:
        """Members healthy now (token present, state fresh, or out of reach with a contact)."""
        return set(self.members.healthy)

    # ------------------------------------------------------------------ messages out
    def publish_timing(self, timing: ModuleTiming) -> None:
        self.publish(self.keys.metrics(self.actor_id), timing)

    def raise_event(self, kind: str, subject: str, detail: str) -> None:
        """An adaptation event of this edge's group."""
        self.event_seq += 1
        self.publish(self.keys.event(kind), AdaptationEvent(
            event_id=f"{self.actor_id}.{self.incarnation}.{self.event_seq}",
            kind=kind,  # type: ignore[arg-type]
            source=self.actor_id, subject=subject, time=max(0.0, self.now),
            group_id=self.group, detail=detail[:MAX_DETAIL]))

    def status(self, task: EdgeTask, state: str, detail: str = "", *, scheme_id: str = "",
               missing_skills: tuple[str, ...] = (), prefer_group: str = "") -> None:
        """Report one of our tasks' state to the cloud (and the other edges)."""
        if task.state not in ("completed", "failed", "escalated") or state == task.state:
            task.state = state
        self.task_states[task.task_id] = state
        self.send(self.keys.task_status(self.group), TaskStatus(
            task_id=task.task_id, group_id=self.group, state=state,  # type: ignore[arg-type]
            time=max(0.0, self.now), proposition=task.proposition, scheme_id=scheme_id,
            detail=detail[:500], missing_skills=missing_skills, prefer_group=prefer_group,
            after_done=tuple(d for d in task.after if self.task_states.get(d) in STARTED)
            if state == "running" and task.released else ()),
            to=self.roster.cloud_id)

    def ask(self, kind: str, subject: str, prompt: str, payload: dict[str, Any]
            ) -> Generator[Any, Any, Resolution]:
        """`answer = yield from edge.ask(...)`: the operator's answer or the safe default."""
        now = max(0.0, self.now)
        request = self.desk.open(kind, now, payload)
        self.publish(self.keys.operator_requests(self.group), OperatorRequest(
            request_id=request.request_id, group_id=self.group,
            kind=kind,  # type: ignore[arg-type]
            prompt=prompt, subject=subject, time=now, options=request.options,
            deadline=request.deadline))
        resolution: Resolution = yield Await(("answer", request.request_id))
        return resolution

    def settle(self, resolutions: list[Resolution]) -> None:
        """Wake the processes whose questions these resolutions answer."""
        for resolution in resolutions:
            self.wake(("answer", resolution.request_id), resolution)

    # ------------------------------------------------------------------ group views
    def group_profile(self) -> Any:
        """The healthy members as a planner group profile."""
        healthy = self.members.healthy
        robots = tuple(
            RobotProfile(r, t, frozenset(self.domain.robot_types[t].skills))
            for r, t in sorted(self.robot_types.items()) if r in healthy)
        return GroupProfile(self.group, robots)

    def robot_json(self, robot_id: str) -> dict[str, Any]:
        """The dispatcher's view of a member: offered skills, where it is, its speed."""
        robot_type = self.robot_types[robot_id]
        state = self.latest.get(robot_id)
        spec = self.roster.robot(robot_id)
        where = (state.position.x, state.position.y) if state else spec.position[:2]
        own = sorted(self.domain.robot_types[robot_type].skills)
        return {
            "id": robot_id,
            "skills": offered_skills(robot_type, own, self.reserved_skills, self.covered_skills()),
            "position": [float(where[0]), float(where[1])],
            "speed": spec.speed,
        }

    def covered_skills(self) -> set[str]:
        """Skills the healthy members of unreserved types have in enough robots for any task
        (table S3 counts: inspection and monitoring take two): what reserved robots, such
        as the dogs, need not be offered."""
        holders: Counter[str] = Counter()
        for robot_id in self.members.healthy:
            kind = self.robot_types.get(robot_id)
            if kind and kind not in self.reserved_skills:
                holders.update(self.domain.robot_types[kind].skills)
        needed: dict[str, int] = {}
        for feature in self.domain.feature_types.values():
            for skill, count in getattr(feature, "required_skills", ()) or ():
                needed[skill] = max(needed.get(skill, 1), int(count))
        return {skill for skill, n in holders.items() if n >= needed.get(skill, 1)}

    def refresh_reservations(self) -> None:
        """Re-offer the reserved robots (dogs) their skills after the membership changed:
        a skill only they still have in the group becomes theirs to do."""
        covered = self.covered_skills()
        for robot_id in list(self.dispatcher.robots):
            kind = self.robot_types.get(robot_id)
            if kind in self.reserved_skills:
                own = sorted(self.domain.robot_types[kind].skills)
                offered = offered_skills(kind, own, self.reserved_skills, covered)
                if set(offered) != set(self.dispatcher.robots[robot_id].skills):
                    self.dispatcher.set_skills(robot_id, offered)

    def refresh_positions(self) -> None:
        """Idle robots are where their last state says (they may patrol meanwhile)."""
        seen = {rid: (state.position.x, state.position.y) for rid, state in self.latest.items()}
        self.dispatcher.relocate_idle(seen)

    def member_free_at(self, robot_id: str) -> float | None:
        """The dispatcher's view after its latest update; a robot with nothing left is free
        now (GroupStatus.members[].free_at, read by the cloud's allocation)."""
        if robot_id not in self.dispatcher.robots:
            return None
        return max(self.busy_until.get(robot_id, 0.0), max(0.0, self.now))

    def expected_busy_s(self, robot_id: str) -> float:
        """The longest subtask dispatched to the member and not reported back yet."""
        specs = self.dispatcher.subtasks
        return max((specs[s].duration for s, r in self.sent.values()
                    if r == robot_id and s in specs), default=0.0)

    def group_status(self) -> GroupStatus:
        """The aggregate of the group now."""
        healthy = self.members.healthy
        members = []
        for robot_id in self.member_ids:
            state = self.latest.get(robot_id)
            members.append(MemberStatus(
                robot_id=robot_id, alive=robot_id in healthy,
                last_seen=state.time if state else 0.0,
                mode=state.mode if state and robot_id in healthy else "offline",
                position=state.position if state else None,
                samples=self.samples[robot_id], free_at=self.member_free_at(robot_id)))
        return GroupStatus(group_id=self.group, edge_id=self.actor_id,
                           time=max(0.0, self.now), members=tuple(members))

    def status_detail(self) -> dict[str, str]:
        """Facts for ActorStatus replies."""
        detail = {"group": self.group, "members": str(len(self.member_ids)),
                  "alive": str(len(self.members.healthy)),
                  "samples": str(sum(self.samples.values())),
                  "tasks": str(len(self.tasks)), "handler_failures": str(self.failures)}
        detail.update({f"module.{m}": str(n) for m, n in self.module_counts.items()})
        return detail
