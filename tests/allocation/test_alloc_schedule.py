"""The scheduling LP (OR-Tools) against the forward pass and a hand-computed case."""

from __future__ import annotations

import random

import pytest

from ltlswarm.planners.allocation.missions import SyncConstraints
from ltlswarm.planners.allocation.schedule_lp import solve_schedule_lp
from ltlswarm.planners.allocation.timing import earliest_schedule

from helpers.alloc_helpers import group, task


def test_hand_computed_schedule() -> None:
    """Travel, group sequencing and trace order give the times worked out by hand."""
    tasks = [task("a", "a", (10, 0), 5), task("b", "b", (0, 10), 3), task("c", "c", (0, 0), 1)]
    groups = [group("g1", position=(0, 0), speed=1), group("g2", position=(0, 0), speed=2)]
    steps = [(0, 0), (1, 1), (2, 0)]  # a by g1, then b by g2, then c by g1
    lp = solve_schedule_lp(tasks, groups, steps)
    times = {s.task_id: (round(s.start, 6), round(s.end, 6)) for s in lp.tasks}
    # a: travel 10, ends 15; b: travel 5 but must end after a: starts 12; c: 15 + 10 travel
    assert times == {"a": (10, 15), "b": (12, 15), "c": (25, 26)}
    assert lp.makespan == pytest.approx(26)


def test_sync_constraints_delay_starts() -> None:
    """R-poset precedence bounds a start by a start, exclusion by an end."""
    tasks = [task("a", "a", (0, 0), 10), task("b", "b", (0, 0), 20)]
    groups = [group("g1"), group("g2")]
    free = solve_schedule_lp(tasks, groups, [(0, 0), (1, 1)])
    excl = solve_schedule_lp(tasks, groups, [(0, 0), (1, 1)],
                             SyncConstraints(exclusion=frozenset({("a", "b"), ("b", "a")})))
    assert free.makespan == pytest.approx(20)
    assert excl.makespan == pytest.approx(30)


def test_skill_ready_delays_only_the_tasks_that_need_the_skill() -> None:
    """A group whose rescuer is committed until 50 s starts its rescue then, by hand; a task
    without the skill is not held; the LP and the forward pass agree."""
    from dataclasses import replace

    tasks = [task("r", "r", (0, 0), 10, ("rescue",)), task("m", "m", (10, 0), 5, ("monitor",))]
    busy = replace(group("g1", ("rescue", "monitor")), skill_ready=(("rescue", 50.0),))
    lp = solve_schedule_lp(tasks, [busy], [(1, 0), (0, 0)])
    times = {s.task_id: (round(s.start, 6), round(s.end, 6)) for s in lp.tasks}
    # m: travel 10, 10..15; r: back at 25 but the rescuer is free only at 50
    assert times == {"m": (10, 15), "r": (50, 60)}
    forward, _ = earliest_schedule(tasks, [busy], [(1, 0), (0, 0)], SyncConstraints())
    assert [(s.start, s.end) for s in forward] == [(10, 15), (50, 60)]


@pytest.mark.parametrize("seed", range(30))
def test_lp_equals_forward_pass(seed: int) -> None:
    """On random traces the LP optimum equals the earliest-start forward pass."""
    rng = random.Random(seed)
    props = ["a", "b", "c"]
    tasks = [task(f"t{i}", rng.choice(props), (rng.uniform(0, 30), rng.uniform(0, 30)),
                  rng.uniform(0, 10)) for i in range(rng.randint(1, 8))]
    groups = [group(f"g{m}", position=(rng.uniform(0, 30), 0), speed=rng.choice((1, 2)))
              for m in range(rng.randint(1, 3))]
    if seed % 2:  # half the cases: some skills committed for a while
        from dataclasses import replace

        tasks = [replace(t, skills=frozenset(rng.sample(("s1", "s2"), rng.randint(0, 2))))
                 for t in tasks]
        groups = [replace(g, skill_ready=tuple((s, rng.uniform(0, 40)) for s in ("s1", "s2")
                                               if rng.random() < 0.6)) for g in groups]
    order = list(range(len(tasks)))
    rng.shuffle(order)
    steps = [(t, rng.randrange(len(groups))) for t in order]
    pairs = {(a, b) for a in props for b in props if a != b and rng.random() < 0.3}
    sync = SyncConstraints(frozenset(pairs), frozenset(
        {(a, b) for a, b in pairs if rng.random() < 0.5} | set()))
    sync = SyncConstraints(sync.precedence, sync.exclusion | {(b, a) for a, b in sync.exclusion})
    lp = solve_schedule_lp(tasks, groups, steps, sync)
    forward, state = earliest_schedule(tasks, groups, steps, sync)
    assert lp.makespan == pytest.approx(state.makespan if steps else 0.0, abs=1e-6)
    for a, b in zip(lp.tasks, forward, strict=True):
        assert a.start == pytest.approx(b.start, abs=1e-5)
