"""The edge's dispatch policy (pure parts): who the dogs work for, when a task is handed on.

Hand-checked on the paper's swarm (one dog per group, two in g1; dogs 4.5 m/s)."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest

from ltlswarm.actors.edge_parts import EdgeTask
from ltlswarm.actors.edge_policy import HANDOFF_MARGIN_S, HOLDER_TASK_S, RESERVED, EdgePolicy
from ltlswarm.actors.mission_runtime import SCENARIOS, MissionSetup
from ltlswarm.planners.edge.schemes import offered_skills

from helpers.world_helpers import domain


@pytest.fixture(scope="module")
def setup() -> MissionSetup:
    return MissionSetup.load(Path(SCENARIOS) / "plant_medium.toml")


class Policy(EdgePolicy):
    """An EdgePolicy with just the state it reads."""

    def __init__(self, setup: MissionSetup, group: str) -> None:
        self.domain, self.config, self.group = setup.domain, setup.config, group
        self.robot_types = {r.robot_id: r.robot_type for r in setup.config.members(group)}
        self.healthy = set(self.robot_types)
        self.reserved_skills = dict(RESERVED)
        self.task_groups: dict[str, tuple[str, str]] = {}
        self.instances: dict[str, Any] = {}

    def queue(self, group: str, count: int, task_type: str = "trapped_person") -> None:
        for k in range(count):
            task_id = f"{group}_q{k}"
            self.task_groups[task_id] = (group, "executing")
            self.instances[task_id] = SimpleNamespace(task_type=task_type)


def rescue(x: float, y: float) -> EdgeTask:
    return EdgeTask("new", "trapped_person", "tp_1", (x, y))


def test_dogs_keep_their_scarce_skills_while_others_can_inspect() -> None:
    """With unreserved robots covering inspection, a dog is offered only its own skills and
    debris clearing (the step before its rescue, at the same casualty)."""
    dog = sorted(domain().robot_types["dog"].skills)
    others = set().union(*(domain().robot_types[t].skills for t in ("uheli", "uav", "ugv", "tugv")))
    offered = offered_skills("dog", dog, RESERVED, others)
    assert offered == ["cleanup", "fixing", "operation", "rescue"]


def test_a_dog_takes_a_skill_nobody_else_left_has() -> None:
    """If no alive unreserved member has a dog skill (they died), the dog is offered it."""
    dog = sorted(domain().robot_types["dog"].skills)
    offered = offered_skills("dog", dog, RESERVED, covered=set())
    assert offered == dog
    some = {"inspection"}
    assert "inspection" not in offered_skills("dog", dog, RESERVED, some)
    assert set(offered_skills("dog", dog, RESERVED, some)) == set(dog) - some


def test_losing_one_multirotor_keeps_the_dogs_reserved(setup: MissionSetup) -> None:
    """g1 loses a multirotor: others still inspect, so the dogs stay on rescue/fix/valves
    and clearing."""
    policy = Policy(setup, "g1")
    policy.healthy.discard("g1_uav1")
    dog = sorted(domain().robot_types["dog"].skills)
    offered = offered_skills("dog", dog, RESERVED, policy.covered_skills())
    assert offered == ["cleanup", "fixing", "operation", "rescue"]
    policy.healthy = {r for r in policy.healthy if policy.robot_types[r] == "dog"}
    assert policy.covered_skills() == set()  # only dogs left: they get everything


def test_a_lone_inspector_does_not_cover_a_two_robot_inspection(setup) -> None:  # type: ignore[no-untyped-def]
    """Table S3 inspections take two robots: one multirotor left does not cover it, so
    the dogs are offered inspection too; a lone helicopter covers only its search."""
    policy = Policy(setup, "g1")
    policy.healthy = {"g1_uav1", "g1_dog1", "g1_dog2"}
    covered = policy.covered_skills()
    assert "inspection" not in covered and "monitoring" not in covered
    assert "liquid_spray" in covered  # one robot sprays
    dog = sorted(domain().robot_types["dog"].skills)
    assert "inspection" in offered_skills("dog", dog, RESERVED, covered)
    policy.healthy = {"g1_uheli1", "g1_dog1"}
    assert policy.covered_skills() == {"global_exploration"}


def test_a_rescue_next_to_a_busy_dog_stays_rather_than_walking_across_the_plant(setup) -> None:  # type: ignore[no-untyped-def]
    """g4 (one dog, one rescue ahead) keeps a rescue at its base: the nearest other group
    (g3, 340 m: ~75 s for its dog) would start it sooner, but by less than the margin."""
    policy = Policy(setup, "g4")
    policy.queue("g4", 1)
    task = rescue(260.0, 740.0)
    assert policy.overload(task) == ("", "")


def test_a_deep_queue_is_handed_to_a_group_that_starts_clearly_sooner(setup) -> None:  # type: ignore[no-untyped-def]
    """g4 with 5 rescues queued on its one dog hands on a rescue; the reason names the
    group that would start it soonest and both estimates."""
    policy = Policy(setup, "g4")
    policy.queue("g4", 5)
    task = rescue(260.0, 740.0)
    reason, target = policy.overload(task)
    assert reason.startswith("overloaded: 6 tasks need")
    needed = [skill for skill, _ in domain().feature_types["trapped_person"].required_skills]
    here = policy._task_start("g4", needed, task)
    assert here >= 5 * HOLDER_TASK_S  # five rescues ahead of it on one dog
    starts = {g: policy._task_start(g, needed, task) for g in ("g1", "g2", "g3", "g5")}
    best = min(starts, key=lambda g: starts[g])
    assert here - starts[best] >= HANDOFF_MARGIN_S and f"{best} would start in" in reason
    assert target == best


def test_a_task_handed_over_once_is_not_handed_on(setup) -> None:  # type: ignore[no-untyped-def]
    """The deep queue that hands a fresh rescue on keeps one another group gave up (the
    plan's `tried`): each edge judges the others' queues from its own view, and a chain of
    hand-offs ended with every group tried and the task failed."""
    from dataclasses import replace

    policy = Policy(setup, "g4")
    policy.queue("g4", 5)
    assert policy.overload(rescue(260.0, 740.0))[0]
    assert policy.overload(replace(rescue(260.0, 740.0), tried=("g5",))) == ("", "")


def test_no_hand_off_below_the_queue_threshold_or_without_holders(setup) -> None:  # type: ignore[no-untyped-def]
    """One queued task per dog is normal; a group with no healthy dog never hands on
    for that reason (it escalates on missing skills instead)."""
    policy = Policy(setup, "g4")
    policy.queue("g4", 1)
    assert policy.overload(rescue(260.0, 740.0)) == ("", "")
    policy.healthy.discard("g4_dog1")
    policy.queue("g4", 6, task_type="damaged_tank")  # fixing is the dogs' too
    assert "rescue" not in policy.overload(rescue(260.0, 740.0))[0]


def test_one_dog_counts_rescues_and_repairs_alike(setup) -> None:  # type: ignore[no-untyped-def]
    """A tank repair (fixing) queues behind the rescues on the group's one dog: the load
    of a reserved skill counts every task of the dog's skill family."""
    policy = Policy(setup, "g5")
    policy.queue("g5", 2)  # two rescues
    assert policy._load("g5", "fixing") == 2 and policy._load("g5", "rescue") == 2
    assert policy._load("g5", "inspection") == 2  # unreserved: the tasks needing it
    tank = EdgeTask("tank", "damaged_tank", "tank_1", (911.0, 552.0))
    reason, target = policy.overload(tank)
    assert reason.startswith("overloaded: 3 tasks need") and target
