"""The mission edge end to end with a scripted cloud: plan -> schemes -> dispatch -> done."""

from __future__ import annotations

import pytest

from ltlswarm.actors.deploy.builder import MissionSetup

from helpers.mission_helpers import (
    AnsweringOperator,
    ScriptedCloud,
    feature,
    run_mission,
    small_scenario,
)


@pytest.mark.virtual_time
async def test_two_tasks_complete_through_the_edge(tmp_path) -> None:
    """A gas flame next to water and a trapped person are found, planned, done in the world."""
    features = (
        feature("f001", "alkane_gas_flame", 150, 150)
        + feature("f002", "water", 170, 150)
        + feature("f003", "trapped_person", 120, 180)
    )
    setup = MissionSetup.load(small_scenario(tmp_path, features), speedup=20.0,
                             solver_seconds=2.0)
    cloud = ScriptedCloud(setup)
    operator = AnsweringOperator(setup)
    done = {"f001", "f003"}

    def finished(run) -> bool:
        return all(cloud.states().get(t) == "completed" for t in done)

    run = await run_mission(setup, {"cloud": lambda: cloud, "operator": lambda: operator},
                            finished, run_dir=tmp_path, limit_s=40.0)
    states = cloud.states()
    assert states.get("f001") == "completed" and states.get("f003") == "completed", states
    truth = setup.world.feature_status()
    assert truth["f001"].state == "completed" and truth["f003"].state == "completed"
    sequence = [s.state for s in cloud.statuses if s.task_id == "f003"]
    assert sequence[:2] == ["assigned", "generating"] and sequence[-1] == "completed"
    modules = {t.module for t in cloud.timings}
    assert {"context_analysis", "detection", "subtask_generation", "subtask_assignment"} <= modules
    assert "new_resource_type" in cloud.event_kinds()
    assert not run.supervisor.failures
