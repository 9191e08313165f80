"""The edge gives a task up through the dispatcher's `withdraw_task`: after a false
detection and when the cloud drops the task from its plan; nothing more of it is sent."""

from __future__ import annotations

import pytest

from helpers.edge_rig import edge_rig
from helpers.mission_helpers import feature, small_scenario

pytestmark = pytest.mark.virtual_time


def scenario(tmp_path):
    return small_scenario(tmp_path, feature("f001", "trapped_person", 150, 150))


def _sent_for(rig, task_id: str) -> list[str]:
    return [d.dispatch_id for d in rig.dispatched() if d.subtask.task_id == task_id]


def false_detection(dispatch):
    return "failed", f"{dispatch.subtask.skill} has no use on water"


async def test_a_false_detection_withdraws_the_task(tmp_path) -> None:
    """The world says the target is a resource: the task fails and is withdrawn, so none
    of its other subtasks is dispatched afterwards."""
    async with edge_rig(scenario(tmp_path), policy=false_detection) as rig:
        rig.see("g1_uav1", "f001", "trapped_person", 150, 150)
        await rig.until(lambda: rig.cloud.states().get("f001") == "failed", within=15.0)
        await rig.until(lambda: bool(rig.core.dispatcher.withdrawals))
        (withdrawal,) = rig.core.dispatcher.withdrawals
        assert (withdrawal.task, withdrawal.reason) == ("f001", "false detection")
        states = rig.core.dispatcher.state
        assert all(states[s] == "abandoned" for s in withdrawal.abandoned)
        sent = _sent_for(rig, "f001")
        await rig.until(lambda: not rig.core.dispatcher.running, within=5.0)
        assert _sent_for(rig, "f001") == sent
        assert "false detection" in next(
            s.detail for s in rig.cloud.statuses if s.task_id == "f001" and s.state == "failed")


async def test_a_task_the_cloud_drops_from_the_plan_is_withdrawn(tmp_path) -> None:
    """A newer plan revision without the task: cancelled and withdrawn while its first
    subtask runs; the running one is left to its robots, the rest is never sent."""
    async with edge_rig(scenario(tmp_path), delay=3.0) as rig:
        rig.see("g1_uav1", "f001", "trapped_person", 150, 150)
        await rig.until(lambda: bool(rig.core.dispatcher.running), within=15.0)
        rig.cloud.plans["g1"].clear()
        rig.cloud.publish_plan("g1")
        await rig.until(lambda: bool(rig.core.dispatcher.withdrawals))
        (withdrawal,) = rig.core.dispatcher.withdrawals
        assert (withdrawal.task, withdrawal.reason) == ("f001", "cancelled")
        assert withdrawal.running and withdrawal.abandoned
        sent = _sent_for(rig, "f001")
        await rig.until(lambda: not rig.core.dispatcher.running, within=10.0)
        assert _sent_for(rig, "f001") == sent
        assert rig.core.tasks["f001"].state == "cancelled"
