"""The mission cloud actor on the in-memory bus in virtual time, driven by a scripted test
actor (the core's decisions alone: tests/cloud/test_cloud_core.py)."""

from __future__ import annotations

import asyncio

import pytest

from ltlswarm.actors.cloud.actor import CloudActor
from ltlswarm.actors.cloud.store import Store
from ltlswarm.planners.cloud.core import CloudCore
from ltlswarm.protocols.messages import (
    AdaptationEvent,
    GroupPlan,
    OperatorRequest,
    OperatorResponse,
)
from ltlswarm.protocols.mission import MissionStatus, ModuleTiming, TaskStatus

from helpers.cloud_helpers import (
    Probe,
    Running,
    cloud_settings,
    fast_clock,
    small_swarm,
    two_sessions,
)

pytestmark = [pytest.mark.virtual_time, pytest.mark.timeout(60)]
ASKING = {"ask_operator_new_types": True, "operator_timeouts": {"new_task_type": 3.0}}


class Rig:
    """A mission cloud on one session and a probe on the other."""

    def __init__(self, cloud_bus, probe_bus, tmp_path, **settings) -> None:
        self.roster = small_swarm("cloud-test")
        self.clock = fast_clock(self.roster.speedup)
        self.cloud_bus, self.probe_bus = cloud_bus, probe_bus
        self.store_path = tmp_path / "cloud.sqlite"
        self.options = {"batch_window_s": 2.0, "allocation_budget_s": 0.1,
                        "escalation_budget_s": 0.05, **settings}
        self.running = Running()
        self.probe = Probe(self.roster.keys, self.clock)
        self.cloud: CloudActor | None = None

    async def start(self) -> CloudCore:
        """A cloud on the rig's store, running; returns its core (what it knows)."""
        self.cloud = CloudActor(self.roster, cloud_settings(self.roster, **self.options),
                                store_path=self.store_path, clock=self.clock)
        self.running.start(self.cloud, self.cloud_bus)
        await self.probe.until(lambda: self.cloud.store is not None and self.cloud.subscribed)
        await asyncio.sleep(0.3)
        return self.cloud.core

    def plans(self, group: str | None = None) -> list[GroupPlan]:
        return self.probe.of(GroupPlan, lambda p: group is None or p.group_id == group)

    def latest_plans(self) -> dict[str, GroupPlan]:
        latest: dict[str, GroupPlan] = {}
        for plan in self.plans():
            if plan.revision >= latest.get(plan.group_id, plan).revision:
                latest[plan.group_id] = plan
        return latest

    def planned(self) -> dict[str, tuple]:
        """task id -> (group, PlannedTask) from every group's latest plan."""
        return {
            t.task_id: (group, t)
            for group, plan in self.latest_plans().items()
            for t in plan.tasks
        }

    def events(self, kind: str) -> list[AdaptationEvent]:
        return self.probe.of(AdaptationEvent, lambda e: e.kind == kind)

    def timings(self, module: str) -> list[ModuleTiming]:
        return self.probe.of(ModuleTiming, lambda m: m.module == module)


@pytest.fixture
async def rig(tmp_path, request):
    async with two_sessions() as (cloud_bus, probe_bus):
        settings = getattr(request, "param", {"ask_operator_new_types": False})
        made = Rig(cloud_bus, probe_bus, tmp_path, **settings)
        made.running.start(made.probe, probe_bus)
        await asyncio.sleep(0.2)
        try:
            yield made
        finally:
            await made.running.stop_all()


async def _three_tasks(rig: Rig) -> dict[str, tuple]:
    """tp, af and htlf near g1; wait until all three are planned."""
    rig.probe.task("T-tp", "trapped_person", 10.0, 5.0, "g1_uav0")
    rig.probe.task("T-af", "alkane_gas_flame", 20.0, 5.0, "g1_uav0")
    rig.probe.task("T-lf", "high_temp_liquid_flame", 30.0, 5.0, "g1_uav0")
    return await rig.probe.until(lambda: len(rig.planned()) == 3 and rig.planned())


async def test_batch_becomes_one_mission_with_precedence(rig):
    """Three new tasks form one batch mission; plans carry the S1 precedence in `after`."""
    await rig.start()
    planned = await _three_tasks(rig)
    after = {task_id: set(p.after) for task_id, (_, p) in planned.items()}
    assert after == {"T-tp": set(), "T-af": {"T-tp"}, "T-lf": {"T-tp", "T-af"}}
    props = {task_id: p.proposition for task_id, (_, p) in planned.items()}
    assert props == {"T-tp": "tp_1", "T-af": "af_1", "T-lf": "htlf_1"}
    statuses = await rig.probe.until(
        lambda: rig.probe.of(MissionStatus, lambda m: not m.declared))
    assert statuses[0].mission_id == "m1" and statuses[0].status == "pending"
    declared = {m.mission_id for m in rig.probe.of(MissionStatus, lambda m: m.declared)}
    assert declared == {"s1_response", "s1_rescue_first", "s1_alkane_first"}
    assert len({p.mission_id for p in rig.plans()}) == 1
    assert all(p.revision == 1 for p in rig.plans())
    assert len(rig.events("new_task_type")) == 3 and not rig.events("new_task_instance")
    assert len(rig.timings("task_comprehension")) == 3  # one template update per new type
    reasoning = rig.timings("task_reasoning")
    assert len(reasoning) == 1 and reasoning[0].trigger == "new_task_type"
    assert rig.timings("data_management")


async def test_new_instance_wakes_allocation_only(rig):
    """A further instance of a known type raises new_task_instance and no comprehension."""
    await rig.start()
    await _three_tasks(rig)
    comprehension = len(rig.timings("task_comprehension"))
    rig.probe.task("T-tp2", "trapped_person", 15.0, 8.0, "g2_uav0")
    await rig.probe.until(lambda: "T-tp2" in rig.planned())
    assert len(rig.timings("task_comprehension")) == comprehension
    assert [e.subject for e in rig.events("new_task_instance")] == ["T-tp2"]
    reasoning = rig.timings("task_reasoning")
    assert [t.trigger for t in reasoning] == ["new_task_type", "new_task_instance"]
    assert rig.planned()["T-tp2"][1].proposition == "tp_2"
    assert rig.planned()["T-tp2"][1].after == ()  # its own batch: nothing before it


async def test_completions_advance_the_monitor_to_satisfied(rig):
    """Completing tp, af, htlf in order drives the batch mission to satisfied."""
    await rig.start()
    planned = await _three_tasks(rig)
    for task_id in ("T-tp", "T-af", "T-lf"):
        rig.probe.status(task_id, planned[task_id][0], "completed")
        await asyncio.sleep(0.15)
    final = await rig.probe.until(
        lambda: rig.probe.of(MissionStatus, lambda m: m.status == "satisfied"))
    assert final[0].trace == ("tp_1", "af_1", "htlf_1")
    distances = [m.distance for m in rig.probe.of(MissionStatus, lambda m: not m.declared)]
    assert distances == sorted(distances, reverse=True) and distances[-1] == 0.0
    assert len(rig.timings("monitoring")) == 3
    assert not rig.events("plan_order_broken")


async def test_hazard_completed_before_rescue_is_a_violation_reported_with_its_slice(rig):
    """A hazard completing before its rescue started breaks S1: an ltl_violation with the
    offending slice, the moment the report arrives; the completion stands."""
    cloud = await rig.start()
    planned = await _three_tasks(rig)
    rig.probe.status("T-af", planned["T-af"][0], "completed")
    events = await rig.probe.until(lambda: rig.events("ltl_violation"))
    assert [e.subject for e in events] == ["s1_rescue_first"] and "T-af" in events[0].detail
    violated = await rig.probe.until(lambda: rig.probe.of(
        MissionStatus, lambda m: m.status == "violated" and m.declared))
    assert [line.split()[1] for line in violated[0].trace] == [
        "found_tp", "found_af", "start_af"]
    assert cloud.tasks["T-af"].state == "completed"


async def test_escalation_moves_the_task_then_fails_when_no_group_is_left(rig):
    """Escalated by g1 -> planned on g2; escalated by g2 too -> failed with the cause."""
    await rig.start()
    planned = await _three_tasks(rig)
    first = planned["T-tp"][0]
    other = "g2" if first == "g1" else "g1"
    rig.probe.status("T-tp", first, "escalated", missing_skills=("rescue",), detail="dog died")
    await rig.probe.until(lambda: rig.planned().get("T-tp", ("",))[0] == other)
    assert rig.timings("task_reasoning")[-1].trigger == "escalated"
    rig.probe.status("T-tp", other, "escalated", missing_skills=("rescue",))
    failed = await rig.probe.until(
        lambda: rig.probe.of(TaskStatus, lambda s: s.task_id == "T-tp" and s.state == "failed"))
    assert "no other live group" in failed[0].detail
    # the rescue will never happen: the hazards no longer wait for it, the mission is revised
    await rig.probe.until(lambda: "T-tp" not in rig.planned()
                          and rig.planned()["T-af"][1].after == ())
    assert rig.planned()["T-lf"][1].after == ("T-af",)
    revised = rig.probe.of(MissionStatus, lambda m: "mission revised" in m.detail)
    assert revised and revised[-1].status == "pending"


async def test_restart_resumes_tasks_missions_and_automaton_states(rig):
    """Kill the cloud, start a new one on the same store: everything comes back."""
    cloud = await rig.start()
    planned = await _three_tasks(rig)
    rig.probe.status("T-tp", planned["T-tp"][0], "completed")
    await rig.probe.until(lambda: rig.probe.of(MissionStatus, lambda m: m.trace == ("tp_1",)))
    before_state = cloud.missions["m1"].state
    before_tasks = {t: (c.state, c.group, c.after) for t, c in cloud.tasks.items()}
    revisions = dict(cloud.revisions)
    await rig.running.stop(rig.cloud)
    with Store(rig.store_path, readonly=True) as store:
        assert store.counts()["tasks"] == 3 and store.counts()["missions"] == 1
    again = await rig.start()
    assert again is not cloud
    assert again.missions["m1"].state == before_state
    assert again.missions["m1"].trace == ["tp_1"]
    assert {t: (c.state, c.group, c.after) for t, c in again.tasks.items()} == before_tasks
    assert set(again.known_types) == {"tp", "af", "htlf"}
    # plans come again with a higher revision; completions continue the same trace
    busy = {c.group for c in again.tasks.values() if c.open}
    await rig.probe.until(lambda: all(
        p.revision > revisions[g] for g, p in rig.latest_plans().items() if g in busy))
    rig.probe.status("T-af", planned["T-af"][0], "completed")
    await rig.probe.until(
        lambda: rig.probe.of(MissionStatus, lambda m: m.trace == ("tp_1", "af_1")))
    rig.probe.task("T-af2", "alkane_gas_flame", 40.0, 5.0, "g1_uav0")
    await rig.probe.until(lambda: "T-af2" in rig.planned())
    assert rig.planned()["T-af2"][1].proposition == "af_2"  # numbering survives the restart
    assert [e.subject for e in rig.events("new_task_instance")] == ["T-af2"]


@pytest.mark.parametrize("rig", [ASKING], indirect=True, ids=["asking"])
async def test_new_type_waits_for_the_operator_and_rejection_cancels(rig):
    """A new type is held until the operator answers; a reject cancels its tasks."""
    await rig.start()
    rig.probe.task("T-tp", "trapped_person", 10.0, 5.0, "g1_uav0")
    requests = await rig.probe.until(lambda: rig.probe.of(OperatorRequest))
    assert requests[0].kind == "new_task_type" and requests[0].group_id == "g1"
    assert requests[0].deadline == pytest.approx(requests[0].time + 3.0)
    rig.probe.task("T-tp2", "trapped_person", 12.0, 5.0, "g1_uav0")
    await asyncio.sleep(0.2)
    assert len(rig.probe.of(OperatorRequest)) == 1  # one question per type
    assert not rig.plans()
    rig.probe.publish(
        rig.roster.keys.operator_responses("g1"),
        OperatorResponse(request_id=requests[0].request_id, operator_id="op", decision="reject",
                         time=rig.probe.now()),
    )
    cancelled = await rig.probe.until(
        lambda: rig.probe.of(TaskStatus, lambda s: s.state == "cancelled"))
    await rig.probe.until(lambda: len(rig.probe.of(TaskStatus, lambda s: s.state == "cancelled"))
                          == 2)
    assert "rejected" in cancelled[0].detail
    assert not rig.plans()


@pytest.mark.parametrize("rig", [ASKING], indirect=True, ids=["asking"])
async def test_absent_operator_the_default_approves_at_the_deadline(rig):
    """Nobody answers: at the deadline the safe default (approve) applies and it is planned."""
    await rig.start()
    rig.probe.task("T-poi", "poisoned_person", 10.0, 5.0, "g2_dog2")
    request = (await rig.probe.until(lambda: rig.probe.of(OperatorRequest)))[0]
    await rig.probe.until(lambda: "T-poi" in rig.planned(), timeout=15.0)
    plan_time = rig.latest_plans()[rig.planned()["T-poi"][0]].issued_at
    assert plan_time >= request.deadline


async def test_operator_mission_needs_known_propositions(rig):
    """A MissionSpec over unknown propositions is rejected naming them; a good one monitored."""
    from ltlswarm.protocols.messages import MissionSpec

    await rig.start()
    planned = await _three_tasks(rig)
    keys = rig.roster.keys
    rig.probe.publish(keys.missions(), MissionSpec(mission_id="op1", formula="F nope_3 & F tp_1"))
    rejected = await rig.probe.until(
        lambda: rig.probe.of(MissionStatus, lambda m: m.mission_id == "op1"))
    assert "nope_3" in rejected[0].detail and "rejected" in rejected[0].detail
    rig.probe.publish(keys.missions(), MissionSpec(mission_id="op2", formula="!htlf_1 U tp_1"))
    await rig.probe.until(lambda: rig.probe.of(MissionStatus, lambda m: m.mission_id == "op2"))
    rig.probe.status("T-tp", planned["T-tp"][0], "completed")
    done = await rig.probe.until(lambda: rig.probe.of(
        MissionStatus, lambda m: m.mission_id == "op2" and m.status == "satisfied"))
    assert done[0].trace == ("tp_1",)
    rig.probe.publish(keys.missions(), MissionSpec(mission_id="op3", formula="F ((("))
    bad = await rig.probe.until(
        lambda: rig.probe.of(MissionStatus, lambda m: m.mission_id == "op3"))
    assert "rejected" in bad[0].detail


async def test_bad_input_is_ignored_or_rejected(rig):
    """Unknown tasks, stale groups and garbage payloads change nothing and crash nothing."""
    cloud = await rig.start()
    planned = await _three_tasks(rig)
    rig.probe.status("T-ghost", "g1", "completed")
    wrong = "g2" if planned["T-tp"][0] == "g1" else "g1"
    rig.probe.status("T-tp", wrong, "failed", detail="not mine")
    rig.probe.bus.put_raw(rig.roster.keys.task_status("g1"), b"\xc1garbage", block=True)
    rig.probe.bus.put_raw(rig.roster.keys.tasks(), b"\x93\x01\x02\x03", block=True)
    await rig.probe.until(lambda: sum(rig.cloud.metrics.rejected.values()) >= 2)
    await asyncio.sleep(0.2)
    assert cloud.tasks["T-tp"].state == "allocated"
    assert "T-ghost" not in cloud.tasks
    rig.probe.status("T-tp", planned["T-tp"][0], "completed")
    await rig.probe.until(lambda: rig.probe.of(MissionStatus, lambda m: m.trace == ("tp_1",)))


async def test_resource_reports_are_stored(rig):
    """ResourceReport on group/<g>/resources lands in the repository."""
    from ltlswarm.protocols.messages import Position
    from ltlswarm.protocols.mission import ResourceReport

    await rig.start()
    rig.probe.publish(rig.roster.keys.resources("g1"), ResourceReport(
        resource_id="f042", resource_type="water", position=Position(x=1.0, y=2.0),
        group_id="g1", reported_by="g1_uav0", time=5.0))
    await rig.probe.until(lambda: rig.cloud.store.resource("f042") is not None)
    assert rig.cloud.store.resource("f042").type == "water"
    assert rig.timings("data_management")[-1].trigger == "resource_report"


async def test_each_trigger_wakes_only_its_modules(rig):
    """ModuleTiming counts per trigger: instance -> reasoning; completion -> monitoring; ..."""
    await rig.start()
    planned = await _three_tasks(rig)

    def counts() -> dict[str, int]:
        seen: dict[str, int] = {}
        for timing in rig.probe.of(ModuleTiming):
            seen[timing.module] = seen.get(timing.module, 0) + 1
        return seen

    async def delta(action, ready) -> dict[str, int]:
        before = counts()
        action()
        await rig.probe.until(ready)
        await asyncio.sleep(0.4)  # anything else it woke has reported by now
        after = counts()
        return {m: after.get(m, 0) - before.get(m, 0) for m in after if after[m] != before.get(m)}

    woken = await delta(lambda: rig.probe.task("T-af2", "alkane_gas_flame", 5.0, 5.0, "g1_uav0"),
                        lambda: "T-af2" in rig.planned())
    assert set(woken) == {"task_reasoning", "data_management"} and woken["task_reasoning"] == 1
    woken = await delta(lambda: rig.probe.status("T-tp", planned["T-tp"][0], "completed"),
                        lambda: rig.probe.of(MissionStatus, lambda m: m.trace == ("tp_1",)))
    assert set(woken) == {"monitoring", "data_management"} and woken["monitoring"] == 1
    woken = await delta(
        lambda: rig.probe.task("T-poi", "poisoned_person", 5.0, 9.0, "g1_uav0"),
        lambda: "T-poi" in rig.planned())
    assert woken["task_comprehension"] == 1 and woken["task_reasoning"] == 1
    assert "monitoring" not in woken


async def test_tasks_found_by_different_groups_form_different_batches(rig):
    """A rescue found by g1 and a hazard found by g2 at once: two batch missions, and the
    declared rescue-first rule across them."""
    await rig.start()
    rig.probe.task("T-tp", "trapped_person", 10.0, 5.0, "g1_uav0")
    rig.probe.task("T-af", "alkane_gas_flame", 110.0, 5.0, "g2_uav0")
    planned = await rig.probe.until(lambda: len(rig.planned()) == 2 and rig.planned())
    # different batches, and still the rescue-first rule: the flame waits for the rescue
    assert planned["T-af"][1].after == ("T-tp",) and planned["T-tp"][1].after == ()
    missions = {s.mission_id for s in rig.probe.of(MissionStatus, lambda m: not m.declared)}
    assert missions == {"m1", "m2"}


@pytest.mark.parametrize("rig", [{**ASKING, "operator_timeouts": {"new_task_type": 60.0}}],
                         indirect=True, ids=["asking_slowly"])
async def test_restart_asks_again_about_a_held_type(rig):
    """A type still waiting for the operator when the cloud stops is asked about again."""
    await rig.start()
    rig.probe.task("T-tank", "damaged_tank", 10.0, 5.0, "g2_uav0")
    await rig.probe.until(lambda: rig.probe.of(OperatorRequest))
    await rig.running.stop(rig.cloud)
    again = await rig.start()
    assert again.tasks["T-tank"].held
    requests = await rig.probe.until(lambda: len(rig.probe.of(OperatorRequest)) == 2 and
                                     rig.probe.of(OperatorRequest))
    assert "restart" in requests[1].prompt and requests[1].group_id == "g2"
    rig.probe.publish(rig.roster.keys.operator_responses("g2"), OperatorResponse(
        request_id=requests[1].request_id, operator_id="op", decision="accept",
        time=rig.probe.now()))
    await rig.probe.until(lambda: "T-tank" in rig.planned())
    assert not again.tasks["T-tank"].held and again.known_types == {"tank": "equipment_protection"}


async def test_an_early_start_overtaken_by_its_predecessor_is_kept(rig):
    """`running` of a hazard arriving just before its rescue's completion, which happened
    earlier, is no violation: the trace is judged in the order things happened."""
    cloud = await rig.start()
    planned = await _three_tasks(rig)
    started = rig.probe.now()
    rig.probe.status("T-af", planned["T-af"][0], "running")  # out of order on the wire
    rig.probe.status("T-tp", planned["T-tp"][0], "completed", time=started - 0.5)
    await rig.probe.until(lambda: rig.events("ltl_violation_retracted"))
    assert cloud.tasks["T-af"].state == "executing"
    rig.probe.status("T-af", planned["T-af"][0], "completed")
    await rig.probe.until(
        lambda: rig.probe.of(MissionStatus, lambda m: m.trace == ("tp_1", "af_1")))
    assert [e.subject for e in rig.events("ltl_violation_retracted")] == [
        e.subject for e in rig.events("ltl_violation")]
    assert cloud.monitor.violations == []


async def test_escalation_follows_the_edges_preferred_group(rig):
    """An overloaded edge names the group that would start soonest: the cloud moves the
    task there, not to its own pick; an unknown preference falls back to the search."""
    from helpers.cloud_helpers import small_swarm

    rig.roster = small_swarm(rig.roster.deployment, groups=("g1", "g2", "g3"))
    await rig.start()
    planned = await _three_tasks(rig)
    holder = planned["T-tp"][0]
    far = max({"g1", "g2", "g3"} - {holder})  # not the cloud's nearest choice in general
    rig.probe.status("T-tp", holder, "escalated", detail="overloaded", prefer_group=far)
    await rig.probe.until(lambda: rig.planned().get("T-tp", ("",))[0] == far)
    rig.probe.status("T-af", planned["T-af"][0], "escalated", prefer_group="g9")
    moved = await rig.probe.until(
        lambda: (g := rig.planned().get("T-af", ("",))[0]) not in ("", planned["T-af"][0]) and g
    )
    assert moved in {"g1", "g2", "g3"}
