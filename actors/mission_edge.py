"""The mission edge: context analysis, subtask generation and assignment for one group.

`MissionEdge` extends `EdgeActor` (group status, liveliness, robot_failure events):

- member `Observation`s -> `ContextAnalyzer` (dedupe, task vs resource); confidence below
  the threshold -> operator `low_confidence_detection` (default confirm); a confirmed task
  -> `TaskInstance` on cloud/tasks (task id = the world feature id, proposition
  `<abbr>_<n>`); a resource -> `ResourceReport` + `new_resource_type` (first of its type:
  waiting tasks get their schemes regenerated) / `new_resource_instance` (pending
  explorations for it go straight there, the dispatcher re-solves);
- `GroupPlan` -> per new task `TaskStatus assigned` (a task's `blocks`, the tasks waiting
  for it, is its subtasks' priority in the assignment); once every task in its `after` is
  completed (any group's task_status) -> `generating`: schemes by the `SchemeGenerator`
  (off-loop), operator `scheme_confirmation` (default: the top scheme), the scheme's
  subtasks into the `RollingDispatcher` (CP-SAT in a worker thread) -> `scheduled`;
- dispatcher decisions -> `Dispatch` per robot (partners listed) -> `running`;
- `Progress` -> dispatcher (completed / failed with retry) -> `completed` when every
  subtask of the scheme is done; exploration failures -> `exploration_timeout` event +
  operator `exploration_failure` (default: backup scheme); a lost member -> dispatcher
  re-assigns; a task no alive robots can staff -> `escalated` (missing skills) after
  operator `infeasible_assignment` (default: escalate).

Every module invocation is published as `ModuleTiming` (context_analysis, detection,
subtask_generation, subtask_assignment) and counted in `self.modules.counts`.
"""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import Coroutine, Mapping
from dataclasses import replace
from typing import Any

from ltlswarm.actors.base import Envelope
from ltlswarm.actors.context import ContextAnalyzer, Finding, proposition_for
from ltlswarm.actors.edge import EdgeActor
from ltlswarm.actors.edge_parts import EdgeTask, ModuleClock, OperatorDesk
from ltlswarm.actors.edge_policy import RESERVED, EdgePolicy
from ltlswarm.actors.edge_progress import EdgeProgress
from ltlswarm.actors.scheme_to_subtasks import (
    acting_steps,
    generation_context,
    rank_schemes,
    scheme_subtasks,
    subtask_message,
    without_done_steps,
)
from ltlswarm.actors.swarm_config import EdgeSpec, SwarmConfig
from ltlswarm.planners.assignment import rolling
from ltlswarm.planners.assignment.cpsat_model import SolverOptions
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.messages import (
    Dispatch,
    GroupPlan,
    OperatorRequest,
    OperatorResponse,
    Position,
    Progress,
    TaskInstance,
)
from ltlswarm.protocols.mission import ResourceReport, TaskStatus
from ltlswarm.protocols.schema import Message
from ltlswarm.protocols.telemetry import Observation


class MissionEdge(EdgePolicy, EdgeProgress, EdgeActor):
    """The edge of one group in the running mission (see module docstring)."""

    def __init__(
        self,
        spec: EdgeSpec,
        *,
        config: SwarmConfig,
        clock: SimClock,
        domain: Any,
        generator: Any,
        robot_types: Mapping[str, str],
        operator_timeouts: Mapping[str, float] | None = None,
        confidence_threshold: float = 0.7,
        control_radius_m: float = 150.0,
        uncertainty_budget: float = 1000.0,
        solver_seconds: float = 0.2,
        horizon: int = 16,
        dispatch_objective: str = "makespan",
        dispatch_aging_s: float | None = None,
        resource_reach_m: float = math.inf,
        reserved_skills: Mapping[str, tuple[str, ...]] | None = None,
        tick_s: float = 1.0,
    ) -> None:
        super().__init__(spec, config=config, clock=clock)
        self.domain, self.generator = domain, generator
        self.robot_types = {r: robot_types[r] for r in self.member_ids if r in robot_types}
        self.control_radius_m = control_radius_m
        self.resource_reach_m = resource_reach_m
        self.reserved_skills = dict(RESERVED if reserved_skills is None else reserved_skills)
        self.analyzer = ContextAnalyzer(domain, threshold=confidence_threshold)
        self.desk = OperatorDesk(operator_timeouts, self.group, self.actor_id)
        self.modules = ModuleClock(self._publish_timing)
        if dispatch_objective not in ("weighted_ends", "makespan"):
            raise ValueError(f"dispatch_objective must be weighted_ends or makespan, "
                             f"got {dispatch_objective!r}")
        self.dispatcher = rolling.RollingDispatcher(
            [], uncertainty_budget=uncertainty_budget, seconds=solver_seconds, horizon=horizon,
            options=SolverOptions(weighted_ends_first=dispatch_objective == "weighted_ends"),
            aging_s=dispatch_aging_s,
        )
        self.tick_s = tick_s
        self.tasks: dict[str, EdgeTask] = {}
        self.instances: dict[str, TaskInstance] = {}  # every task instance heard
        self.task_states: dict[str, str] = {}  # task id -> latest state from any group
        self.sent: dict[str, tuple[str, str]] = {}  # dispatch id -> (subtask, robot)
        self.round: dict[str, set[str]] = {}  # running subtask -> robots not yet done
        self.published: set[str] = set()  # task ids sent to the cloud
        self.world_done: set[str] = set()  # tasks a robot's action completed in the world
        self.task_groups: dict[str, tuple[str, str]] = {}  # task -> (group, state), all groups
        self._lock = asyncio.Lock()
        self._busy_until: dict[str, float] = {}  # robot -> end of its work (after each update)
        self._dispatch_seq = 0
        self._last_replan = -math.inf

    # ------------------------------------------------------------------ wiring
    async def on_start(self) -> None:
        await super().on_start()
        keys = self.keys
        self.listen(keys.robot_observation(), Observation)
        self.listen(keys.robot_progress(), Progress)
        self.listen(keys.group_plan(self.group), GroupPlan)
        self.listen(keys.tasks(), TaskInstance)
        self.listen(keys.task_status(), TaskStatus)
        self.listen(keys.resources(), ResourceReport)
        self.listen(keys.operator_responses(self.group), OperatorResponse)
        self.every(self.clock.wall_delay(self.tick_s), self._tick)

    async def on_receive(self, envelope: Envelope) -> Message | None:
        msg = envelope.message
        if isinstance(msg, Observation):
            if msg.robot_id in self.member_ids and self.keys.robot_of(envelope.key) == msg.robot_id:
                await self.on_observation(msg)
        elif isinstance(msg, Progress):
            if msg.robot_id in self.member_ids:
                await self.on_progress(msg)
        elif isinstance(msg, GroupPlan):
            if msg.group_id == self.group:
                self.on_plan(msg)
        elif isinstance(msg, TaskInstance):
            self.instances.setdefault(msg.task_id, msg)
        elif isinstance(msg, TaskStatus):
            self.on_task_status(msg)
        elif isinstance(msg, ResourceReport):
            if msg.group_id != self.group and msg.available:
                xy = (msg.position.x, msg.position.y)
                self.analyzer.add_resource(msg.resource_id, msg.resource_type, xy)
        elif isinstance(msg, OperatorResponse):
            note = self.desk.answer(
                msg.request_id, msg.decision, msg.choice, _edit_value(msg), self.now()
            )
            self.log.info("edge.operator_answer", request=msg.request_id, note=note)
        else:
            return await super().on_receive(envelope)
        return None

    def job(self, work: Coroutine[Any, Any, Any], what: str) -> None:
        """Run `work` in the background; an error is logged, never crashes the edge."""

        async def guarded() -> None:
            try:
                await work
            except asyncio.CancelledError:
                raise
            except Exception:
                self.log.exception("edge.job_failed", job=what)

        self.spawn(guarded())

    async def _tick(self) -> None:
        now = max(0.0, self.now())
        self.desk.tick(now)
        idle = set(self.dispatcher.robots) - {
            r for run in self.dispatcher.running.values() for r in run.robots
        }
        if idle and self.dispatcher.eligible() and now - self._last_replan >= 10.0:
            await self.assign(rolling.Tick(now), "tick")

    # ------------------------------------------------------------------ observations
    async def on_observation(self, obs: Observation) -> None:
        """Context analysis of one member observation."""
        started = time.perf_counter()
        finding = self.analyzer.analyse(obs)
        if finding.kind == "duplicate":
            return
        self.modules.record("context_analysis", time.perf_counter() - started, "observation")
        await self.on_finding(finding)

    async def on_finding(self, finding: Finding) -> None:
        """Act on what context analysis concluded."""
        if finding.kind == "ask":
            self.job(self._ask_detection(finding), "low_confidence_detection")
        elif finding.kind == "task":
            self._publish_task(finding)
        elif finding.kind in ("new_resource_type", "new_resource_instance"):
            await self._on_resource(finding)

    async def _ask_detection(self, finding: Finding) -> None:
        payload = {
            "feature_id": finding.feature_id,
            "type_guess": finding.feature_type,
            "confidence": finding.confidence,
            "robot_id": finding.robot_id,
        }
        prompt = (
            f"low confidence detection of feature {finding.feature_id}: "
            f"type={finding.feature_type} confidence={finding.confidence:.2f} "
            f"by {finding.robot_id} at ({finding.position[0]:.0f}, {finding.position[1]:.0f})"
        )
        resolution = await self.ask("low_confidence_detection", finding.feature_id, prompt, payload)
        started = time.perf_counter()
        value = resolution.value if isinstance(resolution.value, str) else None
        try:
            resolved = self.analyzer.resolve(finding.feature_id, resolution.choice, value)
        except KeyError:
            return  # settled meanwhile by a confident sighting
        self.modules.record("context_analysis", time.perf_counter() - started, "operator")
        await self.on_finding(resolved)

    def _publish_task(self, finding: Finding) -> None:
        if finding.feature_id in self.instances or finding.feature_id in self.published:
            return  # another group (or we) reported it already: the cloud has it
        started = time.perf_counter()
        feature_type = finding.feature_type
        spec = self.domain.feature_types[feature_type]
        instance = TaskInstance(
            task_id=finding.feature_id,
            task_type=feature_type,
            category=spec.category or "other",
            site=f"{self.group}_area",
            position=Position(x=finding.position[0], y=finding.position[1]),
            proposition=proposition_for(self.domain, feature_type, finding.feature_id),
            detected_by=finding.robot_id,
            detected_at=max(0.0, finding.time),
            confidence=finding.confidence,
            attributes={"feature_id": finding.feature_id, "group": self.group},
        )
        self.instances.setdefault(instance.task_id, instance)
        self.published.add(instance.task_id)
        self.send(self.keys.tasks(), instance, to=self.config.cloud_id)
        self.modules.record("detection", time.perf_counter() - started, "observation")

    async def _on_resource(self, finding: Finding) -> None:
        kind = finding.kind
        self.publish(
            self.keys.resources(self.group),
            ResourceReport(
                resource_id=finding.feature_id,
                resource_type=finding.feature_type,
                position=Position(x=finding.position[0], y=finding.position[1]),
                group_id=self.group,
                reported_by=finding.robot_id,
                time=max(0.0, self.now()),
                confidence=finding.confidence,
            ),
        )
        self._event(kind, finding.feature_id, f"{finding.feature_type} seen by {finding.robot_id}")
        if kind == "new_resource_type":
            for task in self.tasks.values():
                if (task.open and (task.released or task.staged)
                        and self._waiting_on(task, finding.feature_type)):
                    self.job(self.generate(task, "new_resource_type"), "regenerate")
        else:
            waiting = [
                sid
                for sid, spec in self.dispatcher.subtasks.items()
                if self.dispatcher.state[sid] == "pending"
                and spec.skill.endswith("exploration")
                and self._resource_of(sid) == finding.feature_type
            ]
            if waiting:
                event = rolling.ResourceMoved(
                    max(0.0, self.now()), tuple(waiting), finding.position
                )
                await self.assign(event, "new_resource_instance")

    # ------------------------------------------------------------------ plans
    def on_plan(self, plan: GroupPlan) -> None:
        """A new revision of our group's plan."""
        listed = {planned.task_id for planned in plan.tasks}
        for planned in plan.tasks:
            task = self.tasks.get(planned.task_id)
            if task is None:
                task = self._new_task(planned.task_id, planned.proposition)
                if task is None:
                    continue
                self.tasks[task.task_id] = task
                self.status(task, "assigned", f"plan {plan.plan_id} rev {plan.revision}")
            if not task.released:
                task.after = tuple(planned.after)
            task.tried = tuple(planned.tried)
            if task.blocks != planned.blocks:
                task.blocks = planned.blocks
                if self.dispatcher.set_priority(task.task_id, task.priority):
                    self.log.info("edge.task_priority", task=task.task_id, priority=task.priority)
        for task in self.tasks.values():
            if task.open and task.task_id not in listed:
                task.state = "cancelled"  # withdrawn by the cloud (re-allocated, violation)
                self._withdraw(task)
        self._release_ready()

    def _new_task(self, task_id: str, proposition: str) -> EdgeTask | None:
        instance = self.instances.get(task_id)
        if instance is None:
            self.log.warning("edge.unknown_task", task_id=task_id)
            return None
        task_type = self.domain.canonical_feature(instance.task_type) or instance.task_type
        if task_type not in self.domain.feature_types:
            self.log.warning("edge.unknown_task_type", task_id=task_id, type=task_type)
            return None
        return EdgeTask(
            task_id,
            task_type,
            proposition or instance.proposition,
            (instance.position.x, instance.position.y),
        )

    def on_task_status(self, status: TaskStatus) -> None:
        """Any group's task status: precedence bookkeeping; the cloud may cancel ours."""
        self.task_states[status.task_id] = status.state
        if status.state not in ("escalated", "cancelled") or (
            self.task_groups.get(status.task_id, ("", ""))[0] == status.group_id
        ):
            self.task_groups[status.task_id] = (status.group_id, status.state)
        task = self.tasks.get(status.task_id)
        if status.state == "cancelled" and task is not None and task.open:
            task.state = "cancelled"
            self._withdraw(task)
        if status.state == "completed":
            self._release_ready()

    def _release_ready(self) -> None:
        """Tasks whose `after` are all completed are released: generated, or (staged ones)
        their held acting steps planned. A task still waiting is staged: generated now, its
        observing prefix may run (`acting_steps`), the rest is held."""
        for task in self.tasks.values():
            if not task.open or task.released:
                continue
            if all(self.task_states.get(dep) == "completed" for dep in task.after):
                task.released = True
                if not task.staged:
                    self.job(self.generate(task, "group_plan"), f"generate {task.task_id}")
                    continue
                held = self.dispatcher.release_held(task.task_id)
                self.log.info("edge.task_released", task=task.task_id, held=len(held))
                if any(self.dispatcher.state.get(sid) in ("dispatched", "done")
                       for sid in task.steps) and task.state == "scheduled":
                    self.status(task, "running", "predecessors done; preparation under way")
                if held:
                    self.job(self.assign(rolling.Tick(max(0.0, self.now())), "group_plan"),
                             f"release {task.task_id}")
            elif not task.staged and self.domain.preparatory_skills:
                task.staged = True
                self.job(self.generate(task, "group_plan"), f"stage {task.task_id}")

    # ------------------------------------------------------------------ generation
    def group_profile(self) -> Any:
        """The alive members as a planner group profile."""
        from ltlswarm.planners.subtasks import GroupProfile, RobotProfile

        robots = tuple(
            RobotProfile(r, t, frozenset(self.domain.robot_types[t].skills))
            for r, t in sorted(self.robot_types.items())
            if r in self.healthy
        )
        return GroupProfile(self.group, robots)

    async def generate(self, task: EdgeTask, trigger: str) -> None:
        """Generate and confirm schemes for `task`, then hand them to the dispatcher."""
        from ltlswarm.planners.subtasks import TaskRequest

        if trigger == "group_plan" and (handoff := self.overload(task))[0]:
            await self.infeasible(task, handoff[0], (), prefer=handoff[1])
            if not task.open:
                return
        task.generation_round += 1
        current = task.generation_round
        self.status(task, "generating", trigger)
        context = generation_context(
            self.analyzer.resources,
            task.position,
            self.domain,
            self.control_radius_m,
            self._blocked(task),
            self.resource_reach_m if not task.unavailable else math.inf,
        )
        request = TaskRequest(
            task.task_id,
            task.task_type.replace("_", " "),
            task_type=task.task_type,
            location=task.position,
        )
        started = time.perf_counter()
        result = await self.generator.generate_async(request, self.group_profile(), context)
        self.modules.record("subtask_generation", time.perf_counter() - started, trigger)
        if current != task.generation_round or not task.open:
            return  # a newer generation superseded this one
        if task.scheme_index >= 0 and self._committed(task):
            return  # already executing a scheme
        if not result.schemes:
            await self.infeasible(task, "no feasible scheme: " + _event_text(result))
            return
        ranked = rank_schemes(result.schemes, self.group_profile())
        options = [s.scheme_id for s in ranked]
        answer = await self.ask(
            "scheme_confirmation",
            task.task_id,
            f"task {task.task_id} ({task.task_type}): schemes {options}; top {options[0]}",
            {"task_id": task.task_id, "schemes": options},
        )
        if answer.choice == "reject":
            self.status(task, "failed", "the operator rejected the schemes")
            task.state = "failed"
            return
        if answer.choice == "choose" and answer.value in options:
            ranked = [ranked[options.index(answer.value)]]  # the operator's pick only
        if current != task.generation_round or not task.open:
            return
        task.schemes, task.scheme_index = ranked, -1
        await self.next_scheme(task, trigger)

    async def next_scheme(self, task: EdgeTask, trigger: str) -> None:
        """Offer the task's usable schemes to the dispatcher as alternatives (it picks one,
        and falls back to another when one is abandoned); regenerate or give up if none."""
        blocked = self._blocked(task)
        usable = [
            scheme
            for scheme in task.schemes
            if not any(
                step.resource in blocked
                or (step.kind == "exploration" and step.resource in task.unavailable)
                for step in scheme.steps
            )
        ]
        if usable and not any(step.kind == "exploration" for step in usable[0].steps):
            usable = usable[:1]  # the top scheme needs no search: keep scarce robots free
        if not usable:
            if task.unavailable and task.generation_round < 3:
                await self.generate(task, trigger)
                return
            self.status(task, "failed", f"no scheme left ({sorted(task.unavailable)} missing)")
            task.state = "failed"
            return
        subtasks: list[dict[str, Any]] = []
        for scheme in usable:
            scheme_id = f"{scheme.scheme_id}r{task.generation_round}"
            if scheme_id in task.scheme_ids:
                scheme_id = f"{scheme_id}x{len(task.scheme_ids)}"
            task.scheme_ids.append(scheme_id)
            subtasks += scheme_subtasks(_renamed(scheme, scheme_id), task.task_id, task.position)
        done = [
            (skill, resource)
            for sid, (skill, resource, kind) in task.steps.items()
            if kind != "exploration" and self.dispatcher.state.get(sid) == "done"
            and sid not in self.dispatcher.credited  # done once, not twice
        ]
        subtasks, kept_done = without_done_steps(subtasks, done)
        if kept_done:
            self.log.info("edge.scheme_keeps_done_steps", task=task.task_id, left_out=kept_done)
        for spec in subtasks:
            spec["priority"] = task.priority
            task.steps[spec["id"]] = (spec["skill"], spec.get("resource"), spec.get("kind", ""))
        task.scheme_index = 0
        held = () if task.released else acting_steps(subtasks, self.domain.preparatory_skills)
        detail = f"schemes {task.scheme_ids[-len(usable) :]}"
        self.status(task, "scheduled", detail + (f"; {len(held)} steps wait" if held else ""))
        added = rolling.TaskAdded(max(0.0, self.now()), tuple(subtasks), held)
        await self.assign(added, trigger)

    # ------------------------------------------------------------------ assignment
    async def assign(self, event: Any, trigger: str) -> None:
        """One dispatcher update (CP-SAT off the loop), then send what it decided."""
        async with self._lock:
            self._refresh_positions()
            started = time.perf_counter()
            try:
                decisions = await asyncio.to_thread(self.dispatcher.update, event)
            except rolling.RollingError as error:
                self.log.warning("edge.dispatcher_refused", error=str(error), trigger=trigger)
                return
            finally:
                self._last_replan = max(0.0, self.now())
                self._busy_until = self.dispatcher.committed_until()
            self.modules.record("subtask_assignment", time.perf_counter() - started, trigger)
        for decision in decisions:
            if isinstance(decision, rolling.Recall):
                self._recall(decision)
            else:
                self._send(decision)

    def _send(self, decision: Any) -> None:
        spec = self.dispatcher.subtasks[decision.subtask]
        raw = {
            "id": spec.id,
            "task": spec.task,
            "skill": spec.skill,
            "robots": len(decision.robots),
            "duration": spec.duration,
            "success": spec.success,
            "location": spec.location,
            "after": spec.after,
            "resource": self._resource_of(spec.id),
            "layer": self._layer_of(spec.id),
        }
        subtask = subtask_message(raw)
        self.round[spec.id] = set(decision.robots)
        for robot in decision.robots:
            self._dispatch_seq += 1
            dispatch_id = f"{self.actor_id}.d{self._dispatch_seq}"
            self.sent[dispatch_id] = (spec.id, robot)
            self.send(
                self.keys.dispatch(self.group, robot),
                Dispatch(
                    dispatch_id=dispatch_id,
                    robot_id=robot,
                    group_id=self.group,
                    subtask=subtask,
                    start_at=max(decision.start, 0.0),
                    partners=tuple(r for r in decision.robots if r != robot),
                    issued_at=max(0.0, self.now()),
                ),
                to=robot,
            )
        task = self.tasks.get(spec.task or "")
        if task is not None and task.state == "scheduled" and task.released:
            self.status(
                task, "running", f"first subtask {spec.id} dispatched", scheme_id=spec.scheme or ""
            )

    # ------------------------------------------------------------------ progress
    # ------------------------------------------------------------------ robots
    async def _evaluate(self, robot_id: str) -> None:
        """Health changes of a member (base class); a newly healthy one joins the dispatcher."""
        await super()._evaluate(robot_id)
        if robot_id in self.healthy and robot_id not in self.dispatcher.robots:
            joined = rolling.RobotJoined(max(0.0, self.now()), self._robot_json(robot_id))
            await self.assign(joined, "robot_joined")
            self._refresh_reservations()

    async def on_member_lost(self, robot_id: str) -> None:
        for subtask_id, waiting in list(self.round.items()):
            running = self.dispatcher.running.get(subtask_id)
            if robot_id in waiting or (running is not None and robot_id in running.robots):
                del self.round[subtask_id]
        self._refresh_reservations()  # a member is gone: reserved robots take what is left
        if robot_id in self.dispatcher.robots:
            await self.assign(rolling.RobotFailed(max(0.0, self.now()), robot_id), "robot_failure")
        for task in list(self.tasks.values()):
            if task.open and task.scheme_index >= 0:
                missing = self._missing_skills(task)
                if missing:
                    self.job(self.infeasible(task, f"{robot_id} lost", missing), "infeasible")

    def member_free_at(self, robot_id: str) -> float | None:
        """The dispatcher's view after its latest update; a robot with nothing left is free
        now (GroupStatus.members[].free_at, read by the cloud's allocation)."""
        if robot_id not in self.dispatcher.robots:
            return None
        return max(self._busy_until.get(robot_id, 0.0), max(0.0, self.now()))

    def expected_busy_s(self, robot_id: str) -> float:
        """The longest subtask dispatched to the member and not reported back yet."""
        specs = self.dispatcher.subtasks
        return max(
            (specs[s].duration for s, r in self.sent.values() if r == robot_id and s in specs),
            default=0.0,
        )

    async def on_member_back(self, robot_id: str) -> None:
        await self.assign(
            rolling.RobotJoined(max(0.0, self.now()), self._robot_json(robot_id)), "robot_recovered"
        )
        self._refresh_reservations()

    async def infeasible(
        self, task: EdgeTask, why: str, missing: tuple[str, ...] = (), prefer: str = ""
    ) -> None:
        """The group cannot do `task`: ask the operator, then escalate (to `prefer`, if the
        cloud agrees), wait or drop."""
        if not missing:
            profile = self.group_profile()
            need = self.domain.feature_types[task.task_type].required_skills
            missing = tuple(sorted({s for s, n in need if profile.capable(s) < n}))
        answer = await self.ask(
            "infeasible_assignment",
            task.task_id,
            f"group {self.group} cannot do {task.task_id}: {why}; missing {list(missing)}",
            {"task_id": task.task_id, "missing_skills": list(missing)},
        )
        if not task.open:
            return
        if answer.choice == "wait":
            return
        state = "escalated" if answer.choice == "escalate" else "failed"
        task.state = state
        self.status(task, state, why, missing_skills=missing, prefer_group=prefer)

    # ------------------------------------------------------------------ helpers
    async def ask(self, kind: str, subject: str, prompt: str, payload: dict[str, Any]) -> Any:
        """Ask the group's operator; returns the answer or the safe default (Resolution)."""
        now = max(0.0, self.now())
        request_id, deadline = self.desk.open(kind, now, payload)
        options = self.desk.flow._entry(request_id).request.options
        self.publish(
            self.keys.operator_requests(self.group),
            OperatorRequest(
                request_id=request_id,
                group_id=self.group,
                kind=kind,  # type: ignore[arg-type]
                prompt=prompt,
                subject=subject,
                time=now,
                options=options,
                deadline=deadline,
            ),
        )
        return await self.desk.wait(request_id)

    def status(
        self,
        task: EdgeTask,
        state: str,
        detail: str = "",
        *,
        scheme_id: str = "",
        missing_skills: tuple[str, ...] = (),
        prefer_group: str = "",
    ) -> None:
        """Publish a TaskStatus of one of our tasks."""
        if task.state not in ("completed", "failed", "escalated") or state == task.state:
            task.state = state
        self.task_states[task.task_id] = state
        self.send(
            self.keys.task_status(self.group),
            TaskStatus(
                task_id=task.task_id,
                group_id=self.group,
                state=state,  # type: ignore[arg-type]
                time=max(0.0, self.now()),
                proposition=task.proposition,
                scheme_id=scheme_id,
                detail=detail[:500],
                missing_skills=missing_skills,
                prefer_group=prefer_group,
                after_done=task.after if state == "running" and task.released else (),
            ),
            to=self.config.cloud_id,
        )

    def _publish_timing(self, module: str, seconds: float, trigger: str) -> None:
        self.report_timing(module, trigger, seconds)

    def status_detail(self) -> dict[str, str]:
        detail = super().status_detail()
        detail.update({f"module.{m}": str(n) for m, n in self.modules.counts.items()})
        detail["tasks"] = str(len(self.tasks))
        return detail


def _renamed(scheme: Any, scheme_id: str) -> Any:
    return replace(scheme, scheme_id=scheme_id)


def _edit_value(response: OperatorResponse) -> Any:
    for key in ("type", "feature_type", "true_type", "scheme", "value"):
        if key in response.edits:
            return response.edits[key]
    return response.comment or None


def _event_text(result: Any) -> str:
    return "; ".join(f"{e.kind}: {e.detail}" for e in result.events if e.kind != "retrieval")[:300]
