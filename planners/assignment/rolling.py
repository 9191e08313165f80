"""Rolling-horizon dispatch: a pure state machine the edge actor drives with events.

`RollingDispatcher.update(event) -> list[ScheduledSubtask | Recall]` applies one event (a
task arrived, a subtask completed or failed, a robot failed, joined or moved, a resource
changed a subtask's location, or a plain tick; see `rolling_events`), re-solves the
assignment for the current eligibility set and returns the subtasks to send to robots now.
It does no I/O and keeps no clock: every event carries its time. `update` is `begin(event)`
(apply the event; returns the `SolveJob`, immutable, for a worker thread) then
`finish(job.run())` (dispatch what the plan says, checked against the state then), so an
actor never shares the dispatcher with a thread. Five calls change state
without a re-plan (the next event re-plans): `withdraw_task(task, reason)` abandons a
task's pending subtasks (the caller gave it up: done otherwise, cancelled, a false
detection), `relocate_idle(positions)` moves idle robots to where they were last seen,
`set_skills(robot, skills)` changes what a robot offers, `set_priority(task, p)`
re-weighs a task's subtasks, and `release_held(task)` lets a task's held subtasks (added
with `TaskAdded.held`: pending, but kept out of E(t), and so is everything after them)
be planned.

Life of a subtask: pending -> dispatched -> done, or back to pending (failed with retry, or
its robot failed), or abandoned (failed without retry; its scheme is dropped and the task
may use another scheme, whose steps repeating the dropped scheme's done prefix — same skill
and resource, searches excepted — count as done: `credited`). A task is committed to a
scheme once a subtask of it is dispatched.

Each solve sees the eligibility set E(t): pending subtasks of open schemes whose every
predecessor is done, dispatched, or itself in E(t), at most `horizon` of them taken layer by
layer in topological order. Dispatched subtasks stay fixed — their robots keep them — and
enter the instance only as each robot's `available` time and place (its planned end, at
the subtask's site) and as `release` times of their successors. The previous plan is the
warm start (CP-SAT hints). The solve is bounded by `seconds`; the best plan found is used.
`options` go to the solver (e.g. `SolverOptions(weighted_ends_first=True)`); with `aging_s`
a ready subtask's priority in the instance is multiplied by 1 + (time it has been ready) /
`aging_s`.

A planned subtask is dispatched when all its robots are idle, it is the first subtask of
each of them in the new plan, and its predecessors are done or dispatched (a robot may then
travel ahead and wait at the site for its partners and its predecessors). When a subtask
must run again (failure with retry, or one of its robots failed) or never (failure without
retry), its dispatched successors are withdrawn first (`Recall`) and planned anew.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import structlog

from ltlswarm.planners.assignment.instance import (
    MAX_PRIORITY,
    Instance,
    Result,
    Robot,
    ScheduledSubtask,
    Subtask,
    parse_instance,
)
from ltlswarm.planners.assignment.reuse import done_prefix, is_exploration
from ltlswarm.planners.assignment.rolling_events import (
    Decision,
    Event,
    Recall,
    ResourceMoved,
    RobotFailed,
    RobotJoined,
    RollingError,
    SubtaskCompleted,
    SubtaskFailed,
    TaskAdded,
    Tick,
    Withdrawal,
)

log = structlog.get_logger(__name__)

Solver = Callable[..., Result]


def _settings_problem(budget: float, seconds: float, horizon: int, workers: int,
                      aging_s: float | None = None) -> str | None:
    """What is wrong with the dispatcher's settings (None: nothing); nan fails every test."""
    if isinstance(budget, bool) or not isinstance(budget, int | float) or not budget >= 0:
        return f"uncertainty_budget must be a number >= 0, got {budget!r}"
    if isinstance(seconds, bool) or not isinstance(seconds, int | float) or not seconds >= 0:
        return f"seconds must be a number >= 0, got {seconds!r}"
    if isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 1:
        return f"horizon must be an integer >= 1, got {horizon!r}"
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
        return f"workers must be an integer >= 0, got {workers!r}"
    if aging_s is not None and (isinstance(aging_s, bool) or not isinstance(aging_s, int | float)
                                or not aging_s > 0):
        return f"aging_s must be a number > 0 or None, got {aging_s!r}"
    return None


@dataclass(frozen=True)
class SolveJob:
    """One re-plan's solve, over immutable data only (safe in a worker thread)."""

    solve: Solver
    instance: Instance
    seconds: float
    workers: int
    seed: int
    previous: Result | None
    extra: tuple[tuple[str, Any], ...] = ()

    def run(self) -> Result:
        """Solve the instance (warm-started from the previous plan)."""
        return self.solve(self.instance, seconds=self.seconds, workers=self.workers,
                          seed=self.seed, previous=self.previous, **dict(self.extra))


@dataclass
class _Running:
    robots: tuple[str, ...]
    start: float
    end: float


class RollingDispatcher:
    """Event-driven re-planning over one robot group (see the module docstring)."""

    def __init__(self, robots: Iterable[dict[str, Any]], *, uncertainty_budget: float,
                 seconds: float = 0.5, horizon: int = 16, workers: int = 2, seed: int = 0,
                 solver: Solver | None = None, options: Any = None,
                 aging_s: float | None = None) -> None:
        """`options`: passed to the solver (cpsat_model.SolverOptions); `aging_s`: a ready
        subtask's priority grows by its own value every `aging_s` seconds it waits (ready:
        its predecessors are done), so far-away work is not put off for ever."""
        from ltlswarm.planners.assignment.cpsat_model import solve

        problem = _settings_problem(uncertainty_budget, seconds, horizon, workers, aging_s)
        if problem is not None:
            raise RollingError(problem)
        self.options, self.aging_s = options, aging_s
        self.added_at: dict[str, float] = {}  # subtask -> when it was added
        self.done_at: dict[str, float] = {}  # subtask -> when it was done
        self.now = 0.0
        self.budget = uncertainty_budget
        self.seconds, self.horizon, self.workers, self.seed = seconds, horizon, workers, seed
        self._solve = solver or solve
        self.robots: dict[str, Robot] = {}
        self.subtasks: dict[str, Subtask] = {}
        self.state: dict[str, str] = {}  # pending / dispatched / done / abandoned
        self.running: dict[str, _Running] = {}
        self.commitment: dict[str, str] = {}  # task -> scheme
        self.dropped: set[tuple[str, str]] = set()  # (task, scheme) abandoned
        self.held: set[str] = set()  # pending subtasks kept out of E(t) (TaskAdded.held)
        self.work: dict[str, tuple[str, str | None] | None] = {}  # (skill, resource); None: search
        self.credited: dict[str, str] = {}  # subtask -> the done step of a dropped scheme it reuses
        self.plan: Result | None = None
        self.history: list[ScheduledSubtask] = []
        self.withdrawals: list[Withdrawal] = []
        self._recalls: list[Recall] = []
        self._in_update = False  # between begin() and finish()
        for raw in robots:
            self._add_robot(raw)

    # ------------------------------------------------------------------ events
    def update(self, event: Event) -> list[Decision]:
        """Apply `event`, re-plan, and return what to withdraw and what to dispatch now."""
        job = self.begin(event)
        return self.finish(job.run() if job is not None else None)

    def begin(self, event: Event) -> SolveJob | None:
        """The first half of `update`: apply `event` and return the solve it calls for
        (None: nothing is eligible). The job holds only immutable data, so it may run in
        a worker thread while the caller goes on; `finish(job.run())` completes the update.
        Between the two, the caller may withdraw tasks, change skills or priorities: what
        `finish` dispatches is checked against the state then. One update at a time."""
        if self._in_update:
            raise RollingError("an update is already in progress (finish it first)")
        self.now = max(self.now, event.time)
        handler: Callable[[Any], None] = {  # type: ignore[assignment]
            TaskAdded: self._task_added, SubtaskCompleted: self._completed,
            SubtaskFailed: self._failed, RobotFailed: self._robot_failed,
            RobotJoined: lambda e: self._add_robot(e.robot), ResourceMoved: self._moved,
            Tick: lambda e: None,
        }[type(event)]
        handler(event)
        instance = self.instance()  # before the update counts as begun: if this raises,
        self._in_update = True      # the next update is not refused as "in progress"
        if not instance.subtasks:
            return None
        extra = {} if self.options is None else {"options": self.options}
        return SolveJob(self._solve, instance, self.seconds, self.workers, self.seed,
                        self.plan, tuple(extra.items()))

    def finish(self, plan: Result | None) -> list[Decision]:
        """The second half of `update`: take the solve's plan (None: none was needed) and
        return the recalls of the update's event, then what to dispatch now."""
        self._in_update = False
        recalls, self._recalls = self._recalls, []
        if plan is None:
            return list(recalls)
        self.plan = plan
        decisions: list[Decision] = list(self._decisions(plan))
        log.info("assignment.rolling.replanned", time=self.now, eligible=len(plan.schedule),
                 status=plan.status, dispatched=[d.subtask for d in decisions],
                 seconds=round(plan.solve_seconds, 4))
        return [*recalls, *decisions]

    def _task_added(self, event: TaskAdded) -> None:
        parsed = parse_instance({"time": self.now, "robots": [], "subtasks": list(event.subtasks)})
        for s in parsed.subtasks:
            if s.id in self.subtasks:
                raise RollingError(f"subtask {s.id!r} is already known")
        strangers = sorted(set(event.held) - {s.id for s in parsed.subtasks})
        if strangers:
            raise RollingError(f"held subtasks {strangers} are not among the ones added")
        for s, raw in zip(parsed.subtasks, event.subtasks, strict=True):
            self.subtasks[s.id] = s
            self.state[s.id] = "pending"
            self.added_at[s.id] = self.now
            self.work[s.id] = None if is_exploration(raw) else (s.skill, raw.get("resource"))
        self.held.update(event.held)

    def _completed(self, event: SubtaskCompleted) -> None:
        running = self._running(event.subtask)
        site = self.subtasks[event.subtask].location
        for robot_id in running.robots:
            if robot_id in self.robots:
                self.robots[robot_id] = replace(self.robots[robot_id], position=site)
        self.state[event.subtask] = "done"
        self.done_at[event.subtask] = self.now
        subtask = self.subtasks[event.subtask]
        if subtask.task is not None and subtask.scheme is not None \
                and (subtask.task, subtask.scheme) in self.dropped:
            self._credit_alternatives(subtask.task, subtask.scheme)  # it ran on after the drop

    def _failed(self, event: SubtaskFailed) -> None:
        running = self._running(event.subtask)
        subtask = self.subtasks[event.subtask]
        for robot_id in running.robots:
            if robot_id in self.robots:
                self.robots[robot_id] = replace(self.robots[robot_id], position=subtask.location)
        self._recall_dependants(event.subtask)
        if event.retry:
            self.state[event.subtask] = "pending"
            return
        self.state[event.subtask] = "abandoned"
        if subtask.task is not None and subtask.scheme is not None:
            self.dropped.add((subtask.task, subtask.scheme))
            self.commitment.pop(subtask.task, None)
            for other in self.subtasks.values():
                same = (other.task, other.scheme) == (subtask.task, subtask.scheme)
                if same and self.state[other.id] == "pending":
                    self.state[other.id] = "abandoned"
            self._credit_alternatives(subtask.task, subtask.scheme)

    def _credit_alternatives(self, task: str, dropped: str) -> None:
        """The task's other open schemes reuse what the dropped one did: in each, a pending
        step with the (skill, resource) of a done step of the dropped scheme, whose
        predecessors are done too (a done prefix of its DAG), is done. Searches always run
        again (a search is about the resource, not the site); a scheme keeps its last step.
        So a task whose search for a fixed resource timed out is not inspected again by its
        scheme that uses another resource."""
        sources: dict[tuple[str, str | None], list[str]] = {}
        for s in self.subtasks.values():
            key = self.work.get(s.id)
            if (s.task, s.scheme) == (task, dropped) and self.state[s.id] == "done" and key:
                sources.setdefault(key, []).append(s.id)
        others = {s.scheme for s in self.subtasks.values() if s.task == task and s.scheme
                  and s.scheme != dropped and (task, s.scheme) not in self.dropped}
        done = {sid for sid, state in self.state.items() if state == "done"}
        for scheme in sorted(others):
            steps = [s for s in self.subtasks.values() if (s.task, s.scheme) == (task, scheme)]
            pending = [(s.id, self.work.get(s.id), s.after) for s in steps
                       if self.state[s.id] == "pending"]
            credited = done_prefix(pending, sources, limit=len(steps) - 1, already_done=done)
            for sid, source in sorted(credited.items()):
                self.state[sid], self.done_at[sid], self.credited[sid] = "done", self.now, source
                self.held.discard(sid)
            if credited:
                log.info("assignment.rolling.credited", task=task, scheme=scheme,
                         subtasks=sorted(credited))

    def _robot_failed(self, event: RobotFailed) -> None:
        if event.robot not in self.robots:
            raise RollingError(f"unknown robot {event.robot!r}")
        del self.robots[event.robot]
        for subtask_id, running in list(self.running.items()):
            if event.robot in running.robots and subtask_id in self.running:
                del self.running[subtask_id]  # partners are released, the work re-planned
                self.state[subtask_id] = "pending"
                self._recall_dependants(subtask_id)

    def _recall_dependants(self, subtask_id: str) -> None:
        """Dispatched successors (transitively) of a subtask that must run again, or never,
        were planned after its old end: withdraw them and plan them anew."""
        todo = [subtask_id]
        while todo:
            current = todo.pop()
            for other_id, running in list(self.running.items()):
                if current in self.subtasks[other_id].after:
                    del self.running[other_id]
                    self.state[other_id] = "pending"
                    self._recalls.append(Recall(other_id, running.robots))
                    todo.append(other_id)

    def _moved(self, event: ResourceMoved) -> None:
        for subtask_id in event.subtasks:
            if subtask_id not in self.subtasks:
                raise RollingError(f"unknown subtask {subtask_id!r}")
            if self.state[subtask_id] == "pending":
                location = (float(event.location[0]), float(event.location[1]))
                self.subtasks[subtask_id] = replace(self.subtasks[subtask_id], location=location)

    def _add_robot(self, raw: dict[str, Any]) -> None:
        robot = parse_instance({"time": self.now, "robots": [raw], "subtasks": []}).robots[0]
        self.robots[robot.id] = robot

    # ------------------------------------------------------------------ calls without re-plan
    def withdraw_task(self, task_id: str, reason: str, *, time: float | None = None) -> Withdrawal:
        """Abandon every pending subtask of `task_id`, drop all its schemes and its
        commitment: nothing of the task known now is dispatched any more (a running one that
        fails is not run again). Dispatched subtasks stay with their robots (listed as
        `running`; their completions and failures are still taken). Subtasks added later for
        the same task under new schemes are planned as usual (the task starts afresh).
        Withdrawing twice abandons nothing the second time. An unknown task raises
        `RollingError`."""
        mine = [s for s in self.subtasks.values() if s.task == task_id]
        if not mine:
            raise RollingError(f"unknown task {task_id!r} (no subtask of it was added)")
        if time is not None:
            self.now = max(self.now, time)
        abandoned = []
        for spec in mine:
            self.dropped.add((task_id, spec.scheme or ""))
            if self.state[spec.id] == "pending":
                self.state[spec.id] = "abandoned"
                abandoned.append(spec.id)
        self.commitment.pop(task_id, None)
        self.held.difference_update(abandoned)
        running = tuple(s.id for s in mine if s.id in self.running)
        withdrawal = Withdrawal(self.now, task_id, reason, tuple(abandoned), running)
        self.withdrawals.append(withdrawal)
        log.info("assignment.rolling.withdrawn", task=task_id, reason=reason,
                 abandoned=len(abandoned), running=list(running))
        return withdrawal

    def relocate_idle(self, positions: Mapping[str, tuple[float, float]]) -> tuple[str, ...]:
        """Idle robots are at the positions given (last seen); busy robots keep the site of
        their subtask and unknown ids are ignored. Returns the robots moved."""
        busy = {r for running in self.running.values() for r in running.robots}
        moved = []
        for robot_id, where in positions.items():
            robot = self.robots.get(robot_id)
            if robot is None or robot_id in busy:
                continue
            self.robots[robot_id] = replace(robot, position=(float(where[0]), float(where[1])))
            moved.append(robot_id)
        return tuple(moved)

    def set_skills(self, robot_id: str, skills: Iterable[str]) -> None:
        """Robot `robot_id` offers `skills` from now on (its running subtask is kept)."""
        robot = self.robots.get(robot_id)
        if robot is None:
            raise RollingError(f"unknown robot {robot_id!r}")
        self.robots[robot_id] = replace(robot, skills=frozenset(skills))

    def set_priority(self, task_id: str, priority: float) -> tuple[str, ...]:
        """Every known subtask of `task_id` weighs `priority` from the next re-plan on (what
        gets dispatched, and whose work ends first; instance.py). Returns the subtasks
        changed; an unknown task changes nothing, a bad priority raises `RollingError`."""
        if (isinstance(priority, bool) or not isinstance(priority, int | float)
                or not 0.0 <= priority <= MAX_PRIORITY):
            raise RollingError(f"priority must be a number in [0, {MAX_PRIORITY:g}], "
                               f"got {priority!r}")
        changed = []
        for spec in list(self.subtasks.values()):
            if spec.task == task_id and spec.priority != priority:
                self.subtasks[spec.id] = replace(spec, priority=float(priority))
                changed.append(spec.id)
        return tuple(changed)

    def hold(self, task_id: str, subtask_ids: Iterable[str]) -> tuple[str, ...]:
        """Keep these pending subtasks of `task_id` out of E(t) again (the task must wait
        after all); dispatched, done or foreign ones are left alone. Returns those held."""
        mine = sorted(sid for sid in subtask_ids if sid in self.subtasks
                      and self.subtasks[sid].task == task_id
                      and self.state.get(sid) == "pending")
        self.held.update(mine)
        return tuple(mine)

    def release_held(self, task_id: str) -> tuple[str, ...]:
        """The held subtasks of `task_id` join the eligibility set from the next re-plan on
        (the caller re-plans, e.g. with a `Tick`). Returns them, sorted; none: ()."""
        mine = sorted(sid for sid in self.held if self.subtasks[sid].task == task_id)
        self.held.difference_update(mine)
        return tuple(mine)

    def _running(self, subtask_id: str) -> _Running:
        if subtask_id not in self.subtasks:
            raise RollingError(f"unknown subtask {subtask_id!r}")
        if subtask_id not in self.running:
            raise RollingError(f"subtask {subtask_id!r} is not dispatched "
                               f"(it is {self.state[subtask_id]})")
        return self.running.pop(subtask_id)

    # ------------------------------------------------------------------ planning
    def eligible(self) -> list[Subtask]:
        """E(t): open pending subtasks whose predecessors are done, dispatched or in E(t),
        layer by layer in topological order, at most `horizon` of them."""
        candidates = [s for s in self.subtasks.values() if self._open(s)]
        chosen: list[Subtask] = []
        inside: set[str] = set()
        while len(chosen) < self.horizon:
            layer = [s for s in candidates if s.id not in inside and all(
                self.state.get(a) in ("done", "dispatched") or a in inside for a in s.after)]
            if not layer:
                break
            layer = layer[: self.horizon - len(chosen)]
            chosen.extend(layer)
            inside.update(s.id for s in layer)
        return chosen

    def _open(self, s: Subtask) -> bool:
        if self.state[s.id] != "pending" or s.id in self.held:
            return False
        if s.task is None or s.scheme is None:
            return True
        if (s.task, s.scheme) in self.dropped:
            return False
        committed = self.commitment.get(s.task)
        return committed is None or committed == s.scheme

    def instance(self) -> Instance:
        """The assignment instance of the current eligibility set (busy robots fixed)."""
        chosen = self.eligible()
        inside = {s.id for s in chosen}
        robots = []
        for robot in self.robots.values():
            busy = [(r.end, self.subtasks[sid].location) for sid, r in self.running.items()
                    if robot.id in r.robots]
            if busy:
                end, site = max(busy)
                robots.append(replace(robot, available=max(self.now, end), position=site))
            else:
                robots.append(replace(robot, available=self.now))
        subtasks = []
        for s in chosen:
            ends = [self.running[a].end for a in s.after if a in self.running]
            subtasks.append(replace(
                s, after=tuple(a for a in s.after if a in inside),
                release=max([s.release, self.now, *ends]), priority=self._aged(s),
            ))
        return Instance(self.now, tuple(robots), tuple(subtasks), self.budget)

    def _aged(self, s: Subtask) -> float:
        """The priority of `s` in the next instance (grown with its wait; see __init__)."""
        if self.aging_s is None or any(self.state.get(a) != "done" for a in s.after):
            return s.priority
        since = max([self.added_at.get(s.id, self.now),
                     *(self.done_at.get(a, self.now) for a in s.after)])
        return min(MAX_PRIORITY, s.priority * (1.0 + max(0.0, self.now - since) / self.aging_s))

    def _decisions(self, plan: Result) -> list[ScheduledSubtask]:
        claimed: set[str] = {r for running in self.running.values() for r in running.robots}
        decisions: list[ScheduledSubtask] = []
        for entry in sorted(plan.schedule, key=lambda e: (e.start, e.subtask)):
            subtask = self.subtasks.get(entry.subtask)
            if subtask is None or not self._open(subtask) \
                    or not all(r in self.robots for r in entry.robots):
                continue  # withdrawn, dropped or its robot lost while the plan was made
            ready = all(self.state.get(a) in ("done", "dispatched") for a in subtask.after)
            free = not claimed.intersection(entry.robots)
            claimed.update(entry.robots)
            if ready and free:
                decisions.append(self._dispatch(entry.subtask, entry.robots, entry.start,
                                                entry.end))
        return decisions

    def _dispatch(self, subtask_id: str, robots: Sequence[str], start: float,
                  end: float) -> ScheduledSubtask:
        subtask = self.subtasks[subtask_id]
        self.state[subtask_id] = "dispatched"
        self.running[subtask_id] = _Running(tuple(robots), start, end)
        if subtask.task is not None and subtask.scheme is not None:
            self.commitment[subtask.task] = subtask.scheme
        decision = ScheduledSubtask(subtask_id, tuple(robots), start, end)
        self.history.append(decision)
        return decision

    def committed_until(self) -> dict[str, float]:
        """Per robot: when its dispatched work and its entries in the latest plan end (`now`
        when it has none). Held subtasks and work beyond the horizon are not counted."""
        until = dict.fromkeys(self.robots, self.now)
        planned = [] if self.plan is None else [
            (e.robots, e.end) for e in self.plan.schedule if self.state.get(e.subtask) == "pending"]
        for robots, end in [*((r.robots, r.end) for r in self.running.values()), *planned]:
            for robot in robots:
                if robot in until:
                    until[robot] = max(until[robot], end)
        return until

    def blocked(self) -> dict[str, str]:
        """Pending subtasks that cannot run, and why (abandoned or unknown predecessors)."""
        reasons: dict[str, str] = {}
        for s in self.subtasks.values():
            if self.state[s.id] != "pending":
                continue
            unknown = [a for a in s.after if a not in self.state]
            dead = [a for a in s.after if self.state.get(a) == "abandoned" or a in reasons]
            if unknown:
                reasons[s.id] = f"waits for unknown subtask(s) {', '.join(unknown)}"
            elif dead:
                reasons[s.id] = f"depends on {dead[0]}, which was abandoned"
        return reasons
