"""Focused tests per event trigger: which modules of the edge each one wakes (ModuleTiming
counts by module and trigger), and bad input the edge must survive."""

from __future__ import annotations

import pytest

from helpers.edge_rig import edge_rig
from helpers.mission_helpers import feature, small_scenario

pytestmark = pytest.mark.virtual_time


def scenario(tmp_path):
    features = (
        feature("f001", "trapped_person", 150, 150)
        + feature("f002", "water", 160, 150)
        + feature("f003", "alkane_gas_flame", 300, 300)
    )
    return small_scenario(tmp_path, features)


async def test_new_task_wakes_detection_generation_and_assignment(tmp_path) -> None:
    """A confident task sighting: detection once, then generation and assignment; done."""
    async with edge_rig(scenario(tmp_path)) as rig:
        rig.see("g1_uav1", "f001", "trapped_person", 150, 150)
        await rig.until(lambda: rig.cloud.states().get("f001") == "completed", within=15.0)
        assert rig.counts("detection") == 1
        assert rig.counts("subtask_generation", "group_plan") == 1
        assert rig.counts("subtask_assignment", "group_plan") == 1
        assert rig.counts("subtask_assignment", "progress") >= 3  # one per finished step
        assert rig.counts("subtask_generation") == 1  # nothing else regenerated
        states = [s.state for s in rig.cloud.statuses if s.task_id == "f001"]
        assert states[:3] == ["assigned", "generating", "scheduled"]


async def test_resources_wake_context_analysis_only(tmp_path) -> None:
    """A new resource type, then a new instance: events, reports, no planning module."""
    async with edge_rig(scenario(tmp_path)) as rig:
        before = rig.counts("subtask_assignment")
        rig.see("g1_uav1", "f002", "water", 160, 150)
        await rig.until(lambda: "new_resource_type" in rig.cloud.event_kinds())
        rig.see("g1_uav2", "f009", "water", 10, 10)
        await rig.until(lambda: "new_resource_instance" in rig.cloud.event_kinds())
        assert rig.counts("context_analysis") == 2
        assert rig.counts("subtask_generation") == 0
        assert rig.counts("subtask_assignment") == before
        assert set(rig.core.analyzer.resources["water"]) == {"f002", "f009"}


async def test_robot_failure_wakes_assignment_not_generation(tmp_path) -> None:
    """A member's token vanishing: robot_failure event and one re-assignment, no generation."""
    async with edge_rig(scenario(tmp_path)) as rig:
        await rig.robots["g1_ugv1"].stop()
        await rig.until(lambda: "robot_failure" in rig.cloud.event_kinds())
        await rig.until(lambda: rig.counts("subtask_assignment", "robot_failure") == 1)
        assert "g1_ugv1" not in rig.core.dispatcher.robots
        assert rig.counts("subtask_generation") == 0


def fail_explorations(dispatch):
    if dispatch.subtask.skill.endswith("exploration"):
        return "failed", f"exploration_timeout: no {dispatch.subtask.resource} found"
    return "succeeded", ""


async def test_exploration_timeout_switches_scheme(tmp_path) -> None:
    """Exploration fails: event, operator asked, the dispatcher moves to another scheme."""
    async with edge_rig(scenario(tmp_path), policy=fail_explorations) as rig:
        rig.see("g1_uav1", "f003", "alkane_gas_flame", 300, 300)  # no valve or water known
        await rig.until(lambda: "exploration_timeout" in rig.cloud.event_kinds(), within=15.0)
        await rig.until(lambda: rig.counts("subtask_assignment", "exploration_timeout") >= 1)
        kinds = [r.kind for r in rig.operator.requests]
        await rig.until(lambda: "exploration_failure" in [r.kind for r in rig.operator.requests])
        assert "scheme_confirmation" in kinds

        def searched() -> set[str | None]:
            return {d.subtask.resource for d in rig.dispatched()
                    if d.subtask.skill.endswith("exploration")}

        explored = searched()
        await rig.until(lambda: len(searched()) == 2, within=15.0)
        assert explored  # the first scheme's search ran before the switch


async def test_malformed_observations_are_rejected_and_the_edge_carries_on(tmp_path) -> None:
    """Garbage and schema-invalid payloads are counted as rejected; the next one works."""
    import msgpack

    async with edge_rig(scenario(tmp_path)) as rig:
        key = rig.setup.roster.keys.robot_observation("g1_uav1")
        rig.bus.put(key, b"\xc1garbage")
        body = {
            "observation_id": "x",
            "robot_id": "g1_uav1",
            "feature_type": "water",
            "kind": "nonsense",
            "position": {"x": "a"},
            "time": -1,
        }
        rig.bus.put(key, msgpack.packb({"v": 1, "type": "observation", "body": body}))
        await rig.until(lambda: sum(rig.edge.metrics.rejected.values()) >= 2)
        rig.see("g1_uav1", "f002", "water", 160, 150)
        await rig.until(lambda: "new_resource_type" in rig.cloud.event_kinds())


async def test_an_absent_operator_gets_safe_defaults(tmp_path) -> None:
    """Nobody answers: the low-confidence detection is confirmed and the scheme accepted
    at their deadlines, and the task still gets done."""
    async with edge_rig(scenario(tmp_path), operator=False, speedup=40.0) as rig:
        rig.see("g1_uav1", "f001", "trapped_person", 150, 150, confidence=0.5)
        await rig.until(lambda: rig.cloud.states().get("f001") == "completed", within=20.0)
        resolutions = {r.kind.value: (r.by, r.choice) for r in rig.core.desk.resolutions}
        assert resolutions["low_confidence_detection"] == ("default", "confirm")
        assert resolutions["scheme_confirmation"] == ("default", "accept")


async def test_new_resource_type_regenerates_a_waiting_task(tmp_path) -> None:
    """A gas flame waits (both multirotors are busy inspecting another fire; the dog is
    kept for what only it can do) with a scheme that searches for a valve; the first valve
    seen nearby regenerates its schemes, nothing else."""
    members = ("g1_uav1", "g1_uav2", "g1_dog1")
    async with edge_rig(scenario(tmp_path), robots=members, delay=60.0) as rig:
        rig.see("g1_uav1", "f004", "alkane_gas_flame", 170, 150)  # both uavs inspect it
        busy = ("g1_uav1", "g1_uav2")
        await rig.until(lambda: all(rig.robots[r].dispatches for r in busy), within=15.0)
        rig.see("g1_uav1", "f003", "alkane_gas_flame", 300, 300)
        await rig.until(lambda: rig.counts("subtask_generation", "group_plan") == 2)
        await rig.until(lambda: rig.core.tasks["f003"].scheme_index == 0)
        schemes = rig.core.tasks["f003"].schemes
        assert all(any(s.kind == "exploration" for s in sc.steps) for sc in schemes)
        rig.see("g1_uav1", "f010", "valve", 320, 300)
        await rig.until(lambda: rig.counts("subtask_generation", "new_resource_type") == 1)
        regenerated = rig.core.tasks["f003"].schemes
        steps = [s for sc in regenerated for s in sc.steps]
        assert not any(s.kind == "exploration" and s.resource == "valve" for s in steps)
        assert any(not any(s.kind == "exploration" for s in sc.steps) for sc in regenerated)
        assert rig.counts("subtask_generation") == 3  # two tasks, one regeneration
        assert rig.counts("detection") == 2


async def test_the_plan_s_waiting_tasks_weigh_a_task_s_subtasks(tmp_path) -> None:
    """A task two others wait for (GroupPlan `blocks`) weighs 3 in the assignment; a new
    revision with nobody waiting brings it back to 1."""

    def priorities(rig) -> set[float]:
        return {s.priority for s in rig.core.dispatcher.subtasks.values() if s.task == "f001"}

    async with edge_rig(scenario(tmp_path)) as rig:
        rig.cloud.blocks["f001"] = 2
        rig.see("g1_uav1", "f001", "trapped_person", 150, 150)
        await rig.until(lambda: bool(priorities(rig)), within=15.0)
        assert priorities(rig) == {3.0}
        rig.cloud.blocks["f001"] = 0
        rig.cloud.publish_plan("g1")
        await rig.until(lambda: priorities(rig) == {1.0})


async def test_group_status_says_when_each_member_is_free(tmp_path) -> None:
    """While a subtask runs, its robots' GroupStatus `free_at` lies at or after its planned
    end; a member with nothing dispatched or planned is free now."""
    async with edge_rig(scenario(tmp_path)) as rig:
        rig.see("g1_uav1", "f001", "trapped_person", 150, 150)
        await rig.until(lambda: bool(rig.core.dispatcher.running), within=15.0)
        running = dict(rig.core.dispatcher.running)
        status = rig.core.group_status()
        free_at = {m.robot_id: m.free_at for m in status.members}
        busy = {r for run in running.values() for r in run.robots}
        for run in running.values():
            for robot in run.robots:
                assert free_at[robot] is not None and free_at[robot] >= run.end - 1e-6
        planned = {r for e in rig.core.dispatcher.plan.schedule for r in e.robots}
        idle = set(rig.core.dispatcher.robots) - busy - planned
        assert idle and all(free_at[r] == pytest.approx(status.time, abs=1.0) for r in idle)
        assert max(free_at[r] for r in busy) > status.time
