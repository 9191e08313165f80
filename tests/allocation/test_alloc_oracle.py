"""Oracle: the search against exhaustive enumeration on 160 random small instances.

Done-when of the allocation issue: optimal makespan on >= 95% of the feasible instances
(at least 100 of them: the optimum is compared on 100+ instances, not just verdicts),
within 5% on the rest; the same verdict on infeasible ones; every returned plan checked by
the LTL engine's monitor (via verify.plan_problems). The greedy baseline runs in the same
harness and can never beat the optimum.
"""

from __future__ import annotations

import random
from dataclasses import replace

import pytest

from ltlswarm.planners.allocation.exhaustive import OracleAnswer, exhaustive_optimum
from ltlswarm.planners.allocation.greedy import GreedyPlan, greedy_allocation
from ltlswarm.planners.allocation.instance import Instance
from ltlswarm.planners.allocation.missions import SyncConstraints
from ltlswarm.planners.allocation.result import AllocationResult
from ltlswarm.planners.allocation.scenarios import random_small_instance
from ltlswarm.planners.allocation.search import Allocator
from ltlswarm.planners.allocation.verify import plan_problems

SEEDS = range(160)
Run = tuple[Instance, AllocationResult, OracleAnswer, GreedyPlan, SyncConstraints]


def _run(seed: int) -> Run:
    instance = random_small_instance(random.Random(seed))
    allocator = Allocator(instance)
    result = allocator.solve(budget=10.0)
    oracle = exhaustive_optimum(instance, allocator.sync)
    greedy = greedy_allocation(instance, allocator.sync)
    return instance, result, oracle, greedy, allocator.sync


@pytest.fixture(scope="module")
def runs() -> dict[int, Run]:
    return {seed: _run(seed) for seed in SEEDS}


def test_verdicts_agree_with_enumeration(runs: dict[int, Run]) -> None:
    """Feasible exactly when some order and assignment satisfies every mission."""
    for seed, (_, result, oracle, _, _) in runs.items():
        assert result.feasible == (oracle.makespan is not None), (seed, result.status)
        if not result.feasible:
            assert result.status == "infeasible" and result.explanations, seed


def test_makespan_optimal_on_95_percent(runs: dict[int, Run]) -> None:
    """Optimal makespan on >= 95% of feasible instances, within 5% on the rest."""
    feasible = [(s, r, o) for s, (_, r, o, _, _) in runs.items() if o.makespan is not None]
    assert len(feasible) >= 100  # makespans compared on at least 100 instances
    optimal = 0
    for seed, result, oracle in feasible:
        best = oracle.makespan
        assert result.makespan is not None and best is not None, seed  # feasible: has a plan
        assert result.makespan >= best - 1e-6, seed  # never beats the optimum
        assert result.makespan <= best * 1.05 + 1e-6, seed
        optimal += result.makespan <= best + 1e-6
    assert optimal >= 0.95 * len(feasible)


def test_objective_matches_enumeration(runs: dict[int, Run]) -> None:
    """An exhausted search returns the enumeration's least chi (makespan + eta1 cost)."""
    for seed, (_, result, oracle, _, _) in runs.items():
        if result.status == "optimal":
            assert result.objective == pytest.approx(oracle.objective, abs=1e-6), seed


def test_every_plan_passes_the_monitor(runs: dict[int, Run]) -> None:
    """Every returned plan is valid and satisfies every mission per planners.ltl.Monitor."""
    for seed, (instance, result, _, _, sync) in runs.items():
        if result.feasible:
            assert plan_problems(instance, result, sync) == [], seed


def test_greedy_never_beats_the_optimum(runs: dict[int, Run]) -> None:
    """The baseline finds a plan whenever one exists and is never below the optimum."""
    for seed, (_, _, oracle, greedy, _) in runs.items():
        assert (greedy.makespan is None) == (oracle.makespan is None), seed
        if greedy.makespan is not None and oracle.makespan is not None:
            assert greedy.makespan >= oracle.makespan - 1e-6, seed


def _commit_skills(instance: Instance, rng: random.Random) -> Instance:
    """The instance with some groups' skills committed for a while (`skill_ready`)."""
    groups = tuple(
        replace(g, skill_ready=tuple((s, float(rng.randint(1, 60))) for s in sorted(g.skills)
                                     if rng.random() < 0.5))
        for g in instance.groups
    )
    return replace(instance, groups=groups)


def test_committed_skills_reach_the_optimum() -> None:
    """With groups' skills committed until random times, the search still finds the
    enumeration's optimum (makespan and chi) and its plans start no task early."""
    checked = delayed = 0
    for seed in range(400, 440):
        rng = random.Random(seed)
        instance = _commit_skills(random_small_instance(rng), rng)
        allocator = Allocator(instance)
        result = allocator.solve(budget=10.0)
        oracle = exhaustive_optimum(instance, allocator.sync)
        free = replace(instance, groups=tuple(replace(g, skill_ready=())
                                              for g in instance.groups))
        plain = exhaustive_optimum(free, allocator.sync)
        assert result.feasible == (oracle.makespan is not None), seed
        if not result.feasible:
            continue
        assert result.status == "optimal", seed
        assert result.makespan == pytest.approx(oracle.makespan, abs=1e-6), seed
        assert result.objective == pytest.approx(oracle.objective, abs=1e-6), seed
        assert plan_problems(instance, result, allocator.sync) == [], seed
        checked += 1
        delayed += oracle.makespan > plain.makespan + 1e-6
    assert checked >= 20
    assert delayed >= 5  # the commitments really bind on some instances


@pytest.mark.parametrize(
    ("overrides", "seeds"),
    [({"selection": "paper"}, range(200, 240)), ({"poset_sync": False, "H": 1}, range(300, 330))],
    ids=["paper-chi-selection", "no-poset-sync-H1"],
)
def test_other_options_reach_the_optimum(overrides: dict, seeds: range) -> None:
    """The paper's own chi selection, and the search without R-poset sync, stay exact."""
    checked = 0
    for seed in seeds:
        instance = random_small_instance(random.Random(seed))
        instance = replace(instance, options=replace(instance.options, **overrides))
        allocator = Allocator(instance)
        result = allocator.solve(budget=10.0)
        oracle = exhaustive_optimum(instance, allocator.sync)
        assert result.feasible == (oracle.makespan is not None), seed
        if result.feasible:
            assert result.status == "optimal", seed
            assert result.makespan == pytest.approx(oracle.makespan, abs=1e-6), seed
            assert plan_problems(instance, result, allocator.sync) == [], seed
            checked += 1
    assert checked >= len(seeds) // 2
