"""CP-SAT assignment model: hand-checked schedules, lexicographic objective, bad input."""

from __future__ import annotations

import random

import pytest

from ltlswarm.planners.assignment.cpsat_model import solve
from ltlswarm.planners.assignment.exhaustive import solve_exhaustive
from ltlswarm.planners.assignment.generate import realistic_instance
from ltlswarm.planners.assignment.instance import parse_instance

from helpers.assign_helpers import by_subtask, instance, reasons, robot, solve_checked, subtask


def test_multi_robot_subtask_starts_when_the_last_robot_arrives() -> None:
    """Robots of one subtask start together (eq. 9), when the farthest one gets there."""
    raw = instance(
        [robot("far", ["lift"], 10, 0, speed=1.0), robot("near", ["lift"], 4, 0, speed=2.0)],
        [subtask("s", "lift", 3.0, robots=2)],
    )
    result = solve_checked(raw)
    entry = by_subtask(result)["s"]
    assert sorted(entry["robots"]) == ["far", "near"]
    assert entry["start"] == pytest.approx(10.0)
    assert result["makespan"] == pytest.approx(13.0)
    assert result["status"] == "optimal"


def test_one_robot_orders_two_sites_to_save_travel() -> None:
    """A lone robot visits the near site first: 1 + 2 + 1 + 2 = 6 s, not 3 + 2 + 2 + 2."""
    raw = instance(
        [robot("r", ["look"], 0, 0)],
        [subtask("far", "look", 2.0, at=(2, 0)), subtask("near", "look", 2.0, at=(1, 0))],
    )
    result = solve_checked(raw)
    entries = by_subtask(result)
    assert entries["near"]["start"] == pytest.approx(1.0)
    assert entries["far"]["start"] == pytest.approx(4.0)
    assert result["makespan"] == pytest.approx(6.0)


def test_precedence_across_robots_and_start_not_before_now() -> None:
    """A successor on another robot waits for its predecessor; nothing starts before `time`."""
    raw = instance(
        [robot("a", ["cut"]), robot("b", ["weld"])],
        [subtask("cut", "cut", 4.0), subtask("weld", "weld", 2.0, after=["cut"])],
        time=100.0,
    )
    entries = by_subtask(solve_checked(raw))
    assert entries["cut"]["start"] == pytest.approx(100.0)
    assert entries["weld"]["start"] == pytest.approx(104.0)


def test_robot_availability_and_release_delay_the_start() -> None:
    """A busy robot (available later) and a release time both push the start."""
    raw = instance(
        [robot("a", ["x"], available=7.0)],
        [subtask("s1", "x", 1.0), subtask("s2", "x", 1.0, release=20.0)],
    )
    entries = by_subtask(solve_checked(raw))
    assert entries["s1"]["start"] == pytest.approx(7.0)
    assert entries["s2"]["start"] == pytest.approx(20.0)


def test_exactly_one_scheme_of_a_task_is_dispatched_and_it_is_the_shorter() -> None:
    """Of two schemes only the faster is dispatched in full; the other says why."""
    raw = instance(
        [robot("a", ["x", "y"])],
        [
            subtask("slow1", "x", 5.0, task="fire", scheme="water"),
            subtask("slow2", "y", 5.0, task="fire", scheme="water", after=["slow1"]),
            subtask("fast", "x", 3.0, task="fire", scheme="foam"),
            subtask("alone", "y", 1.0),
        ],
    )
    result = solve_checked(raw)
    assert set(by_subtask(result)) == {"fast", "alone"}
    assert "scheme 'foam'" in reasons(result)["slow1"]
    assert result["makespan"] == pytest.approx(4.0)


def test_dispatch_beats_makespan_lexicographically() -> None:
    """A long subtask is still dispatched although leaving it out would shorten the plan."""
    raw = instance([robot("a", ["x"])], [subtask("short", "x", 1.0), subtask("long", "x", 50.0)])
    result = solve_checked(raw)
    assert set(by_subtask(result)) == {"short", "long"}
    assert result["makespan"] == pytest.approx(51.0)


def test_budget_too_tight_keeps_the_higher_priority_and_says_why() -> None:
    """With room for one risky subtask the prioritised one goes; the other names the budget."""
    raw = instance(
        [robot("a", ["x"])],
        [subtask("low", "x", success=0.8), subtask("high", "x", success=0.8, priority=3.0),
         subtask("safe", "x", success=1.0)],
        budget=0.3,
    )
    result = solve_checked(raw)
    assert set(by_subtask(result)) == {"high", "safe"}
    assert "uncertainty budget" in reasons(result)["low"]
    assert result["status"] == "optimal"


def test_subtask_alone_over_budget_is_reported() -> None:
    """A subtask whose failure probability exceeds the whole budget is named."""
    raw = instance([robot("a", ["x"])], [subtask("risky", "x", success=0.5), subtask("ok", "x")],
                   budget=0.2)
    result = solve_checked(raw)
    assert set(by_subtask(result)) == {"ok"}
    assert "exceeds the uncertainty budget" in reasons(result)["risky"]


def test_no_capable_robot_leaves_the_rest_dispatched() -> None:
    """A subtask nobody can do is unassigned with the skill named; its dependants follow."""
    raw = instance(
        [robot("uav", ["inspect"]), robot("dog", ["rescue"])],
        [subtask("fly", "spray", 2.0), subtask("after_fly", "inspect", after=["fly"]),
         subtask("pair", "rescue", robots=2), subtask("look", "inspect")],
    )
    result = solve_checked(raw)
    why = reasons(result)
    assert set(by_subtask(result)) == {"look"}
    assert "skill 'spray'" in why["fly"] and "none" in why["fly"]
    assert "depends on fly" in why["after_fly"]
    assert why["pair"] == "needs 2 robot(s) with skill 'rescue'; the group has 1 (dog)"


def test_cycle_in_after_is_named_and_the_rest_dispatched() -> None:
    """Subtasks on a cycle of `after` are named with the cycle; others still go."""
    raw = instance(
        [robot("a", ["x"])],
        [subtask("p", "x", after=["q"]), subtask("q", "x", after=["p"]),
         subtask("self", "x", after=["self"]), subtask("free", "x"),
         subtask("tail", "x", after=["p"]), subtask("ghost", "x", after=["nobody"])],
    )
    result = solve_checked(raw)
    why = reasons(result)
    assert set(by_subtask(result)) == {"free"}
    assert why["p"] == why["q"] == "cycle in 'after': p -> q -> p"
    assert "self -> self" in why["self"]
    assert "depends on p" in why["tail"]
    assert "unknown subtask(s) nobody" in why["ghost"]


def test_scheme_with_an_impossible_subtask_falls_back_to_the_other_scheme() -> None:
    """A scheme with an undoable subtask is excluded whole; the task uses its other scheme."""
    raw = instance(
        [robot("a", ["x"])],
        [subtask("good", "x", task="t", scheme="A"),
         subtask("bad", "nobody_can", task="t", scheme="B"),
         subtask("mate", "x", 1.0, task="t", scheme="B")],
    )
    result = solve_checked(raw)
    assert set(by_subtask(result)) == {"good"}
    assert "cannot be dispatched in full: bad" in reasons(result)["mate"]


def test_empty_and_hopeless_instances() -> None:
    """No subtasks: optimal and makespan = time; nothing dispatchable: infeasible."""
    empty = solve_checked(instance([robot("a", ["x"])], [], time=5.0))
    assert empty["status"] == "optimal" and empty["makespan"] == pytest.approx(5.0)
    hopeless = solve_checked(instance([robot("a", ["x"])], [subtask("s", "y")]))
    assert hopeless["status"] == "infeasible" and hopeless["schedule"] == []


def test_fractional_durations_and_travel_stay_feasible_in_continuous_time() -> None:
    """Rounding up to the 0.1 s grid keeps the continuous schedule valid (checker)."""
    raw = instance(
        [robot("a", ["x"], 0.0, 0.0, speed=3.0), robot("b", ["x"], 1.0, 1.0, speed=0.7)],
        [subtask(f"s{i}", "x", 0.25 + i / 7, at=(i * 1.3, i * 0.7)) for i in range(6)],
    )
    result = solve_checked(raw)
    assert len(result["schedule"]) == 6 and result["unassigned"] == []  # not valid by omission


@pytest.mark.parametrize("seed", range(6))
def test_realistic_instances_are_valid_even_with_a_tiny_time_bound(seed: int) -> None:
    """Table S2/S3 instances under a 0.05 s bound still yield a checker-valid plan."""
    raw = realistic_instance(random.Random(seed), tasks=5, robots=8, steps=4, schemes=2)
    result = solve_checked(raw, seconds=0.05)
    assert result["status"] in ("optimal", "feasible")
    assert result["schedule"]


def test_left_out_dependant_of_an_unchosen_scheme_says_so() -> None:
    """A lone subtask after a subtask of the scheme not chosen names that predecessor."""
    raw = instance(
        [robot("a", ["x"])],
        [subtask("fast", "x", 1.0, task="t", scheme="A"),
         subtask("slow", "x", 9.0, task="t", scheme="B", success=0.9),
         subtask("follow", "x", 1.0, after=["slow"], success=0.9)],
        budget=0.15,
    )
    result = solve_checked(raw)
    assert set(by_subtask(result)) == {"fast"}
    assert reasons(result)["follow"] == "depends on slow, which is not dispatched in this plan"


def test_oversized_instances_get_the_list_schedule_within_the_bound(monkeypatch) -> None:
    """Above the size guard the solver answers with a valid list schedule, unproven."""
    from ltlswarm.planners.assignment import cpsat_model

    monkeypatch.setattr(cpsat_model, "MAX_ROBOT_PAIRS", 5)
    raw = realistic_instance(random.Random(3), tasks=3, robots=5, steps=4)
    result = solve_checked(raw)
    assert result["status"] == "feasible" and not result["proven"]
    assert result["solver"] == "greedy" and result["schedule"]


def _rescue_or_repair(rescue_priority: float) -> dict:
    """One legged robot, a repair it can do now and a rescue that waits for a spray; a long
    watch elsewhere fixes the makespan, so only the third level orders the legged robot."""
    return instance(
        [robot("dog", ["fix", "rescue"]), robot("sprayer", ["spray"]),
         robot("watcher", ["watch"])],
        [subtask("fix", "fix", 10.0, at=(10.0, 0.0)),
         subtask("spray", "spray", 5.0, at=(-10.0, 0.0)),
         subtask("rescue", "rescue", 10.0, at=(-10.0, 0.0), after=["spray"],
                 priority=rescue_priority),
         subtask("watch", "watch", 200.0)],
    )


@pytest.mark.parametrize(("priority", "first"), [(1.0, "fix"), (3.0, "rescue")])
def test_the_weighted_ends_order_the_robots_off_the_critical_chain(priority, first) -> None:
    """Same makespan (the watch) either way: with equal weights the repair, which ends
    sooner, goes first (ends 20 + 50 < 25 + 55); a rescue weighing 3 goes first
    (3 * 25 + 55 < 20 + 3 * 50). Both match the exhaustive oracle."""
    raw = _rescue_or_repair(priority)
    result = solve(parse_instance(raw), seconds=5.0).to_json()
    assert result["proven"] and result["makespan"] == pytest.approx(200.0)
    dog = sorted((e["start"], e["subtask"]) for e in result["schedule"] if "dog" in e["robots"])
    assert dog[0][1] == first
    oracle = solve_exhaustive(raw)
    assert oracle.makespan_ticks == 2000
    ends = {e["subtask"]: e["end"] for e in result["schedule"]}
    weights = {"rescue": round(priority)}
    assert sum(weights.get(s, 1) * round(t * 10) for s, t in ends.items()) == oracle.weighted_ends
