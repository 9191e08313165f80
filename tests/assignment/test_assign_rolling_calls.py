"""Rolling dispatcher calls without a re-plan: `withdraw_task` (against the exhaustive oracle
and the checker), `relocate_idle`, `set_skills`."""

from __future__ import annotations

import random
from typing import Any

import pytest

from ltlswarm.planners.assignment.checker import check
from ltlswarm.planners.assignment.cpsat_model import SolverOptions, solve
from ltlswarm.planners.assignment.exhaustive import solve_exhaustive
from ltlswarm.planners.assignment.generate import realistic_instance, small_instance
from ltlswarm.planners.assignment.instance import TICKS_PER_SECOND, Instance, Result
from ltlswarm.planners.assignment.rolling import (
    RollingDispatcher,
    RollingError,
    ScheduledSubtask,
    SubtaskCompleted,
    SubtaskFailed,
    TaskAdded,
    Tick,
    Withdrawal,
)
from ltlswarm.planners.assignment.simulate import run

from helpers.assign_helpers import dispatched_value, robot, rolling_dispatcher, subtask


def _two_tasks() -> list[dict[str, Any]]:
    return [subtask("a1", "x", 4.0, task="t", scheme="A"),
            subtask("a2", "x", 4.0, task="t", scheme="A", after=["a1"]),
            subtask("b1", "x", 9.0, task="t", scheme="B"),
            subtask("u1", "x", 2.0, task="u", scheme="U", at=(3.0, 0.0))]


def test_withdraw_abandons_pending_subtasks_and_keeps_the_running_one() -> None:
    """Pending subtasks of the task are abandoned and never sent; the running one finishes."""
    dispatcher = rolling_dispatcher([robot("r", ["x"])])
    (first,) = dispatcher.update(TaskAdded(0.0, tuple(_two_tasks())))
    assert first.subtask == "a1"
    withdrawal = dispatcher.withdraw_task("t", "cancelled by the cloud", time=1.0)
    assert withdrawal == Withdrawal(1.0, "t", "cancelled by the cloud", ("a2", "b1"), ("a1",))
    assert dispatcher.withdrawals == [withdrawal]
    assert {("t", "A"), ("t", "B")} <= dispatcher.dropped
    assert [s.id for s in dispatcher.eligible()] == ["u1"]
    (after,) = dispatcher.update(SubtaskCompleted(first.end, "a1"))
    assert isinstance(after, ScheduledSubtask) and after.subtask == "u1"
    dispatcher.update(SubtaskCompleted(after.end, "u1"))
    assert dispatcher.state == {"a1": "done", "a2": "abandoned", "b1": "abandoned", "u1": "done"}
    assert [d.subtask for d in dispatcher.history] == ["a1", "u1"]


def test_a_running_subtask_of_a_withdrawn_task_that_fails_is_not_run_again() -> None:
    """Its failure with retry is taken, but the withdrawn task gets no robot again."""
    dispatcher = rolling_dispatcher([robot("r", ["x"])])
    (first,) = dispatcher.update(TaskAdded(0.0, tuple(_two_tasks())))
    dispatcher.withdraw_task("t", "false detection")
    (other,) = dispatcher.update(SubtaskFailed(2.0, first.subtask, retry=True))
    assert other.subtask == "u1" and dispatcher.commitment == {"u": "U"}
    dispatcher.update(SubtaskCompleted(other.end, "u1"))
    assert [d.subtask for d in dispatcher.history] == ["a1", "u1"] and not dispatcher.running


def test_withdraw_twice_abandons_nothing_more_and_unknown_tasks_are_refused() -> None:
    """A second withdrawal is empty; a task with no subtasks raises RollingError naming it."""
    dispatcher = rolling_dispatcher([robot("r", ["x"])])
    dispatcher.update(TaskAdded(0.0, tuple(_two_tasks())))
    dispatcher.withdraw_task("t", "first")
    again = dispatcher.withdraw_task("t", "second")
    assert again.abandoned == () and again.running == ("a1",)
    with pytest.raises(RollingError, match="unknown task 'nope'"):
        dispatcher.withdraw_task("nope", "typo")
    assert dispatcher.state["u1"] == "pending"


def test_withdraw_does_not_replan_and_a_task_added_again_is_planned() -> None:
    """withdraw_task calls no solver; later subtasks of the same task are dispatched as usual."""
    calls: list[Instance] = []

    def spy(instance: Instance, **options: Any) -> Result:
        calls.append(instance)
        return solve(instance, **options)

    dispatcher = rolling_dispatcher([robot("r", ["x"])], solver=spy)
    dispatcher.update(TaskAdded(0.0, (subtask("t1", "x", 1.0, task="t", scheme="A"),
                                      subtask("t2", "x", 1.0, task="t", scheme="A"))))
    solves = len(calls)
    dispatcher.withdraw_task("t", "done otherwise")
    assert len(calls) == solves
    running = next(iter(dispatcher.running))
    dispatcher.update(SubtaskCompleted(1.0, running))
    (fresh,) = dispatcher.update(TaskAdded(2.0, (subtask("t3", "x", 1.0, task="t", scheme="C"),)))
    assert fresh.subtask == "t3"


def _with_task(seed: int) -> dict[str, Any]:
    """A small random instance (7 subtasks, 3 robots) in which task T has subtasks."""
    rng = random.Random(seed)
    while True:
        raw = small_instance(rng, subtasks=7, robots=3)
        if any(s.get("task") == "T" for s in raw["subtasks"]):
            return raw


def _nothing(instance: Instance, **options: Any) -> Result:
    """A solver that plans nothing (so the first event dispatches nothing)."""
    return Result("infeasible", instance.time, (), ())


class _FirstPlansNothing:
    def __init__(self) -> None:
        self.calls = 0

    def __call__(self, instance: Instance, **options: Any) -> Result:
        self.calls += 1
        return _nothing(instance) if self.calls == 1 else solve(instance, **options)


@pytest.mark.parametrize("seed", range(25))
def test_withdrawing_before_dispatch_is_never_adding_it_and_the_plan_is_optimal(
        seed: int) -> None:
    """Oracle: after withdrawing T the dispatcher solves exactly the instance of a dispatcher
    that never saw T, and its plan has the exhaustive optimum's value and makespan."""
    raw = _with_task(seed)
    kept = [s for s in raw["subtasks"] if s.get("task") != "T"]
    budget = raw["uncertainty_budget"]
    withdrawn = RollingDispatcher(raw["robots"], uncertainty_budget=budget, seconds=10.0,
                                  seed=7, solver=_FirstPlansNothing())
    assert withdrawn.update(TaskAdded(0.0, tuple(raw["subtasks"]))) == []
    withdrawal = withdrawn.withdraw_task("T", "oracle")
    assert set(withdrawal.abandoned) == {s["id"] for s in raw["subtasks"] if s.get("task") == "T"}
    never = RollingDispatcher(raw["robots"], uncertainty_budget=budget, solver=_nothing)
    never.update(TaskAdded(0.0, tuple(kept)))
    assert withdrawn.instance() == never.instance()
    instance_json = withdrawn.instance().to_json()
    withdrawn.update(Tick(0.0))
    plan = withdrawn.plan
    assert plan is not None
    if not instance_json["subtasks"]:
        return
    result = plan.to_json()
    assert check(instance_json, result) == []
    oracle = solve_exhaustive(instance_json)
    assert round((plan.makespan - instance_json["time"]) * TICKS_PER_SECOND) == (
        oracle.makespan_ticks)
    assert dispatched_value(instance_json, {e.subtask for e in plan.schedule}) == oracle.value
    assert {e.subtask for e in plan.schedule}.isdisjoint(withdrawal.abandoned)


@pytest.mark.parametrize("seed", range(3))
def test_missions_with_withdrawals_leave_a_valid_trace(seed: int) -> None:
    """Tasks withdrawn mid-mission: nothing abandoned is ever dispatched, every other task is
    done with one scheme, and the executed rest passes the independent checker."""
    rng = random.Random(seed)
    raw = realistic_instance(rng, tasks=6, robots=6, steps=4, schemes=2)
    batches: dict[int, list[dict[str, Any]]] = {}
    for s in raw["subtasks"]:
        batches.setdefault(int(s["id"][1:].split(".")[0]), []).append(s)
    arrivals = [(40.0 * t, batch) for t, batch in sorted(batches.items())]
    tasks = sorted({s["task"] for s in raw["subtasks"]})
    victims = rng.sample(tasks, 2)
    times = {victims[0]: 0.0, victims[1]: 90.0}
    for task in victims:  # withdraw each after it arrived
        arrived = next(t for t, batch in arrivals if batch[0]["task"] == task)
        times[task] += arrived + 5.0
    dispatcher = rolling_dispatcher(raw["robots"])
    trace = run(dispatcher, arrivals, withdrawals=[(times[t], t) for t in victims])
    assert [w.task for w in trace.withdrawals] == sorted(victims, key=times.__getitem__)
    abandoned = {sid for w in trace.withdrawals for sid in w.abandoned}
    assert abandoned.isdisjoint(d.subtask for d in dispatcher.history)
    for task in set(tasks) - set(victims):
        scheme = dispatcher.commitment[task]
        members = [s["id"] for s in raw["subtasks"] if (s["task"], s["scheme"]) == (task, scheme)]
        assert all(dispatcher.state[m] == "done" for m in members)
    for task in victims:
        states = {dispatcher.state[s["id"]] for s in raw["subtasks"] if s["task"] == task}
        assert states <= {"done", "abandoned"}
    rest = [s for s in raw["subtasks"] if s["task"] not in victims]
    released = {s["id"]: t for t, batch in arrivals for s in batch}
    instance_json = {"time": 0.0, "robots": raw["robots"], "uncertainty_budget": 100.0,
                     "subtasks": [{**s, "release": max(released[s["id"]], s.get("release", 0.0))}
                                  for s in rest]}
    executed = [e for e in trace.executed.values() if e.subtask in {s["id"] for s in rest}]
    result = {"status": "feasible", "makespan": max((e.end for e in executed), default=0.0),
              "schedule": [{"subtask": e.subtask, "robots": list(e.robots), "start": e.start,
                            "end": e.end} for e in executed],
              "unassigned": [{"subtask": s["id"], "reason": "not run"} for s in rest
                             if s["id"] not in {e.subtask for e in executed}]}
    assert check(instance_json, result) == []


def test_relocate_idle_moves_idle_robots_only_and_ignores_unknown_ids() -> None:
    """An idle robot takes the position given; a busy one keeps its subtask's site."""
    dispatcher = rolling_dispatcher([robot("busy", ["x"]), robot("idle", ["y"])])
    dispatcher.update(TaskAdded(0.0, (subtask("s", "x", 50.0, at=(10.0, 0.0)),)))
    moved = dispatcher.relocate_idle({"busy": (7, 7), "idle": (3, 4), "ghost": (1, 1)})
    assert moved == ("idle",)
    assert dispatcher.robots["idle"].position == (3.0, 4.0)
    assert dispatcher.robots["busy"].position == (0.0, 0.0)
    assert "ghost" not in dispatcher.robots


def test_set_skills_changes_what_the_next_plan_may_use() -> None:
    """A robot offered a new skill gets that work at the next event; unknown robots raise."""
    dispatcher = rolling_dispatcher([robot("r", ["x"])])
    assert dispatcher.update(TaskAdded(0.0, (subtask("s", "y", 1.0),))) == []
    dispatcher.set_skills("r", ["x", "y"])
    (decision,) = dispatcher.update(Tick(1.0))
    assert decision.subtask == "s" and decision.robots == ("r",)
    with pytest.raises(RollingError, match="unknown robot 'zz'"):
        dispatcher.set_skills("zz", ["x"])


def test_set_priority_reweighs_a_task_and_refuses_bad_values() -> None:
    """The task's subtasks take the priority; other tasks and unknown ids are untouched."""
    dispatcher = rolling_dispatcher([robot("r", ["z"])])
    dispatcher.update(TaskAdded(0.0, tuple(_two_tasks())))
    assert set(dispatcher.set_priority("t", 4.0)) == {"a1", "a2", "b1"}
    assert {s.id: s.priority for s in dispatcher.subtasks.values()} == {
        "a1": 4.0, "a2": 4.0, "b1": 4.0, "u1": 1.0}
    assert dispatcher.set_priority("t", 4.0) == ()  # nothing changes the second time
    assert dispatcher.set_priority("ghost", 2.0) == ()
    for bad in (-1.0, float("nan"), True, 1e9):
        with pytest.raises(RollingError, match="priority must be a number"):
            dispatcher.set_priority("t", bad)


def test_held_subtasks_and_what_follows_them_wait_for_release() -> None:
    """A held subtask is never dispatched, nor what comes after it; the unheld prefix runs;
    after `release_held` the next event plans the rest. Held ids must be among the added."""
    dispatcher = rolling_dispatcher([robot("r", ["x"])])
    steps = (subtask("look", "x", 2.0, task="t", scheme="A"),
             subtask("act", "x", 3.0, task="t", scheme="A", after=["look"]),
             subtask("watch", "x", 1.0, task="t", scheme="A", after=["act"]))
    (first,) = dispatcher.update(TaskAdded(0.0, steps, held=("act",)))
    assert first.subtask == "look"
    assert dispatcher.update(SubtaskCompleted(2.0, "look")) == []
    assert dispatcher.update(Tick(50.0)) == []  # nothing but held work is left
    assert dispatcher.release_held("t") == ("act",)
    assert dispatcher.release_held("t") == ()
    (second,) = dispatcher.update(Tick(51.0))
    assert second.subtask == "act"
    with pytest.raises(RollingError, match="held subtasks"):
        dispatcher.update(TaskAdded(52.0, (subtask("z", "x", 1.0),), held=("ghost",)))


def test_committed_until_counts_running_and_planned_work_not_held_work() -> None:
    """By hand: r runs a1 (0-4 s) and is planned for a2 (4-8 s); q's only subtask is held,
    s has nothing: both are free now. After a1 completes, r is still committed to 8 s."""
    dispatcher = rolling_dispatcher([robot("r", ["x"]), robot("q", ["y"]), robot("s", ["z"])])
    steps = (subtask("a1", "x", 4.0, task="t", scheme="A"),
             subtask("a2", "x", 4.0, task="t", scheme="A", after=["a1"]),
             subtask("h", "y", 6.0, task="u", scheme="U"))
    (first,) = dispatcher.update(TaskAdded(0.0, steps, held=("h",)))
    assert first.subtask == "a1"
    assert dispatcher.committed_until() == {"r": 8.0, "q": 0.0, "s": 0.0}
    (second,) = dispatcher.update(SubtaskCompleted(4.0, "a1"))
    assert second.subtask == "a2"
    assert dispatcher.committed_until() == {"r": 8.0, "q": 4.0, "s": 4.0}
    dispatcher.update(SubtaskCompleted(8.5, "a2"))
    assert dispatcher.committed_until() == {"r": 8.5, "q": 8.5, "s": 8.5}


def _scheme(name: str, *rest: tuple[str, str, str | None]) -> list[dict[str, Any]]:
    """An inspection, then (id suffix, skill, resource) steps in a chain."""
    steps = [subtask(f"{name}1", "inspection", 2.0, task="t", scheme=name.upper())]
    for k, (skill, resource) in enumerate(((s, r) for _, s, r in rest), start=2):
        extra = {"kind": "exploration"} if skill.endswith("exploration") else {}
        steps.append(subtask(f"{name}{k}", skill, 3.0, task="t", scheme=name.upper(),
                             after=[f"{name}{k - 1}"], resource=resource, **extra))
    return steps


def test_a_dropped_scheme_s_done_prefix_is_credited_to_the_alternatives() -> None:
    """By hand: scheme A inspects, then its switch search fails (no retry): A is dropped,
    and B's inspection — same skill and resource, nothing before it — counts as done
    (`credited`, from A's), so B goes on with its own search at once; a search is never
    credited, and the one-step scheme C keeps its step. (B and C start held, so that A
    opens: the solver could pick any scheme.)"""
    robots = [robot("r1", ["inspection", "local_exploration"]),
              robot("r2", ["operation", "liquid_spray"])]
    dispatcher = rolling_dispatcher(robots)
    a = _scheme("a", ("2", "local_exploration", "switch"), ("3", "operation", "switch"))
    b = _scheme("b", ("2", "local_exploration", "switch"), ("3", "liquid_spray", "foam"))
    c = _scheme("c")
    first = dispatcher.update(TaskAdded(0.0, tuple(a + b + c), held=("b1", "c1")))
    assert [d.subtask for d in first] == ["a1"]
    sent = [d.subtask for d in dispatcher.update(SubtaskCompleted(2.0, "a1"))]
    assert sent[0] == "a2"  # (and perhaps a3 sent ahead to r2)
    after = dispatcher.update(SubtaskFailed(5.0, "a2", retry=False))
    assert dispatcher.credited == {"b1": "a1"}
    assert dispatcher.state["b1"] == "done" and dispatcher.done_at["b1"] == 5.0
    assert "b1" not in dispatcher.held and dispatcher.state["c1"] == "pending"
    sent = [d.subtask for d in after if isinstance(d, ScheduledSubtask)]
    assert sent[0] == "b2"  # B's own search at once, not a second inspection (b3 may go
    # ahead to r2; a3, if it went ahead, is recalled)


def test_a_step_that_finishes_after_its_scheme_was_dropped_is_credited_then() -> None:
    """A's search (beside its inspection, not after it) fails while the inspection runs:
    nothing to credit yet; when the inspection completes, B's counts as done."""
    dispatcher = rolling_dispatcher([robot("r1", ["inspection"]),
                                     robot("r2", ["local_exploration", "liquid_spray"])])
    a = [subtask("a1", "inspection", 4.0, task="t", scheme="A"),
         subtask("a2", "local_exploration", 2.0, task="t", scheme="A", kind="exploration",
                 resource="foam")]
    b = _scheme("b", ("2", "liquid_spray", "water"))
    sent = dispatcher.update(TaskAdded(0.0, tuple(a + b), held=("b1",)))
    assert sorted(d.subtask for d in sent) == ["a1", "a2"]
    dispatcher.update(SubtaskFailed(2.0, "a2", retry=False))
    assert dispatcher.credited == {} and dispatcher.state["a1"] == "dispatched"
    dispatcher.update(SubtaskCompleted(4.0, "a1"))
    assert dispatcher.credited == {"b1": "a1"} and dispatcher.state["b1"] == "done"


def test_a_credited_step_is_never_a_second_source_or_a_search() -> None:
    """A step done once is credited once: with two alternatives, each reuses the dropped
    scheme's inspection, but a different resource or a search is run anew."""
    dispatcher = rolling_dispatcher([robot("r1", ["inspection", "local_exploration",
                                                  "liquid_spray"])])
    a = _scheme("a", ("2", "liquid_spray", "water"), ("3", "local_exploration", "foam"))
    b = _scheme("b", ("2", "liquid_spray", "water"), ("3", "liquid_spray", "foam"))
    d = _scheme("d", ("2", "liquid_spray", "foam"), ("3", "liquid_spray", "water"))
    dispatcher.update(TaskAdded(0.0, tuple(a + b + d), held=("b1", "d1")))
    dispatcher.update(SubtaskCompleted(2.0, "a1"))
    dispatcher.update(SubtaskCompleted(5.0, "a2"))
    dispatcher.update(SubtaskFailed(8.0, "a3", retry=False))
    assert dispatcher.credited == {"b1": "a1", "b2": "a2", "d1": "a1"}
    assert dispatcher.state["d2"] != "done"  # foam, not the water A sprayed


def test_withdrawing_a_task_drops_its_held_subtasks() -> None:
    dispatcher = rolling_dispatcher([robot("r", ["x"])])
    dispatcher.update(TaskAdded(0.0, (subtask("act", "x", 3.0, task="t", scheme="A"),),
                                held=("act",)))
    dispatcher.withdraw_task("t", "gone")
    assert dispatcher.held == set() and dispatcher.release_held("t") == ()
    assert dispatcher.update(Tick(1.0)) == []


@pytest.mark.parametrize(("aging_s", "first"), [(None, "near"), (10.0, "far")])
def test_aging_lets_long_waiting_far_work_go_before_fresh_near_work(aging_s, first) -> None:
    """Weighted ends first: a fresh job 5 m away beats one 30 m away (115 + 150 < 140 +
    175); when the far one has waited 100 s with aging every 10 s it weighs 11 and goes
    first (11 * 140 + 175 < 115 + 11 * 150)."""
    dispatcher = rolling_dispatcher([robot("r", ["x"])], aging_s=aging_s,
                                    options=SolverOptions(weighted_ends_first=True))
    (busy,) = dispatcher.update(TaskAdded(0.0, (subtask("busy", "x", 100.0),)))
    assert busy.subtask == "busy"
    assert dispatcher.update(TaskAdded(0.0, (subtask("far", "x", 10.0, at=(30.0, 0.0)),))) == []
    assert dispatcher.update(TaskAdded(99.0, (subtask("near", "x", 10.0, at=(5.0, 0.0)),))) == []
    (chosen,) = dispatcher.update(SubtaskCompleted(100.0, "busy"))
    assert chosen.subtask == first


def test_bad_aging_is_refused() -> None:
    for bad in (0.0, -1.0, float("nan"), True):
        with pytest.raises(RollingError, match="aging_s"):
            rolling_dispatcher([robot("r", ["x"])], aging_s=bad)
