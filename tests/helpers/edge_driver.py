"""Drive an `EdgeCore` by hand, without a bus or an event loop (not a test module).

The edge's counterpart of `helpers.core_driver` (any core, sequential jobs, timers): it
adds the edge's inputs, awaitable jobs (scheme generation) and jobs held mid-update.
`EdgeDriver(core)` feeds the core synthetic inputs at a time the test chooses, runs the
jobs the core asks for inline (`Compute.work(*args)`, awaited through `asyncio.run` when
`compute.awaitable`, timed like the shell times them) and keeps every effect it returns,
so a test asserts on what the edge says: the `Send`s (dispatches, task statuses), the
`Publish`es (events, operator requests) and the `Later`s. With `hold_jobs=True` the jobs
wait in `pending` until the test runs them (`run_job`), to look at the core mid-update.
It answers operator requests with their first option when `answer_operator` is set.
"""

from __future__ import annotations

import asyncio
from collections.abc import Iterable
from typing import Any

from ltlswarm.planners.edge.core import EdgeCore
from ltlswarm.planners.effects import Effect, Job, Liveliness, Publish, Received, Send
from ltlswarm.protocols.messages import (
    AdaptationEvent,
    Dispatch,
    DispatchCancel,
    GroupPlan,
    OperatorRequest,
    OperatorResponse,
    PlannedTask,
    Position,
    Progress,
    TaskInstance,
)
from ltlswarm.protocols.mission import TaskStatus
from ltlswarm.protocols.telemetry import RobotState


class EdgeDriver:
    """Inputs in, effects out (see the module docstring)."""

    def __init__(self, core: EdgeCore, *, now: float = 1.0, answer_operator: bool = True,
                 hold_jobs: bool = False) -> None:
        self.core, self.keys, self.now = core, core.keys, now
        self.answer_operator, self.hold_jobs = answer_operator, hold_jobs
        self.effects: list[Effect] = []  # everything the core asked for, in order
        self.pending: list[Job] = []  # jobs not run yet
        self.jobs_run: list[Job] = []
        self.world = StandInWorld(core)  # what a successful report says (tests' choice)
        self._answered: set[str] = set()
        self._planned: list[PlannedTask] = []  # the latest plan revision's tasks
        self._revision = 0

    # ------------------------------------------------------------------ inputs
    def feed(self, event: Any, at: float | None = None) -> list[Effect]:
        """Hand one input to the core (at `at`, or the driver's time); run what follows
        (unless jobs are held). Returns the effects this input caused, follow-ups included."""
        if at is not None:
            self.now = max(self.now, at)
        start = len(self.effects)
        self._take(self.core.handle(event, self.now))
        self.settle()
        return self.effects[start:]

    def join(self, *robots: str) -> None:
        """Members come up: their liveliness token appears and a state sample arrives."""
        for robot_id in robots:
            spec = self.core.roster.robot(robot_id)
            self.feed(Liveliness(self.keys.alive("robot", robot_id), True))
            self.feed(Received(self.keys.robot_state(robot_id), RobotState(
                robot_id=robot_id, group_id=spec.group, robot_type=spec.robot_type,
                position=Position(x=spec.position[0], y=spec.position[1]),
                time=self.now)))

    def lose(self, robot_id: str) -> list[Effect]:
        """A member's liveliness token vanishes."""
        return self.feed(Liveliness(self.keys.alive("robot", robot_id), False))

    def task(self, task_id: str, task_type: str, x: float, y: float,
             after: tuple[str, ...] = ()) -> list[Effect]:
        """The cloud's instance of a task, then a plan revision giving it to the group."""
        instance = TaskInstance(
            task_id=task_id, task_type=task_type, category="other", site="plant",
            position=Position(x=x, y=y), proposition=f"p_{task_id}", detected_by="cloud",
            detected_at=self.now)
        self.feed(Received(self.keys.tasks(), instance))
        planned = [*self._planned, PlannedTask(task_id=task_id, proposition=f"p_{task_id}",
                                               earliest_start=self.now,
                                               expected_end=self.now + 100.0, after=after)]
        return self.plan(planned)

    def plan(self, tasks: Iterable[PlannedTask]) -> list[Effect]:
        """A new revision of the group's plan listing `tasks`."""
        self._planned = list(tasks)
        self._revision += 1
        group = self.core.group
        return self.feed(Received(self.keys.group_plan(group), GroupPlan(
            plan_id=f"plan-{self._revision}", group_id=group, mission_id="m1",
            tasks=tuple(self._planned), issued_at=self.now, revision=self._revision)))

    def report(self, dispatch: Dispatch, state: str = "succeeded", detail: str = "",
               at: float | None = None) -> list[Effect]:
        """The dispatch's robot reports on it."""
        return self.feed(Received(self.keys.robot_progress(dispatch.robot_id), Progress(
            robot_id=dispatch.robot_id, subtask_id=dispatch.subtask.subtask_id,
            task_id=dispatch.subtask.task_id, state=state,  # type: ignore[arg-type]
            fraction=1.0 if state == "succeeded" else 0.0, time=self.now,
            dispatch_id=dispatch.dispatch_id, detail=detail)), at)

    def status_of(self, task_id: str, state: str, group: str = "g9") -> list[Effect]:
        """Another group's task status (`group` holds the task)."""
        return self.feed(Received(self.keys.task_status(group), TaskStatus(
            task_id=task_id, group_id=group, state=state,  # type: ignore[arg-type]
            time=self.now)))

    # ------------------------------------------------------------------ jobs
    def settle(self) -> None:
        """Run jobs and answer the operator until nothing is left to do."""
        while True:
            if self.answer_operator and self._answer_one():
                continue
            if self.pending and not self.hold_jobs:
                self.run_job(self.pending[0])
                continue
            return

    def run_job(self, job: Job) -> list[Effect]:
        """Run one pending job now and give its result back (as the shell would)."""
        self.pending.remove(job)
        self.jobs_run.append(job)
        compute = job.compute
        result, error = None, None
        try:
            result = compute.work(*compute.args)
            if compute.awaitable:
                result = asyncio.run(result)
        except Exception as failure:
            error = failure
        if compute.module:
            self.core.timing(compute.module, compute.trigger, 0.0)
        start = len(self.effects)
        self._take(self.core.job_done(job.job_id, result, error, self.now))
        if not self.hold_jobs:
            self.settle()
        return self.effects[start:]

    def _answer_one(self) -> bool:
        for request in self.of(OperatorRequest):
            if request.request_id not in self._answered:
                self._answered.add(request.request_id)
                self._take(self.core.handle(Received(
                    self.keys.operator_responses(self.core.group), OperatorResponse(
                        request_id=request.request_id, operator_id="tester", decision="accept",
                        time=self.now, choice=request.options[0] if request.options else None)),
                    self.now))
                return True
        return False

    def _take(self, effects: list[Effect]) -> None:
        for effect in effects:
            self.effects.append(effect)
            if isinstance(effect, Job):
                self.pending.append(effect)

    # ------------------------------------------------------------------ what it said
    def of(self, kind: type, effects: Iterable[Effect] | None = None) -> list[Any]:
        """Messages of one type the core sent or published (in `effects`, or all)."""
        chosen = self.effects if effects is None else effects
        return [e.message for e in chosen
                if isinstance(e, Publish | Send) and isinstance(e.message, kind)]

    def dispatches(self, effects: Iterable[Effect] | None = None) -> list[Dispatch]:
        """Dispatches sent (reliably, to their robot)."""
        chosen = self.effects if effects is None else effects
        found = []
        for effect in chosen:
            if isinstance(effect, Send) and isinstance(effect.message, Dispatch):
                assert effect.to == effect.message.robot_id, effect
                found.append(effect.message)
        return found

    def cancels(self) -> list[DispatchCancel]:
        """Orders taken back."""
        return self.of(DispatchCancel)

    def states(self, task_id: str) -> list[str]:
        """The task's statuses the core sent, in order."""
        return [s.state for s in self.of(TaskStatus) if s.task_id == task_id]

    def events(self) -> list[AdaptationEvent]:
        """Adaptation events raised."""
        return self.of(AdaptationEvent)

    def open_dispatches(self) -> list[Dispatch]:
        """Dispatches the core still waits to hear about."""
        sent = self.core.sent
        return [d for d in self.dispatches() if d.dispatch_id in sent]



class StandInWorld:
    """A stand-in world for edge tests: a scheme's task is completed once every step of
    the scheme has been reported done by some robot (in whatever order the fakes answer);
    `says(dispatch)` is the detail of a successful report: `completed` or ''."""

    def __init__(self, core: EdgeCore) -> None:
        self.core = core
        self.done: set[str] = set()

    def says(self, dispatch: Dispatch) -> str:
        dispatcher = self.core.dispatcher
        spec = dispatcher.subtasks.get(dispatch.subtask.subtask_id)
        if spec is None:
            return ""
        self.done.add(spec.id)
        mates = [s.id for s in dispatcher.subtasks.values()
                 if s.task == spec.task and s.scheme == spec.scheme]
        return "completed" if all(m in self.done for m in mates) else ""
