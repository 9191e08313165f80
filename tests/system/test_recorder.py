"""The recorder actor builds the report from traffic only (in-memory bus, virtual time)."""

from __future__ import annotations

import asyncio
import json

import pytest

from ltlswarm.actors.cloud.actor import CloudActor
from ltlswarm.actors.operator.actor import OperatorActor
from ltlswarm.actors.recorder.actor import RecorderActor
from ltlswarm.actors.runtime.actor import Actor
from ltlswarm.protocols.keys import KeySpace
from ltlswarm.protocols.messages import (
    AdaptationEvent,
    Dispatch,
    GroupPlan,
    OperatorRequest,
    OperatorResponse,
    PlannedTask,
    Position,
    Progress,
    Subtask,
)
from ltlswarm.protocols.mission import MissionStatus, ModuleTiming, TraceEvent
from ltlswarm.protocols.operator_script import ScriptedOperator
from ltlswarm.protocols.telemetry import RobotState

from helpers.cloud_helpers import (
    Probe,
    Running,
    cloud_settings,
    fast_clock,
    small_swarm,
    two_sessions,
)

pytestmark = [pytest.mark.virtual_time, pytest.mark.timeout(60)]


class Talker(Actor):
    """An actor that is alive and answers StatusQuery (like every real actor)."""

    role = "robot"


async def _until(predicate, timeout: float = 10.0):
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout
    while not predicate():
        assert loop.time() < deadline, "condition not met in time"
        await asyncio.sleep(0.02)


async def test_report_from_scripted_traffic(tmp_path):
    """Every traffic kind lands in the right report field; statuses add message counts."""
    keys = KeySpace("rec-traffic")
    clock = fast_clock(10.0)
    async with two_sessions() as (first, second):
        running = Running()
        recorder = running.start(RecorderActor(keys=keys, clock=clock,
                                               robots={"r1": ("uav", "g1")}), first)
        probe = running.start(Probe(keys, clock), second)
        talker = running.start(Talker("r1", keys=keys, clock=clock), second)
        gone = running.start(Talker("r2", keys=keys, clock=clock), second)
        await _until(lambda: {"r1", "r2", "probe"} <= set(recorder.seen_alive))
        await running.stop(gone)
        send = probe.publish
        probe.task("T1", "trapped_person", 1.0, 2.0, "r1")
        probe.task("T2", "alkane_gas_flame", 3.0, 2.0, "r1")
        probe.task("T3", "damaged_tank", 5.0, 2.0, "r1")  # never planned nor done
        await asyncio.sleep(0.1)
        plan = GroupPlan(plan_id="g1.r1", group_id="g1", mission_id="m1", issued_at=1.0,
                         tasks=(PlannedTask(task_id="T1", proposition="tp_1", earliest_start=0,
                                            expected_end=9),
                                PlannedTask(task_id="T2", proposition="af_1", earliest_start=0,
                                            expected_end=9, after=("T1",))))
        send(keys.group_plan("g1"), plan)
        send(keys.group_plan("g1"), plan)  # a repeat assigns nothing new
        subtask = Subtask(subtask_id="s1", task_id="T1", skill="rescue")
        send(keys.dispatch("g1", "r1"), Dispatch(dispatch_id="d1", robot_id="r1", group_id="g1",
                                                 subtask=subtask, start_at=2.0))
        await asyncio.sleep(0.1)
        for state, t in (("running", 2.0), ("running", 2.5), ("succeeded", 6.0)):
            send(keys.robot_progress("r1"), Progress(robot_id="r1", subtask_id="s1",
                                                     task_id="T1", state=state, fraction=0.5,
                                                     time=t))
        probe.status("T1", "g1", "running")
        probe.status("T1", "g1", "completed")
        probe.status("T2", "g1", "failed", detail="no water anywhere")
        send(keys.event("robot_failure"), AdaptationEvent(
            event_id="e1", kind="robot_failure", source="edge-g1", subject="r2", time=3.0))
        now = probe.now()
        for request_id, deadline in (("q1", now + 100), ("q2", now + 0.5), ("q3", now + 0.5)):
            send(keys.operator_requests("g1"), OperatorRequest(
                request_id=request_id, group_id="g1", kind="scheme_confirmation", prompt="?",
                subject="T1", time=now, deadline=deadline))
        send(keys.operator_responses("g1"), OperatorResponse(
            request_id="q1", operator_id="op", decision="accept", choice="accept",
            time=now + 2.0))
        send(keys.operator_responses("g1"), OperatorResponse(
            request_id="q3", operator_id="op", decision="reject", choice="reject",
            time=now + 5.0))  # too late: the default stands
        for status, distance in (("pending", 4.0), ("violated", None), ("violated", None)):
            send(keys.mission_status(), MissionStatus(mission_id="m1", status=status, time=5.0,
                                                      distance=distance, detail="by T2 early"))
        # a declared mission and the cloud's trace: the hazard starts before the rescue
        send(keys.mission_status(), MissionStatus(
            mission_id="rescue_first", status="pending", time=0.0, declared=True,
            formula="G(found_tp -> (!start_af W (start_tp | ended_tp)))"))
        for seq, (task, kind_of, kind, at) in enumerate((
                ("T1", "tp", "found", 1.0), ("T2", "af", "found", 2.0),
                ("T2", "af", "start", 3.0), ("T2", "af", "start", 3.0))):  # a repeat
            send(keys.trace(), TraceEvent(task_id=task, task_type=kind_of, kind=kind,
                                          time=at, seq=min(seq, 2)))
        for module, seconds in (("task_reasoning", 0.2), ("task_reasoning", 0.4),
                                ("monitoring", 0.01)):
            send(keys.metrics("cloud"), ModuleTiming(actor_id="cloud", module=module,
                                                     duration_s=seconds, time=4.0))
        for step in range(30):  # 3 simulated seconds of 10 Hz states: kept at 1 Hz
            send(keys.robot_state("r1"), RobotState(
                robot_id="r1", group_id="g1", robot_type="uav", time=10.0 + step * 0.1,
                position=Position(x=10.0 * step, y=0.0)))
            await asyncio.sleep(clock.wall_delay(0.1))
        probe.bus.put_raw(keys.robot_progress("r1"), b"\xc1not msgpack", block=True)
        await _until(lambda: len(recorder.recorder._paths.get("r1", ())) >= 3
                     and sum(recorder.metrics.rejected.values()) >= 1)
        await asyncio.sleep(0.3)
        data = await recorder.finish(tmp_path / "report", scenario="unit", seed=1)
        await running.stop_all()
    assert recorder.counts() == (3, 1, 1)
    report = json.loads((tmp_path / "report" / "report.json").read_text())
    assert (tmp_path / "report" / "report.html").exists()
    tasks = {t["task_id"]: t for t in report["tasks"]["list"]}
    assert tasks["T1"]["status"] == "completed" and tasks["T1"]["group"] == "g1"
    assert tasks["T2"]["status"] == "failed" and tasks["T2"]["cause"] == "no water anywhere"
    assert tasks["T3"]["cause"] == "open at the end of the mission (not allocated)"
    assert report["subtasks"]["by_skill"] == {"rescue": 1}
    assert report["subtasks"]["completed"] == 1
    assert report["events"]["by_kind"] == {"robot_failure": 1}
    assert report["operator"]["by"] == {"operator": 1, "default": 2}
    assert report["ltl"]["planning_violations"]["count"] == 1  # m1, once
    assert report["ltl"]["violations"] == 1  # the declared mission, judged on the trace
    (mission,) = report["ltl"]["missions"]
    assert mission["name"] == "rescue_first" and mission["verdict"] == "violated"
    assert [e["event"] for e in mission["violations"][0]["prefix"]] == [
        "found_tp", "found_af", "start_af"]
    assert len(report["ltl"]["trace"]) == 3
    assert report["modules"]["task_reasoning"]["invocations"] == 2
    assert report["modules"]["task_reasoning"]["mean_s"] == pytest.approx(0.3)
    assert [len(data.trajectories["r1"])] == [3]
    assert report["messages"]["rejected_by_reason"].get("not_msgpack", 0) >= 1
    # what r1 had sent when it answered (its ActorStatus reply itself is counted after)
    assert report["messages"]["sent_by_kind"]["robot"] == talker.metrics.sent_total - 1
    assert report["meta"]["status_unanswered"] == ["r2"]
    assert report["meta"]["scenario"] == "unit"


async def test_report_of_a_cloud_run_matches_the_cloud(tmp_path):
    """Cloud + operator + recorder: the report shows what the cloud did, read off the wire."""
    roster = small_swarm("rec-cloud")
    keys, clock = roster.keys, fast_clock(roster.speedup)
    async with two_sessions() as (first, second):
        running = Running()
        recorder = running.start(RecorderActor(keys=keys, clock=clock), second)
        script = ScriptedOperator.from_config({"new_task_type": {"delay_s": 1.0}})
        running.start(OperatorActor(keys=keys, clock=clock, script=script), second)
        settings = cloud_settings(roster, batch_window_s=1.0, allocation_budget_s=0.1)
        cloud = running.start(CloudActor(roster, settings, store_path=tmp_path / "cloud.sqlite",
                                         clock=clock), first)
        probe = running.start(Probe(keys, clock), second)
        await _until(lambda: {"cloud", "operator", "probe"} <= set(recorder.seen_alive))
        await asyncio.sleep(0.3)
        probe.task("T1", "trapped_person", 1.0, 2.0, "g1_uav0")
        probe.task("T2", "poisoned_person", 3.0, 2.0, "g1_uav0")
        await _until(lambda: len(recorder._group_of) == 2)
        for task_id in ("T1", "T2"):
            probe.status(task_id, cloud.core.tasks[task_id].group, "completed")
        await _until(lambda: len(recorder.completed) == 2)
        await asyncio.sleep(0.3)
        data = await recorder.finish(None)
        await running.stop_all()
    assert {t.task_id: (t.status, t.group) for t in data.tasks} == {
        t: ("completed", cloud.core.tasks[t].group) for t in ("T1", "T2")}
    modules = {m: len(v) for m, v in data.module_durations.items()}
    assert modules == cloud.core.module_counts  # every invocation the cloud timed
    assert [p[2] for p in data.automata["m1"]][-1] == "satisfied"
    assert sorted(o["by"] for o in data.operator) == ["operator", "operator"]
    assert {e["kind"] for e in data.events} == {"new_task_type"}
    assert 0 < data.messages_sent["cloud"] <= cloud.metrics.sent_total
