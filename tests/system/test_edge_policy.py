"""The edge's dispatch policy: who the dogs work for, when a task is handed on.

Hand-checked on the paper's swarm (one dog per group, two in g1; dogs 4.5 m/s). Each test
drives a real edge core: the members it names come up (token and state sample), the other
groups' queues arrive as their task instances and statuses."""

from __future__ import annotations

from pathlib import Path

import pytest

from ltlswarm.actors.deploy.builder import SCENARIOS, MissionSetup
from ltlswarm.actors.deploy.parts import edge_actor
from ltlswarm.planners.edge.base import reserved_skills
from ltlswarm.planners.edge.policy import (
    HANDOFF_MARGIN_S,
    HOLDER_TASK_S,
    load,
    overload,
    task_start,
)
from ltlswarm.planners.edge.schemes import offered_skills
from ltlswarm.planners.edge.tasks import EdgeTask
from ltlswarm.planners.effects import Received
from ltlswarm.protocols.messages import Position, TaskInstance
from ltlswarm.protocols.rendezvous import RendezvousPlan

from helpers.edge_driver import EdgeDriver
from helpers.world_helpers import domain


@pytest.fixture(scope="module")
def setup() -> MissionSetup:
    return MissionSetup.load(Path(SCENARIOS) / "plant_medium.toml")


def edge(setup: MissionSetup, group: str, alive: tuple[str, ...] | None = None) -> EdgeDriver:
    """The edge core of `group` with its members `alive` (default: all) up."""
    spec = next(e for e in setup.roster.edges if e.group == group)
    driver = EdgeDriver(edge_actor(setup, spec, RendezvousPlan()).core)
    members = driver.core.member_ids if alive is None else alive
    driver.join(*members)
    assert driver.core.healthy == set(members)
    return driver


def queue(driver: EdgeDriver, group: str, count: int, task_type: str = "trapped_person") -> None:
    """`group` holds `count` open tasks of `task_type` (their instances and statuses)."""
    for k in range(count):
        task_id = f"{group}_q{k}"
        driver.feed(Received(driver.keys.tasks(), TaskInstance(
            task_id=task_id, task_type=task_type, category="other", site="plant",
            position=Position(x=0.0, y=0.0), proposition=f"q_{k}", detected_by="cloud",
            detected_at=0.0)))
        driver.status_of(task_id, "running", group=group)


def rescue(x: float, y: float) -> EdgeTask:
    return EdgeTask("new", "trapped_person", "tp_1", (x, y))


def test_dogs_keep_their_scarce_skills_while_others_can_inspect() -> None:
    """With unreserved robots covering inspection, a dog is offered only its own skills and
    debris clearing (the step before its rescue, at the same casualty)."""
    dog = sorted(domain().robot_types["dog"].skills)
    others = set().union(*(domain().robot_types[t].skills for t in ("uheli", "uav", "ugv", "tugv")))
    offered = offered_skills("dog", dog, reserved_skills(domain()), others)
    assert offered == ["cleanup", "fixing", "operation", "rescue"]


def test_a_dog_takes_a_skill_nobody_else_left_has() -> None:
    """If no alive unreserved member has a dog skill (they died), the dog is offered it."""
    dog = sorted(domain().robot_types["dog"].skills)
    offered = offered_skills("dog", dog, reserved_skills(domain()), covered=set())
    assert offered == dog
    some = {"inspection"}
    assert "inspection" not in offered_skills("dog", dog, reserved_skills(domain()), some)
    assert set(offered_skills("dog", dog, reserved_skills(domain()), some)) == set(dog) - some


def test_losing_one_multirotor_keeps_the_dogs_reserved(setup: MissionSetup) -> None:
    """g1 loses a multirotor: others still inspect, so the dogs stay on rescue/fix/valves
    and clearing."""
    g1 = edge(setup, "g1")
    g1.lose("g1_uav1")
    dog = sorted(domain().robot_types["dog"].skills)
    offered = offered_skills("dog", dog, reserved_skills(domain()), g1.core.covered_skills())
    assert offered == ["cleanup", "fixing", "operation", "rescue"]
    dogs = tuple(r for r, kind in g1.core.robot_types.items() if kind == "dog")
    assert edge(setup, "g1", dogs).core.covered_skills() == set()  # only dogs: all theirs


def test_a_lone_inspector_does_not_cover_a_two_robot_inspection(setup) -> None:  # type: ignore[no-untyped-def]
    """Table S3 inspections take two robots: one multirotor left does not cover it, so
    the dogs are offered inspection too; a lone helicopter covers only its search."""
    covered = edge(setup, "g1", ("g1_uav1", "g1_dog1", "g1_dog2")).core.covered_skills()
    assert "inspection" not in covered and "monitoring" not in covered
    assert "liquid_spray" in covered  # one robot sprays
    dog = sorted(domain().robot_types["dog"].skills)
    assert "inspection" in offered_skills("dog", dog, reserved_skills(domain()), covered)
    assert edge(setup, "g1", ("g1_uheli1", "g1_dog1")).core.covered_skills() == {
        "global_exploration"}


def test_a_rescue_next_to_a_busy_dog_stays_rather_than_walking_across_the_plant(setup) -> None:  # type: ignore[no-untyped-def]
    """g4 (one dog, one rescue ahead) keeps a rescue at its base: the nearest other group
    (g3, 340 m: ~75 s for its dog) would start it sooner, but by less than the margin."""
    g4 = edge(setup, "g4")
    queue(g4, "g4", 1)
    assert overload(g4.core, rescue(260.0, 740.0)) == ("", "")


def test_a_deep_queue_is_handed_to_a_group_that_starts_clearly_sooner(setup) -> None:  # type: ignore[no-untyped-def]
    """g4 with 5 rescues queued on its one dog hands on a rescue; the reason names the
    group that would start it soonest and both estimates."""
    g4 = edge(setup, "g4")
    queue(g4, "g4", 5)
    task = rescue(260.0, 740.0)
    reason, target = overload(g4.core, task)
    assert reason.startswith("overloaded: 6 tasks need")
    needed = [skill for skill, _ in domain().feature_types["trapped_person"].required_skills]
    here = task_start(g4.core, "g4", needed, task)
    assert here >= 5 * HOLDER_TASK_S  # five rescues ahead of it on one dog
    starts = {g: task_start(g4.core, g, needed, task) for g in ("g1", "g2", "g3", "g5")}
    best = min(starts, key=lambda g: starts[g])
    assert here - starts[best] >= HANDOFF_MARGIN_S and f"{best} would start in" in reason
    assert target == best


def test_a_task_handed_over_once_is_not_handed_on(setup) -> None:  # type: ignore[no-untyped-def]
    """The deep queue that hands a fresh rescue on keeps one another group gave up (the
    plan's `tried`): each edge judges the others' queues from its own view, and a chain of
    hand-offs ended with every group tried and the task failed."""
    from dataclasses import replace

    g4 = edge(setup, "g4")
    queue(g4, "g4", 5)
    assert overload(g4.core, rescue(260.0, 740.0))[0]
    assert overload(g4.core, replace(rescue(260.0, 740.0), tried=("g5",))) == ("", "")


def test_no_hand_off_below_the_queue_threshold_or_without_holders(setup) -> None:  # type: ignore[no-untyped-def]
    """One queued task per dog is normal; a group with no healthy dog never hands on
    for that reason (it escalates on missing skills instead)."""
    g4 = edge(setup, "g4")
    queue(g4, "g4", 1)
    assert overload(g4.core, rescue(260.0, 740.0)) == ("", "")
    g4.lose("g4_dog1")
    queue(g4, "g4", 6, task_type="damaged_tank")  # fixing is the dogs' too
    assert "rescue" not in overload(g4.core, rescue(260.0, 740.0))[0]


def test_one_dog_counts_rescues_and_repairs_alike(setup) -> None:  # type: ignore[no-untyped-def]
    """A tank repair (fixing) queues behind the rescues on the group's one dog: the load
    of a reserved skill counts every task of the dog's skill family."""
    g5 = edge(setup, "g5")
    queue(g5, "g5", 2)  # two rescues
    assert load(g5.core, "g5", "fixing") == 2 and load(g5.core, "g5", "rescue") == 2
    assert load(g5.core, "g5", "inspection") == 2  # unreserved: the tasks needing it
    tank = EdgeTask("tank", "damaged_tank", "tank_1", (911.0, 552.0))
    reason, target = overload(g5.core, tank)
    assert reason.startswith("overloaded: 3 tasks need") and target
