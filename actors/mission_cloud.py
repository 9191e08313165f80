"""The mission cloud: comprehension, allocation, monitoring and the repository of a run.

`MissionCloud` extends the first-run `CloudActor` (liveliness, group status, heartbeat).
Mission semantics (see `ltlswarm.actors.missions_builder` and docs/system.md):

- `TaskInstance` on cloud/tasks: the cloud names its proposition `<abbr>_<n>`; the first
  instance of a type never seen in the run raises `AdaptationEvent(new_task_type)` and asks
  the operator (`OperatorRequest new_task_type` on operator/<g>/requests; the cloud owns
  that request's `OperatorFlow`: at the deadline the safe default, approve, applies). An
  approved type re-derives the mission template's R-poset (module task_comprehension).
  Further instances raise `new_task_instance` and wait for the next batch.
- Batches: pending tasks form a mission every `batch_window_s` of mission time after the
  first one waits, or as soon as `batch_size` wait. The batch formula is `F p` per task
  plus the S1 priority rules; each task's `after` list comes from the template's
  precedence. The tree search (planners.allocation) places the batch on the live groups
  (skills = union of live members' skills) after their current queues, off the event loop
  (module task_reasoning). Each changed group gets a `GroupPlan` (revision + 1): ALL its
  open tasks in scheduled order; a task missing from a newer revision is withdrawn.
- `TaskStatus` on group/*/task_status: `completed` advances the monitor of the task's
  mission (and of operator missions naming its proposition; module monitoring) and puts
  `MissionStatus` on cloud/mission_status; a violation raises `ltl_violation` and the
  offending task is withdrawn (`TaskStatus cancelled`). A task that reports `running`
  while its completion would violate its mission is withdrawn before it completes.
  `escalated` (or a lost edge) re-allocates the task to another capable group, else it
  fails with the cause. A failed or cancelled task leaves its batch mission: the formula is
  rebuilt over the remaining tasks (so later hazards are not blocked by a rescue that
  will never happen) and dependent plans are re-published.
- `ResourceReport` on group/*/resources: stored. `MissionSpec` on cloud/missions: accepted
  when every proposition names a known task (else rejected, naming them, in a
  `MissionStatus` detail); its R-poset adds `after` edges between open tasks.
- Everything is written to the SQLite store (`settings.store_path`); a new cloud on the
  same file resumes tasks, missions with their automaton states, plans and held requests.
- Every module invocation is published as `ModuleTiming` on metrics/<cloud id>:
  task_comprehension, task_reasoning, monitoring, data_management.
"""

from __future__ import annotations

import asyncio
import math
import os
import time
from collections.abc import Awaitable, Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from ltlswarm.actors import cloud_flow, cloud_intake
from ltlswarm.actors.base import Envelope
from ltlswarm.actors.cloud import CloudActor
from ltlswarm.actors.cloud_restore import restore
from ltlswarm.actors.cloud_state import CloudTask, MissionRun, plan_tasks
from ltlswarm.actors.missions_builder import abbreviation_of
from ltlswarm.actors.store import Store, StoreError
from ltlswarm.actors.swarm_config import RobotSpec, SwarmConfig
from ltlswarm.planners.allocation.instance import MIN_SPEED, Group, Task
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.messages import (
    AdaptationEvent,
    GroupPlan,
    MissionSpec,
    OperatorRequest,
    OperatorResponse,
    TaskInstance,
)
from ltlswarm.protocols.mission import MissionStatus, ModuleTiming, ResourceReport, TaskStatus
from ltlswarm.protocols.operator_flow import OperatorFlow
from ltlswarm.protocols.schema import Message

_T = TypeVar("_T")


@dataclass(frozen=True)
class CloudSettings:
    """What the mission cloud needs beyond the swarm config."""

    store_path: str | Path  # the run's repository, e.g. <run dir>/cloud.sqlite
    domain: Any = None  # planners.subtasks Domain; None loads the chemical-plant domain
    batch_size: int = 7  # tasks per batch mission (the paper: about 7)
    batch_window_s: float = 3.0  # mission seconds a batch waits for more tasks
    batch_by_group: bool = True  # one batch per detecting group (False: one for all)
    allocation_budget_s: float = 0.5  # wall seconds of tree search per batch
    escalation_budget_s: float = 0.2  # wall seconds of search per escalated task
    group_bases: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    operator_timeouts: Mapping[str, float] = field(default_factory=dict)  # OperatorFlow
    ask_operator_new_types: bool = True  # False: new types are approved at once
    precedence_grace_s: float = 5.0  # mission seconds before an early start is withdrawn
    edge_grace_s: float = 10.0  # mission seconds a lost edge may take to come back
    edge_grace_wall_s: float = 10.0  # ... and at least this many wall seconds
    group_parallelism: int = 0  # tasks a group works on at once; 0: a third of its members
    tick_s: float = 0.1  # wall period of batch and deadline checks
    seed: int = 0  # seed of the allocation search


def default_store_path(deployment: str) -> Path:
    """`$LTLSWARM_RUN_DIR/cloud.sqlite`, else `runs/<deployment>/cloud.sqlite` (cwd-relative)."""
    run_dir = os.environ.get("LTLSWARM_RUN_DIR")
    return Path(run_dir) / "cloud.sqlite" if run_dir else Path("runs") / deployment / "cloud.sqlite"


class MissionCloud(CloudActor):
    """The mission cloud (see the module docstring)."""

    def __init__(
        self,
        actor_id: str,
        *,
        config: SwarmConfig,
        clock: SimClock,
        settings: CloudSettings | None = None,
    ) -> None:
        super().__init__(actor_id, config=config, clock=clock)
        if settings is None:  # build_actor(config, id, clock, classes={"cloud": MissionCloud})
            settings = CloudSettings(store_path=default_store_path(config.deployment))
        self.settings = settings
        if settings.domain is None:
            from ltlswarm.planners.subtasks.domain import load_domain

            self.domain = load_domain()
        else:
            self.domain = settings.domain
        self.store: Store | None = None
        self.tasks: dict[str, CloudTask] = {}
        self.missions: dict[str, MissionRun] = {}
        self.known_types: dict[str, str] = {}  # approved abbreviation -> category
        self.precedence: frozenset[tuple[str, str]] = frozenset()  # type level
        self.revisions: dict[str, int] = {}  # group -> plan revision
        self.flow = OperatorFlow(settings.operator_timeouts or None)
        self.requests: dict[str, str] = {}  # operator request id -> abbreviation asked about
        self.pending_since: float | None = None  # mission time the oldest pending task waits
        self.timings: list[ModuleTiming] = []  # every invocation, also published
        self.handler_failures = 0  # messages whose handling raised (logged, not fatal)
        self._mission_seq = 0
        self._request_seq = 0
        self._tick_queued = False
        self._namer: Any = None
        self._fresh_types: set[str] = set()  # approved since the last batch
        self._group_of_robot = {r.robot_id: r.group for r in config.robots}

    # ------------------------------------------------------------------ lifecycle
    async def on_start(self) -> None:
        await super().on_start()
        # subscribe first: what arrives while the store opens waits in the inbox
        self.listen(self.keys.tasks(), TaskInstance)
        self.listen(self.keys.task_status(), TaskStatus)
        self.listen(self.keys.resources(), ResourceReport)
        self.listen(self.keys.missions(), MissionSpec)
        self.listen(self.keys.operator_responses(), OperatorResponse)
        self.store = await asyncio.to_thread(Store, self.settings.store_path)
        await restore(self)
        self.every(self.settings.tick_s, self._queue_tick)

    async def on_stop(self) -> None:
        if self.store is not None:
            await asyncio.to_thread(self.store.close)
            self.store = None

    def _queue_tick(self) -> None:
        if not self._tick_queued and not self._stopping:
            self._tick_queued = True
            self._inbox.put_nowait(self._tick)  # runs in the actor's order, like a message

    async def _tick(self) -> None:
        self._tick_queued = False
        now = self.now()
        for resolution in self.flow.tick(max(0.0, now)):
            await cloud_intake.apply_resolution(self, resolution)
        await cloud_flow.form_batches(self, now)

    # ------------------------------------------------------------------ messages
    async def on_receive(self, envelope: Envelope) -> Message | None:
        msg = envelope.message
        handlers: dict[type, Callable[..., Any]] = {
            TaskInstance: cloud_intake.on_task_instance,
            TaskStatus: cloud_flow.on_task_status,
            ResourceReport: cloud_intake.on_resource,
            MissionSpec: cloud_intake.on_mission_spec,
            OperatorResponse: cloud_intake.on_operator_response,
        }
        handler = handlers.get(type(msg))
        if handler is not None:
            try:
                await handler(self, msg)
            except (ValueError, KeyError, StoreError) as error:
                # one bad message must not take the cloud down (a restart would not help)
                self.handler_failures += 1
                self.log.error("cloud.message_failed", tag=msg.TAG, key=envelope.key,
                               error=repr(error))
        return await super().on_receive(envelope)

    async def on_member_lost(self, role: str, actor_id: str) -> None:
        if role != "edge":
            return
        group = next((e.group for e in self.config.edges if e.edge_id == actor_id), None)
        if group is None:
            return

        # at least `edge_grace_wall_s` of wall time too: a stalled process is no dead edge
        grace = max(self.settings.edge_grace_s,
                    self.clock.sim_duration(self.settings.edge_grace_wall_s))
        self.after_sim(grace, lambda: self._evacuate_if_still_lost(actor_id, group))

    async def _evacuate_if_still_lost(self, edge_id: str, group: str) -> None:
        if edge_id in self.lost:
            await cloud_flow.evacuate_group(self, group)

    def status_detail(self) -> dict[str, str]:
        detail = super().status_detail()
        states: dict[str, int] = {}
        for task in self.tasks.values():
            states[task.state] = states.get(task.state, 0) + 1
        detail.update({f"tasks.{k}": str(v) for k, v in sorted(states.items())})
        detail["missions"] = str(len(self.missions))
        detail["handler_failures"] = str(self.handler_failures)
        return detail

    # ------------------------------------------------------------------ facilities
    def after_sim(self, sim_seconds: float, work: Callable[[], Awaitable[None]]) -> None:
        """Run `await work()` in the actor's order after `sim_seconds` of mission time."""

        async def later() -> None:
            await asyncio.sleep(self.clock.wall_delay(sim_seconds))
            if not self._stopping:
                self._inbox.put_nowait(work)

        self.spawn(later())

    async def timed(
        self, module: str, trigger: str, work: Callable[..., _T], *args: Any
    ) -> _T:
        """Run `work(*args)` in a worker thread and publish its ModuleTiming."""
        started = time.perf_counter()
        try:
            return await asyncio.to_thread(work, *args)
        finally:
            self.report_timing(module, trigger, time.perf_counter() - started)

    def report_timing(self, module: str, trigger: str, duration_s: float) -> ModuleTiming:
        """Publish one ModuleTiming on metrics/<cloud id> (and keep it in `timings`)."""
        timing = super().report_timing(module, trigger, duration_s)
        self.timings.append(timing)
        return timing

    def raise_event(self, kind: str, subject: str, detail: str, group: str = "") -> AdaptationEvent:
        """Publish an AdaptationEvent (and log it to the store)."""
        event = super().raise_event(kind, subject, detail, group)
        if self.store is not None:
            data = {"subject": subject, "detail": detail}
            self.store.append_event(event.time, kind, self.actor_id, data)
        return event

    def ask_operator(self, group: str, subject: str, abbreviation: str, prompt: str) -> str:
        """Open a new_task_type request (the cloud owns its deadline) and publish it."""
        self._request_seq += 1
        request_id = f"{self.actor_id}.ntt.{self._request_seq}.{int(time.time() * 1000) % 10**9}"
        now = max(0.0, self.now())
        opened = self.flow.open(request_id, "new_task_type", group, now, {"type": abbreviation})
        self.requests[request_id] = abbreviation
        self.publish(
            self.keys.operator_requests(group),
            OperatorRequest(
                request_id=request_id,
                group_id=group,
                kind="new_task_type",
                prompt=prompt,
                subject=subject,
                time=now,
                options=opened.options,
                deadline=opened.deadline,
            ),
        )
        return request_id

    def publish_status(self, task: CloudTask, state: str, detail: str) -> None:
        """Put a TaskStatus for `task` on its group's key (withdrawals, failures)."""
        group = task.group or task.source_group or self.default_group()
        self.send_to_group(
            group,
            self.keys.task_status(group),
            TaskStatus(
                task_id=task.task_id,
                group_id=group,
                state=state,  # type: ignore[arg-type]
                time=max(0.0, self.now()),
                proposition=task.proposition,
                detail=detail[:2000],
            ),
        )

    def send_to_group(self, group: str, key: str, msg: Message) -> None:
        """Reliably to the group's edge (durable outbox, acknowledged); else a plain put."""
        edge = next((e.edge_id for e in self.config.edges if e.group == group), None)
        if edge is None:
            self.publish(key, msg)
        else:
            self.send(key, msg, to=edge)

    def publish_mission(self, run: MissionRun, detail: str = "") -> None:
        """Put the MissionStatus of one mission."""
        status, distance = run.verdict()
        self.publish(
            self.keys.mission_status(),
            MissionStatus(
                mission_id=run.mission_id,
                status=status,  # type: ignore[arg-type]
                time=max(0.0, self.now()),
                distance=None if distance == float("inf") else distance,
                trace=tuple(run.trace),
                detail=detail[:2000],
            ),
        )

    def publish_plans(self, groups: set[str]) -> None:
        """A new GroupPlan revision for each group in `groups` (all its open tasks)."""
        for group in sorted(groups):
            revision = self.revisions.get(group, 0) + 1
            self.revisions[group] = revision
            planned = plan_tasks(self.tasks.values(), group)
            missions = [self.tasks[p.task_id].mission for p in planned]
            mission_id = next((m for m in reversed(missions) if m), None) or "none"
            self.send_to_group(
                group,
                self.keys.group_plan(group),
                GroupPlan(
                    plan_id=f"{group}.r{revision}",
                    group_id=group,
                    mission_id=mission_id,
                    tasks=planned,
                    issued_at=max(0.0, self.now()),
                    revision=revision,
                ),
            )
            if self.store is not None:
                self.store.put_meta(f"plan_revision:{group}", revision)

    def default_group(self) -> str:
        """The first configured group (for messages about tasks of no group)."""
        return self.config.edges[0].group if self.config.edges else "none"

    def group_of_robot(self, robot_id: str) -> str:
        """The group of a robot id ('' if unknown)."""
        return self._group_of_robot.get(robot_id, "")

    def group_views(self, now: float, exclude: set[str] | None = None) -> list[Group]:
        """Live groups: edge alive, skills of members not lost.

        A group starts from its base; it is free once its backlog (tasks allocated but not
        started) is worked off with `group_parallelism` tasks at a time; its speed is its
        slowest member's (the ground robots most tasks need). Its `skill_ready` comes from
        the edge's latest GroupStatus: for each skill, when the first live member having it
        is free of the work the edge has dispatched and planned (`skill_ready_of`).
        """
        views = []
        for edge in self.config.edges:
            if edge.edge_id in self.lost or edge.group in (exclude or set()):
                continue
            members = [r for r in self.config.members(edge.group) if r.robot_id not in self.lost]
            skills: set[str] = set()
            for robot in members:
                robot_type = self.domain.robot_types.get(robot.robot_type)
                if robot_type is not None:
                    skills |= set(robot_type.skills)
            if not members or not skills:
                continue
            base = self.settings.group_bases.get(edge.group)
            if base is None:
                base = (
                    sum(r.position[0] for r in members) / len(members),
                    sum(r.position[1] for r in members) / len(members),
                )
            backlog = sum(
                t.duration for t in self.tasks.values()
                if t.group == edge.group and t.state in ("allocated", "scheduled")
            )
            parallel = self.settings.group_parallelism or max(1, len(members) // 3)
            free_at = max(0.0, now) + backlog / parallel
            where = (float(base[0]), float(base[1]))
            speed = max(min(r.speed for r in members), MIN_SPEED)
            ready = self.skill_ready_of(edge.group, members, now)
            views.append(Group(edge.group, frozenset(skills), where, speed, free_at, ready))
        return views

    def skill_ready_of(
        self, group: str, members: Sequence[RobotSpec], now: float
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

    def to_allocate(self, task: CloudTask) -> Task:
        """The allocation view of a task."""
        return Task(
            task.task_id, task.proposition, task.site, task.duration, task.skills, task.task_type
        )

    def next_mission_id(self) -> str:
        """A fresh batch mission id (persisted)."""
        self._mission_seq += 1
        if self.store is not None:
            self.store.put_meta("mission_seq", self._mission_seq)
        return f"m{self._mission_seq}"
