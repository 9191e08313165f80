"""Rolling-horizon dispatcher: whole missions driven by events, checked end to end."""

from __future__ import annotations

import random
from typing import Any

import pytest

from ltlswarm.planners.assignment.checker import check
from ltlswarm.planners.assignment.cpsat_model import solve
from ltlswarm.planners.assignment.generate import realistic_instance
from ltlswarm.planners.assignment.rolling import (
    Recall,
    ResourceMoved,
    RobotFailed,
    RobotJoined,
    RollingError,
    ScheduledSubtask,
    SubtaskCompleted,
    TaskAdded,
    Tick,
)
from ltlswarm.planners.assignment.simulate import run

from helpers.assign_helpers import robot, rolling_dispatcher, subtask


def _trace_is_valid(robots, arrivals, trace, dropped=()) -> None:
    """The executed trace, read as one schedule from time 0, passes the checker."""
    subtasks = []
    for time, batch in arrivals:
        subtasks += [{**s, "release": max(time, s.get("release", 0.0))} for s in batch
                     if s["id"] not in dropped]
    raw = {"time": 0.0, "robots": robots, "subtasks": subtasks, "uncertainty_budget": 100.0}
    executed = [e for e in trace.executed.values() if e.subtask not in dropped]
    schedule = [{"subtask": d.subtask, "robots": list(d.robots), "start": d.start, "end": d.end}
                for d in executed]
    done = {d.subtask for d in executed}
    result = {"status": "feasible", "makespan": max((d.end for d in executed), default=0.0),
              "schedule": schedule,
              "unassigned": [{"subtask": s["id"], "reason": "not run"} for s in subtasks
                             if s["id"] not in done]}
    assert check(raw, result) == []


def _mission(seed: int, tasks: int = 6, robots: int = 6, schemes: int = 2):
    raw = realistic_instance(random.Random(seed), tasks=tasks, robots=robots, steps=4,
                             schemes=schemes)
    batches: dict[int, list[dict[str, Any]]] = {}
    for s in raw["subtasks"]:
        batches.setdefault(int(s["id"][1:].split(".")[0]), []).append(s)
    arrivals = [(40.0 * t, batch) for t, batch in sorted(batches.items())]
    return raw["robots"], arrivals


@pytest.mark.parametrize("seed", range(3))
def test_a_whole_mission_runs_to_the_end_and_the_trace_is_valid(seed: int) -> None:
    """Tasks arrive over time; every task is done with one scheme; the trace is valid."""
    robots, arrivals = _mission(seed)
    dispatcher = rolling_dispatcher(robots)
    trace = run(dispatcher, arrivals)
    _trace_is_valid(robots, arrivals, trace)
    tasks = {s["task"] for _, batch in arrivals for s in batch}
    assert set(dispatcher.commitment) == tasks
    for task, scheme in dispatcher.commitment.items():
        members = [s["id"] for _, b in arrivals for s in b
                   if s["task"] == task and s["scheme"] == scheme]
        assert all(dispatcher.state[m] == "done" for m in members)
    assert not [s for s, state in dispatcher.state.items() if state == "pending"
                and dispatcher._open(dispatcher.subtasks[s])]


def test_robot_failure_reassigns_its_subtask_and_the_robot_gets_nothing_more() -> None:
    """A failed robot's running subtask goes to another capable robot."""
    robots = [robot("a", ["x"], 0, 0), robot("b", ["x"], 5, 0)]
    jobs = [subtask("s1", "x", 10.0, at=(0, 1)), subtask("s2", "x", 10.0, at=(5, 1))]
    dispatcher = rolling_dispatcher(robots)
    first = dispatcher.update(TaskAdded(0.0, tuple(jobs)))
    assert {d.subtask for d in first} == {"s1", "s2"}
    victim = next(d for d in first if d.subtask == "s1").robots[0]
    again = dispatcher.update(RobotFailed(2.0, victim))
    assert again == [] and dispatcher.state["s1"] == "pending"  # the other robot is busy
    other = next(d for d in first if d.subtask == "s2")
    assert isinstance(other, ScheduledSubtask)
    later = dispatcher.update(SubtaskCompleted(other.end, "s2"))
    assert [(d.subtask, d.robots) for d in later] == [("s1", other.robots)]
    assert all(victim not in d.robots for d in dispatcher.history[2:])


def test_robot_failure_recalls_dispatched_successors_and_the_trace_stays_valid() -> None:
    """A successor dispatched behind a subtask whose robot fails is recalled and re-planned."""
    robots = [robot("a", ["x"], 0, 0), robot("b", ["y"], 0, 0), robot("c", ["x"], 9, 0)]
    jobs = [subtask("first", "x", 10.0, at=(1, 0)),
            subtask("then", "y", 2.0, at=(1, 0), after=["first"])]
    dispatcher = rolling_dispatcher(robots)
    decisions = dispatcher.update(TaskAdded(0.0, tuple(jobs)))
    assert {d.subtask for d in decisions} == {"first", "then"}
    doer = next(d for d in decisions if d.subtask == "first").robots[0]
    after_failure = dispatcher.update(RobotFailed(5.0, doer))
    assert Recall("then", ("b",)) in after_failure
    redo = next(d for d in after_failure
                if isinstance(d, ScheduledSubtask) and d.subtask == "first")
    assert doer not in redo.robots and redo.start >= 5.0
    arrivals = [(0.0, jobs)]
    trace = run(rolling_dispatcher(robots), arrivals, interrupts=[(5.0, RobotFailed(5.0, "a"))])
    _trace_is_valid(robots, arrivals, trace)
    assert trace.executed["then"].start >= trace.executed["first"].end


def test_busy_robots_keep_their_subtask_and_become_available_at_its_end() -> None:
    """A new task does not take a running subtask away; the busy robot is planned after."""
    robots = [robot("a", ["x"], 0, 0)]
    dispatcher = rolling_dispatcher(robots)
    (first,) = dispatcher.update(TaskAdded(0.0, (subtask("long", "x", 30.0),)))
    assert dispatcher.update(TaskAdded(5.0, (subtask("short", "x", 1.0),))) == []
    instance = dispatcher.instance()
    assert instance.robots[0].available == pytest.approx(30.0)
    assert [s.id for s in instance.subtasks] == ["short"]
    assert dispatcher.running["long"].robots == first.robots


def test_scheme_failure_switches_the_task_to_its_other_scheme() -> None:
    """An abandoned subtask drops its scheme; the task is completed with the other one."""
    robots = [robot("a", ["x", "y"])]
    jobs = [subtask("a1", "x", 1.0, task="t", scheme="A"),
            subtask("a2", "y", 1.0, task="t", scheme="A", after=["a1"]),
            subtask("b1", "x", 5.0, task="t", scheme="B")]
    dispatcher = rolling_dispatcher(robots)
    trace = run(dispatcher, [(0.0, jobs)], fails=lambda d: d.subtask == "a1", retry=False)
    assert trace.failed == ["a1"]
    assert dispatcher.state == {"a1": "abandoned", "a2": "abandoned", "b1": "done"}
    assert dispatcher.commitment == {"t": "B"}


def test_failed_subtask_with_retry_runs_again() -> None:
    """A failure with retry puts the subtask back; it completes on the second attempt."""
    robots = [robot("a", ["x"])]
    dispatcher = rolling_dispatcher(robots)
    attempts: list[str] = []

    def first_fails(decision) -> bool:
        attempts.append(decision.subtask)
        return len(attempts) == 1

    trace = run(dispatcher, [(0.0, [subtask("s", "x", 2.0)])], fails=first_fails)
    assert attempts == ["s", "s"] and dispatcher.state["s"] == "done"
    assert trace.executed["s"].start == pytest.approx(2.0)


def test_resource_moved_changes_where_the_robot_goes() -> None:
    """A closer resource moves the pending subtask; the re-plan uses the new site."""
    robots = [robot("a", ["x"], 0, 0)]
    jobs = [subtask("busy", "x", 10.0), subtask("fetch", "x", 1.0, at=(100, 0), after=["busy"])]
    dispatcher = rolling_dispatcher(robots)
    dispatcher.update(TaskAdded(0.0, tuple(jobs)))
    dispatcher.update(ResourceMoved(1.0, ("fetch",), (5.0, 0.0)))
    (decision,) = dispatcher.update(SubtaskCompleted(10.0, "busy"))
    assert isinstance(decision, ScheduledSubtask) and decision.start == pytest.approx(15.0)


def test_new_robot_joins_and_is_used() -> None:
    """A robot that joins mid-mission gets work at once."""
    dispatcher = rolling_dispatcher([robot("a", ["x"])])
    dispatcher.update(TaskAdded(0.0, (subtask("s1", "x", 50.0), subtask("s2", "x", 50.0))))
    (decision,) = dispatcher.update(RobotJoined(1.0, robot("b", ["x"])))
    assert decision.robots == ("b",)


def test_warm_start_passes_the_previous_plan_to_the_solver() -> None:
    """Every re-plan after the first gets the previous plan as its hint."""
    seen = []

    def spy(instance, **options):
        seen.append(options["previous"])
        return solve(instance, **options)

    dispatcher = rolling_dispatcher([robot("a", ["x"])], solver=spy)
    dispatcher.update(TaskAdded(0.0, (subtask("s1", "x", 5.0), subtask("s2", "x", 5.0))))
    dispatcher.update(Tick(1.0))
    assert seen[0] is None and seen[1] is not None
    assert {e.subtask for e in seen[1].schedule} >= {"s2"}


def test_horizon_caps_the_eligibility_set_by_layers() -> None:
    """At most `horizon` subtasks per solve, predecessors before successors."""
    chain = [subtask(f"c{i}", "x", 1.0, after=[f"c{i - 1}"] if i else []) for i in range(10)]
    dispatcher = rolling_dispatcher([robot("a", ["x"])], horizon=4)
    dispatcher.update(TaskAdded(0.0, tuple(chain)))
    assert [s.id for s in dispatcher.instance().subtasks] == ["c1", "c2", "c3", "c4"]


def test_tight_time_bound_still_dispatches_valid_work() -> None:
    """With a 0.02 s bound per solve a whole mission still completes with a valid trace."""
    robots, arrivals = _mission(11, tasks=5, robots=8)
    dispatcher = rolling_dispatcher(robots, seconds=0.02)
    trace = run(dispatcher, arrivals)
    _trace_is_valid(robots, arrivals, trace)
    assert all(status in ("optimal", "feasible") for _, status, _, _ in trace.solves)


def test_bad_events_are_rejected_with_the_name() -> None:
    """Unknown subtasks or robots, double completion and duplicate ids raise RollingError."""
    dispatcher = rolling_dispatcher([robot("a", ["x"])])
    dispatcher.update(TaskAdded(0.0, (subtask("s", "x", 1.0),)))
    with pytest.raises(RollingError, match="unknown subtask 'nope'"):
        dispatcher.update(SubtaskCompleted(1.0, "nope"))
    with pytest.raises(RollingError, match="unknown robot 'zz'"):
        dispatcher.update(RobotFailed(1.0, "zz"))
    with pytest.raises(RollingError, match="already known"):
        dispatcher.update(TaskAdded(1.0, (subtask("s", "x", 1.0),)))
    dispatcher.update(SubtaskCompleted(1.0, "s"))
    with pytest.raises(RollingError, match="not dispatched"):
        dispatcher.update(SubtaskCompleted(2.0, "s"))


def test_blocked_names_abandoned_and_unknown_predecessors() -> None:
    """Subtasks behind an abandoned or a never-seen predecessor are listed with the reason."""
    from ltlswarm.planners.assignment.rolling import SubtaskFailed

    dispatcher = rolling_dispatcher([robot("a", ["x"])])
    (first,) = dispatcher.update(TaskAdded(0.0, (
        subtask("p", "x", 1.0), subtask("q", "x", 1.0, after=["p"]),
        subtask("w", "x", 1.0, after=["later"]))))
    assert first.subtask == "p"
    assert dispatcher.update(SubtaskFailed(1.0, "p", retry=False)) == []
    assert dispatcher.blocked() == {"q": "depends on p, which was abandoned",
                                    "w": "waits for unknown subtask(s) later"}


@pytest.mark.parametrize(("setting", "value"), [
    ("budget", float("nan")), ("budget", -1.0), ("seconds", float("nan")), ("seconds", -0.5),
    ("horizon", 0), ("workers", -1),
])
def test_bad_settings_are_refused_at_construction(setting: str, value: float) -> None:
    """A NaN or negative budget/time bound, horizon < 1 or workers < 0 raise naming it."""
    name = "uncertainty_budget" if setting == "budget" else setting
    with pytest.raises(RollingError, match=name):
        rolling_dispatcher([robot("a", ["x"])], **{setting: value})


def test_an_update_whose_instance_cannot_be_built_does_not_block_the_next(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """If building the solver's instance raises, the update never began: the next `begin`
    is not refused as "already in progress" and dispatches as usual."""
    dispatcher = rolling_dispatcher([robot("a", ["x"])])
    built = dispatcher.instance

    def broken() -> Any:
        raise ValueError("a bad instance")

    monkeypatch.setattr(dispatcher, "instance", broken)
    with pytest.raises(ValueError, match="bad instance"):
        dispatcher.begin(TaskAdded(0.0, (subtask("s1", "x", 50.0),)))
    monkeypatch.setattr(dispatcher, "instance", built)
    (decision,) = dispatcher.update(Tick(1.0))
    assert decision.subtask == "s1" and decision.robots == ("a",)
