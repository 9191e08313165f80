"""Solvability: an oracle dispatcher that knows the truth completes every task of each shipped
scenario with the paper swarm, and the run flows through the store and the report."""

from __future__ import annotations

import json
import math

import pytest

from ltlswarm.actors.cloud.store import Store, TaskRecord
from ltlswarm.actors.recorder.report import RunRecorder, write_report
from ltlswarm.planners.world import World, load_swarm
from ltlswarm.planners.world.effects import plan_steps

from helpers.world_helpers import SCENARIOS, domain


def _available(world: World, task, now: float) -> frozenset[str]:
    """Resource types usable for `task` now: portable ones anywhere, fixed ones nearby."""
    found = set()
    for feature in world.features.values():
        if feature.kind != "resource" or not world._present(feature, now):
            continue
        fixed = not domain().resources[feature.type].portable
        if not fixed or math.dist(feature.position, task.position) <= (
            world.scenario.control_radius_m
        ):
            found.add(feature.type)
    return frozenset(found)


@pytest.mark.parametrize("difficulty", ["easy", "medium", "hard"])
def test_oracle_dispatcher_completes_every_task(tmp_path, difficulty: str) -> None:
    """Every task feature gets done by robots of the nearest group with table S3 counts."""
    world = World.from_config(SCENARIOS / f"plant_{difficulty}.toml", domain())
    swarm = load_swarm(SCENARIOS / "swarm_paper.toml", domain())
    bases = {g: robots[0].start for g, robots in swarm.groups.items()}
    recorder = RunRecorder()
    recorder.set_meta(scenario=world.scenario.name, duration_s=world.scenario.duration_s)
    for robot in swarm.robots:
        recorder.robot(robot.id, robot.type, robot.group)
    store = Store(tmp_path / "cloud.db")
    for now in range(0, 661, 10):
        for appeared in world.step(float(now)):
            if appeared.kind != "task":
                continue
            task = world.features[appeared.feature_id]
            group = min(bases, key=lambda g: math.dist(bases[g], task.position))
            recorder.task_found(task.feature_id, task.type, group, float(now))
            store.upsert_task(
                TaskRecord(
                    task.feature_id,
                    task.type,
                    "allocated",
                    group,
                    created_at=float(now),
                    updated_at=float(now),
                )
            )
            steps = plan_steps(world.scenario.effects, task.type, _available(world, task, now))
            assert steps is not None, task
            for i, (skill, resource) in enumerate(steps):
                count = domain().feature_types[task.type].robot_count(skill, 1)
                team = [
                    r.id
                    for r in swarm.groups[group]
                    if skill in domain().robot_types[r.type].skills
                ][:count]
                result = world.apply(skill, resource, task.feature_id, team, float(now) + i)
                assert result.ok, result.cause
                for robot in team:
                    recorder.subtask_started(
                        f"{task.feature_id}.{i}", task.feature_id, robot, skill, now + i
                    )
                    recorder.subtask_finished(f"{task.feature_id}.{i}", robot, now + i + 1)
            recorder.task_completed(task.feature_id, float(now) + len(steps))
            store.set_task_state(task.feature_id, "completed", float(now) + len(steps))
    status = world.feature_status(660.0)
    tasks = [s for s in status.values() if s.kind == "task"]
    assert all(s.state == "completed" for s in tasks)
    store.close()
    with Store(tmp_path / "cloud.db") as reopened:
        assert len(reopened.tasks(state="completed")) == len(tasks)
    recorder.world_snapshot(world.snapshot(660.0))
    paths = write_report(recorder.data(), tmp_path / "report")
    report = json.loads(paths["json"].read_text())
    assert report["tasks"]["found"] == len(tasks) and report["tasks"]["success_rate"] == 1.0
