"""Progress handling of the edge: a task the world confirms done sends no follow-up steps."""

from __future__ import annotations

import asyncio

import pytest

from helpers.edge_rig import edge_rig
from helpers.mission_helpers import feature, small_scenario

pytestmark = pytest.mark.virtual_time

ACTIONS = ("liquid_spray", "operation", "gas_spray", "solid_spray")


def world_confirms(dispatch):  # type: ignore[no-untyped-def]
    """Actions put the fire out (the world's `completed`); everything else just succeeds."""
    if dispatch.subtask.skill in ACTIONS:
        return "succeeded", "completed"
    return "succeeded", ""


async def test_a_confirmed_completion_withdraws_before_the_replan(tmp_path) -> None:
    """The spray puts the fire out: the task completes and its monitoring is never sent
    (the withdrawal comes before the re-plan that would have dispatched it)."""
    features = feature("f002", "water", 310, 300) + feature("f003", "alkane_gas_flame", 300, 300)
    async with edge_rig(small_scenario(tmp_path, features), policy=world_confirms) as rig:
        rig.see("g1_uav1", "f002", "water", 310, 300)
        rig.see("g1_uav1", "f003", "alkane_gas_flame", 300, 300)
        await rig.until(lambda: rig.cloud.states().get("f003") == "completed", within=20.0)
        await asyncio.sleep(1.0)  # a follow-up would be dispatched by now
        sent = [d.subtask for d in rig.dispatched()]
        skills = [s.skill for s in sent if s.task_id == "f003"]
        assert any(skill in ACTIONS for skill in skills)
        assert "monitoring" not in skills, skills


def searches_fail(dispatch):  # type: ignore[no-untyped-def]
    if dispatch.subtask.skill.endswith("exploration"):
        return "failed", f"exploration_timeout: no {dispatch.subtask.resource} found"
    return "succeeded", ""


async def test_a_recalled_order_is_taken_back_from_its_robot(tmp_path) -> None:
    """A search fails while a step after it was already sent ahead (its robot travels and
    waits): the step is recalled and its robot gets a DispatchCancel for exactly that
    order, so it stops instead of acting where nothing can happen."""
    features = feature("f003", "alkane_gas_flame", 300, 300)

    def delay(dispatch) -> float:  # type: ignore[no-untyped-def]
        # a step sent ahead waits for its predecessors (as a robot would at the site): it
        # answers after the search has failed, never before (the race made this flaky)
        return 1.0 if dispatch.subtask.skill.endswith("exploration") else 3.0

    async with edge_rig(small_scenario(tmp_path, features), policy=searches_fail,
                        delay=delay) as rig:
        rig.see("g1_uav1", "f003", "alkane_gas_flame", 300, 300)
        await rig.until(lambda: any(r.cancels for r in rig.robots.values()), within=20.0)
        for robot in rig.robots.values():
            sent = {d.dispatch_id: d for d in robot.dispatches}
            for cancel in robot.cancels:
                assert cancel.robot_id == robot.actor_id and cancel.dispatch_id in sent
                assert cancel.reason.startswith("recalled: ")
                assert not sent[cancel.dispatch_id].subtask.skill.endswith("exploration")
