"""Batch missions and cloud allocation helpers, checked against independent oracles."""

from __future__ import annotations

import itertools
import random

import pytest

from ltlswarm.planners.allocation import Group, Task
from ltlswarm.planners.cloud.allocation import (
    allocate_batch,
    best_group_for,
    nearest_placements,
)
from ltlswarm.planners.cloud.missions import (
    MissionBuildError,
    PropositionNamer,
    TaskFacts,
    abbreviation_of,
    batch_formula,
)
from ltlswarm.planners.ltl import MissionAutomata
from ltlswarm.planners.ltl.parametric import ParametricMonitor, type_order
from ltlswarm.planners.subtasks.domain import load_domain

DOMAIN = load_domain()
CATEGORIES = {
    DOMAIN.feature_types[n].proposition: DOMAIN.feature_types[n].category
    for n in DOMAIN.task_types()
}
RESCUES = {a for a, c in CATEGORIES.items() if c == "casualty_rescue"}
HAZARDS = set(CATEGORIES) - RESCUES


def _batch(rng: random.Random, size: int) -> list[TaskFacts]:
    namer = PropositionNamer()
    facts = []
    for index in range(size):
        abbreviation = rng.choice(sorted(CATEGORIES))
        facts.append(TaskFacts(f"t{index}", namer.name(abbreviation), abbreviation,
                               CATEGORIES[abbreviation]))
    return facts


def _oracle_pairs(facts: list[TaskFacts]) -> set[tuple[str, str]]:
    """The S1 rules written out directly: rescue before hazard, af before htlf."""
    pairs = set()
    for a in facts:
        for b in facts:
            if a.abbreviation in RESCUES and b.abbreviation in HAZARDS:
                pairs.add((a.task_id, b.task_id))
            if a.abbreviation == "af" and b.abbreviation == "htlf":
                pairs.add((a.task_id, b.task_id))
    return pairs


def _waits(facts: list[TaskFacts]) -> dict[str, tuple[str, ...]]:
    """What each task of a batch, all found, waits for under the plant's declared missions."""
    monitor = ParametricMonitor(DOMAIN.missions)
    for fact in facts:
        monitor.record(fact.task_id, fact.abbreviation, "found", 0.0)
    return {f.task_id: monitor.blockers(f.task_id).predecessors for f in facts}


def test_domain_abbreviations_and_the_declared_type_order():
    """The declared missions' type order is exactly S1's: rescue < hazard, af < htlf."""
    assert set(CATEGORIES) == {"tp", "poi", "af", "htlf", "hvf", "h2s", "tank"}
    assert abbreviation_of("trapped_person", "casualty_rescue", DOMAIN) == "tp"
    assert abbreviation_of("search_area", "exploration", DOMAIN) == "exp"
    assert abbreviation_of("Odd Thing-42", "other", DOMAIN) == "oddthing42"
    expected = {(r, h) for r in RESCUES for h in HAZARDS} | {("af", "htlf")}
    assert type_order(DOMAIN.missions, CATEGORIES) == expected
    assert type_order(DOMAIN.missions, ()) == frozenset()
    assert batch_formula([]) == "true"


@pytest.mark.parametrize("seed", range(12))
def test_waits_equal_the_s1_rules_written_out(seed):
    """What the declared missions make each task of a batch wait for equals S1's rules
    written out directly (rescue before hazard, af before htlf)."""
    rng = random.Random(seed)
    facts = _batch(rng, rng.randint(1, 7))
    after = _waits(facts)
    assert {(a, b) for b, befores in after.items() for a in befores} == _oracle_pairs(facts)
    assert MissionAutomata.from_formula(batch_formula(facts)).propositions == {
        f.proposition for f in facts}


@pytest.mark.parametrize("seed", range(6))
def test_the_declared_monitor_flags_exactly_the_start_orders_that_break_s1(seed):
    """Every start order of a small batch (all found first): a violation exactly when some
    task starts before a task it must follow has started, raised at that start."""
    rng = random.Random(100 + seed)
    facts = _batch(rng, rng.randint(2, 5))
    pairs = _oracle_pairs(facts)
    for order in itertools.permutations([f.task_id for f in facts]):
        monitor = ParametricMonitor(DOMAIN.missions)
        for fact in facts:
            monitor.record(fact.task_id, fact.abbreviation, "found", 0.0)
        kind = {f.task_id: f.abbreviation for f in facts}
        broken_at = [bool(monitor.record(t, kind[t], "start", 1.0 + i))
                     for i, t in enumerate(order)]
        position = {t: i for i, t in enumerate(order)}
        bad = [position[b] for a, b in pairs if position[a] > position[b]]
        assert any(broken_at) == bool(bad), order
        if bad:
            assert broken_at.index(True) == min(bad)


def test_batch_formula_refuses_a_repeated_proposition():
    """Two tasks with one proposition cannot share a mission (the letter is ambiguous)."""
    twice = [TaskFacts("a", "tp_1", "tp", "casualty_rescue"),
             TaskFacts("b", "tp_1", "tp", "casualty_rescue")]
    with pytest.raises(MissionBuildError, match="tp_1"):
        batch_formula(twice)


def test_proposition_namer_is_unique_and_resumes():
    """Proposals are kept when fresh, renumbered when taken or malformed; restarts continue."""
    namer = PropositionNamer()
    assert [namer.name("tp") for _ in range(3)] == ["tp_1", "tp_2", "tp_3"]
    assert namer.name("af", "af_7") == "af_7"
    assert namer.name("af", "af_7") == "af_8"
    assert namer.name("af", "tp_9") == "af_9"
    assert namer.name("poi", "poi") == "poi_1"
    resumed = PropositionNamer(namer.used)
    assert resumed.name("tp") == "tp_4" and resumed.name("af") == "af_10"
    assert len(namer.used) == len(set(namer.used))


def _groups() -> list[Group]:
    every = frozenset(DOMAIN.skills)
    return [
        Group("g1", every, (0.0, 0.0), 2.0, 0.0),
        Group("g2", every - {"rescue"}, (500.0, 0.0), 2.0, 10.0),
    ]


def _task(task_id: str, prop: str, x: float, skills: set[str]) -> Task:
    return Task(task_id, prop, (x, 0.0), 60.0, frozenset(skills))


def test_allocation_respects_skills():
    """Each task goes to a capable group, starting no earlier than its group is free."""
    facts = [TaskFacts("r", "tp_1", "tp", "casualty_rescue"),
             TaskFacts("h", "af_1", "af", "fire_suppression"),
             TaskFacts("l", "htlf_1", "htlf", "fire_suppression")]
    tasks = [_task("r", "tp_1", 450.0, {"rescue"}), _task("h", "af_1", 500.0, {"operation"}),
             _task("l", "htlf_1", 20.0, {"laying"}),
             _task("x", "odd_1", 10.0, {"teleportation"})]
    result = allocate_batch("m1", batch_formula(facts), tasks, _groups(), budget_s=0.2)
    assert result.unassignable == {"x": ("teleportation",)}
    placed = {p.task_id: p for p in result.placements}
    assert set(placed) == {"r", "h", "l"} and placed["r"].group_id == "g1"
    assert _waits(facts) == {"r": (), "h": ("r",), "l": ("r", "h")}
    for p in placed.values():
        assert p.end - p.start == pytest.approx(60.0)
        assert p.start >= (10.0 if p.group_id == "g2" else 0.0) - 1e-6


def test_escalation_and_fallback_helpers():
    """best_group_for picks a capable group or None; the fallback places on capable groups."""
    rescue = _task("r", "tp_1", 450.0, {"rescue"})
    assert best_group_for(rescue, _groups()).group_id == "g1"
    assert best_group_for(rescue, _groups()[1:]) is None
    near = nearest_placements([rescue, _task("s", "af_1", 480.0, {"operation"})], _groups())
    assert [(p.task_id, p.group_id) for p in near] == [("r", "g1"), ("s", "g2")]
    # g1 starts at (0, 0) free at 0, g2 at (500, 0) free at 10; speed 2 m/s; 60 s of work
    assert [(p.travel, p.start, p.end) for p in near] == [
        (225.0, 225.0, 285.0), (10.0, 20.0, 80.0)]


def test_cloud_state_round_trips_through_the_store(tmp_path):
    """Tasks and missions come back from SQLite exactly (the restart path)."""
    from ltlswarm.actors.cloud.store import Store
    from ltlswarm.planners.cloud.state import (
        CloudTask,
        MissionRun,
        mission_from_record,
        plan_tasks,
        task_from_record,
    )

    tasks = [
        CloudTask("r", "trapped_person", "casualty_rescue", "tp", "tp_1", (1.0, 2.0),
                  frozenset({"rescue", "inspection"}), 130.0, 5.0, "g1", "f001",
                  state="completed", group="g1", mission="m1", start=10.0, end=140.0),
        CloudTask("h", "alkane_gas_flame", "fire_suppression", "af", "af_2", (3.0, 4.0),
                  frozenset({"operation"}), 95.0, 6.0, "g1", state="allocated", group="g2",
                  mission="m1", after=("r",), start=150.0, end=245.0, tried=("g3",)),
        CloudTask("l", "high_temp_liquid_flame", "fire_suppression", "htlf", "htlf_3",
                  (5.0, 6.0), frozenset({"laying"}), 90.0, 7.0, "g2", state="scheduled",
                  group="g2", mission="m1", after=("r", "h"), start=100.0, end=190.0),
        CloudTask("x", "damaged_tank", "equipment_protection", "tank", "tank_4", (0.0, 0.0),
                  frozenset(), 60.0, 8.0, "g2", state="found", held=True),
    ]
    facts = [TaskFacts(t.task_id, t.proposition, t.abbreviation, t.category) for t in tasks[:3]]
    mission = MissionAutomata.from_formula(batch_formula(facts))
    run = MissionRun("m1", batch_formula(facts), mission, mission.run(["tp_1"]),
                     task_ids=("r", "h", "l"), trace=["tp_1"], updated_at=9.0)
    with Store(tmp_path / "s.sqlite") as store:
        for task in tasks:
            store.upsert_task(task.to_record())
        store.save_mission(run.to_record())
        store.put_meta("mission:m1", run.meta())
    with Store(tmp_path / "s.sqlite", readonly=True) as store:
        back = {r.task_id: task_from_record(r) for r in store.tasks()}
        again = mission_from_record(store.mission("m1"), store.meta("mission:m1"))
    assert back == {t.task_id: t for t in tasks}
    assert again.state == run.state and again.trace == ["tp_1"] and again.task_ids == run.task_ids
    assert again.verdict() == run.verdict() and again.verdict()[0] == "pending"
    planned = plan_tasks(back.values(), "g2")
    assert [p.task_id for p in planned] == ["l", "h"]  # by scheduled start
    assert planned[0].after == ("h",)  # the completed rescue no longer blocks anyone
    assert [p.blocks for p in planned] == [0, 1]  # l waits for h; nobody open waits for l
    assert [p.tried for p in planned] == [(), ("g3",)]  # g3 gave h up: g2 keeps it
