"""The cloud's decisions alone: `CloudCore.handle(event, now)` fed synthetic inputs, its jobs
run inline (`helpers.core_driver`), its effects checked — plans sent to the edges, task
statuses, mission verdicts, adaptation events and repository writes. No bus, no loop, no
clock: what the cloud decides does not depend on how fast anything runs."""

from __future__ import annotations

from typing import Any

import pytest

from ltlswarm.planners.cloud.base import Persist
from ltlswarm.planners.cloud.core import CloudCore, Tick
from ltlswarm.planners.cloud.lifecycle import EvacuateIfLost
from ltlswarm.planners.cloud.restore import Restored
from ltlswarm.planners.cloud.state import plan_tasks
from ltlswarm.planners.effects import Liveliness, Received, Send
from ltlswarm.protocols.messages import (
    AdaptationEvent,
    GroupPlan,
    MissionSpec,
    OperatorRequest,
    OperatorResponse,
    Position,
    TaskInstance,
)
from ltlswarm.protocols.mission import MissionStatus, TaskStatus, TraceEvent
from ltlswarm.protocols.records import MissionRecord, TaskRecord
from ltlswarm.protocols.roster import Roster
from ltlswarm.protocols.telemetry import Heartbeat

from helpers.cloud_helpers import cloud_settings, small_swarm
from helpers.core_driver import CoreDriver

ROSTER = small_swarm("core")
KEYS = ROSTER.keys
WINDOW = 2.0  # batch window, simulated seconds


def cloud(incarnation: str = "a", **options: Any) -> CoreDriver:
    """A fresh cloud core (an empty repository given back at start) under a driver."""
    settings = cloud_settings(ROSTER, **{
        "batch_window_s": WINDOW, "allocation_budget_s": 0.1, "escalation_budget_s": 0.05,
        "ask_operator_new_types": False, "edge_grace_s": 10.0, **options})
    driver = CoreDriver(CloudCore(ROSTER, settings, incarnation=incarnation,
                                  stopwatch=lambda: 0.0))
    driver.feed(Restored())
    return driver


def found(driver: CoreDriver, task_id: str, task_type: str, x: float, y: float = 5.0,
          robot: str = "g1_uav0") -> list:
    """An edge reports a confirmed task."""
    return driver.feed(Received(KEYS.tasks(), TaskInstance(
        task_id=task_id, task_type=task_type, category="other", site="plant",
        position=Position(x=x, y=y), proposition="t", detected_by=robot,
        detected_at=driver.now)))


def status(driver: CoreDriver, task_id: str, state: str, group: str | None = None,
           **fields: Any) -> list:
    """The task's edge (by default the group holding it) reports a state."""
    group = group or driver.core.tasks[task_id].group
    fields.setdefault("time", driver.now)
    return driver.feed(Received(KEYS.task_status(group), TaskStatus(
        task_id=task_id, group_id=group, state=state,  # type: ignore[arg-type]
        **fields)))


def edge_alive(driver: CoreDriver, group: str, alive: bool = True) -> list:
    """The group's edge token appears (with a heartbeat) or vanishes."""
    edge = ROSTER.edge_of(group)
    assert edge is not None
    effects = driver.feed(Liveliness(KEYS.alive("edge", edge), alive))
    if alive:
        effects += driver.feed(Received(KEYS.heartbeat("edge", edge), Heartbeat(
            actor_id=edge, role="edge", time=driver.now)))
    return effects


def batch(driver: CoreDriver) -> list:
    """Ticks until the batch window is over: the waiting tasks are allocated."""
    return driver.feed(Tick()) + driver.advance(WINDOW, then=Tick())


def three_tasks(driver: CoreDriver) -> list:
    """A rescue, a gas flame and a liquid flame near g1, allocated as one batch."""
    found(driver, "T-tp", "trapped_person", 10.0)
    found(driver, "T-af", "alkane_gas_flame", 20.0)
    found(driver, "T-lf", "high_temp_liquid_flame", 30.0)
    return batch(driver)


def latest_plans(driver: CoreDriver) -> dict[str, GroupPlan]:
    """Each group's newest plan sent so far."""
    latest: dict[str, GroupPlan] = {}
    for plan in driver.sent(GroupPlan):
        if plan.revision >= latest.get(plan.group_id, plan).revision:
            latest[plan.group_id] = plan
    return latest


def planned(driver: CoreDriver) -> dict[str, tuple[str, Any]]:
    """task id -> (group, PlannedTask) in every group's newest plan."""
    return {t.task_id: (g, t) for g, p in latest_plans(driver).items() for t in p.tasks}


def batch_verdicts(driver: CoreDriver, effects: list | None = None) -> list[MissionStatus]:
    """The MissionStatus of batch missions (the declared missions' are not these)."""
    return driver.sent(MissionStatus, effects, lambda m: not m.declared)


def events(driver: CoreDriver, kind: str, effects: list | None = None) -> list[AdaptationEvent]:
    return driver.sent(AdaptationEvent, effects, lambda e: e.kind == kind)


def test_a_batch_of_three_tasks_becomes_one_mission_with_plans_for_the_edges():
    """After the batch window 3 tasks form mission m1; each edge gets its plan with S1's `after`."""
    driver = cloud()
    found(driver, "T-tp", "trapped_person", 10.0)
    found(driver, "T-af", "alkane_gas_flame", 20.0)
    found(driver, "T-lf", "high_temp_liquid_flame", 30.0)
    early = driver.feed(Tick()) + driver.advance(WINDOW / 2, then=Tick())
    assert not driver.sent(GroupPlan, early)  # the window is not over
    effects = driver.advance(WINDOW / 2, then=Tick())
    plans = driver.sent(GroupPlan, effects)
    assert plans and all(p.revision == 1 and p.mission_id == "m1" for p in plans)
    sends = [e for e in effects if isinstance(e, Send) and isinstance(e.message, GroupPlan)]
    assert all(e.to == ROSTER.edge_of(e.message.group_id) for e in sends)
    assert all(e.key == KEYS.group_plan(e.message.group_id) for e in sends)
    tasks = planned(driver)
    assert {t: set(p.after) for t, (_, p) in tasks.items()} == {
        "T-tp": set(), "T-af": {"T-tp"}, "T-lf": {"T-tp", "T-af"}}
    assert {t: p.proposition for t, (_, p) in tasks.items()} == {
        "T-tp": "tp_1", "T-af": "af_1", "T-lf": "htlf_1"}
    (verdict,) = batch_verdicts(driver, effects)
    assert (verdict.mission_id, verdict.status) == ("m1", "pending") and verdict.distance > 0
    assert len(events(driver, "new_task_type")) == 3
    written = [p for p in driver.of(Persist, effects) if p.trigger == "new_task_type"]
    assert {r.task_id: r.state for p in written for r in p.tasks} == {
        "T-tp": "allocated", "T-af": "allocated", "T-lf": "allocated"}
    assert [m.mission_id for p in written for m, _ in p.missions] == ["m1"]


def test_completions_in_order_drive_the_mission_to_satisfied():
    """Completions in order grow the trace and shrink the distance until m1 is satisfied."""
    driver = cloud()
    three_tasks(driver)
    verdicts = []
    for task_id in ("T-tp", "T-af", "T-lf"):
        effects = status(driver, task_id, "completed")
        (verdict,) = batch_verdicts(driver, effects)
        verdicts.append(verdict)
        assert not driver.sent(GroupPlan, effects)
        (record,) = [m for p in driver.of(Persist, effects) for m, _ in p.missions]
        assert record.completed_tasks == verdict.trace
    assert [v.trace for v in verdicts] == [
        ("tp_1",), ("tp_1", "af_1"), ("tp_1", "af_1", "htlf_1")]
    distances = [v.distance for v in verdicts]
    assert distances == sorted(distances, reverse=True) and distances[-1] == 0.0
    assert verdicts[-1].status == "satisfied"
    assert not events(driver, "plan_order_broken")
    assert driver.core.tasks["T-lf"].state == "completed"


def test_a_flame_completed_before_its_rescue_started_is_a_violation_of_s1():
    """A completion heard with no start implies the start then: the rescue-first rule is
    broken at once, the violation names the offending slice; the task stays completed."""
    driver = cloud()
    three_tasks(driver)
    effects = status(driver, "T-af", "completed")
    assert [e.subject for e in events(driver, "ltl_violation", effects)] == ["s1_rescue_first"]
    (declared,) = driver.sent(MissionStatus, effects, lambda m: m.declared)
    assert declared.status == "violated" and declared.trace[-1].endswith("start_af T-af")
    assert driver.core.tasks["T-af"].state == "completed"
    assert not driver.sent(TaskStatus, effects)


@pytest.mark.parametrize("late", [False, True], ids=["kept", "cured_by_a_late_report"])
def test_an_early_start_is_a_violation_unless_a_late_report_shows_it_was_not(late):
    """A flame that reports `running` while its rescue has not started breaks S1 at once;
    the rescue's start, heard later but timed before the flame's, retracts it."""
    driver = cloud()
    three_tasks(driver)
    started = driver.now
    effects = status(driver, "T-af", "running")
    assert [e.subject for e in events(driver, "ltl_violation", effects)] == ["s1_rescue_first"]
    assert not driver.sent(TaskStatus, effects)  # nothing is withdrawn: it has started
    driver.advance(2.0)
    effects = status(driver, "T-tp", "running", time=started - 1.0 if late else driver.now)
    retracted = events(driver, "ltl_violation_retracted", effects)
    assert [e.subject for e in retracted] == (["s1_rescue_first"] if late else [])
    assert (driver.core.monitor.violations == []) is late
    verdict = driver.core.monitor.verdict("s1_rescue_first")
    assert verdict.verdict == ("pending" if late else "violated")


def test_a_start_first_heard_through_another_report_moves_to_its_own_earlier_time():
    """The rescue's start is first attested by the liquid flame's report (after_done, at
    t+2), the gas flame's own start (t+1) arrives next: a violation on that trace. The
    rescue's own report (t) arrives last: its start moves to t (same seq, earlier time;
    the trace event is published again), and the violation is retracted."""
    driver = cloud()
    three_tasks(driver)
    t = driver.now
    status(driver, "T-lf", "running", time=t + 2.0, after_done=("T-tp", "T-af"))
    effects = status(driver, "T-af", "running", time=t + 1.0)
    assert [e.subject for e in events(driver, "ltl_violation", effects)] == ["s1_rescue_first"]
    driver.advance(3.0)
    effects = status(driver, "T-tp", "running", time=t)
    (moved,) = [e for e in driver.sent(TraceEvent, effects) if e.task_id == "T-tp"]
    assert moved.kind == "start" and moved.time == t
    starts = {e.task_id: e.time for e in driver.core.monitor.trace if e.kind == "start"}
    assert starts["T-tp"] == t
    assert [e.subject for e in events(driver, "ltl_violation_retracted", effects)] == [
        "s1_rescue_first"]
    assert driver.core.monitor.violations == []


def test_escalation_moves_the_task_to_the_other_group_then_fails_it():
    """An escalated rescue moves to the other group; escalated again it fails, freeing waiters."""
    driver = cloud()
    three_tasks(driver)
    holder = driver.core.tasks["T-tp"].group
    other = "g2" if holder == "g1" else "g1"
    effects = status(driver, "T-tp", "escalated", missing_skills=("rescue",),
                     detail="dog died")
    assert planned(driver)["T-tp"][0] == other
    assert {p.group_id for p in driver.sent(GroupPlan, effects)} == {holder, other}
    moves = [data for p in driver.of(Persist, effects) for _, kind, _, data in p.events
             if kind == "escalation"]
    assert moves == [{"task": "T-tp", "from": holder, "to": other}]
    assert driver.core.tasks["T-tp"].tried == (holder,)
    effects = status(driver, "T-tp", "escalated", missing_skills=("rescue",))
    (failed,) = driver.sent(TaskStatus, effects)
    assert failed.state == "failed" and "no other live group" in failed.detail
    assert "T-tp" not in planned(driver)
    assert planned(driver)["T-af"][1].after == () and planned(driver)["T-lf"][1].after == (
        "T-af",)
    (revised,) = batch_verdicts(driver, effects)
    assert revised.status == "pending" and "mission revised" in revised.detail


@pytest.mark.parametrize("comes_back", [False, True], ids=["gone", "back_in_grace"])
def test_a_lost_edge_has_its_tasks_moved_after_the_grace(comes_back):
    """A vanished edge's tasks move to the other group when the grace ends, unless it is back."""
    driver = cloud()
    edge_alive(driver, "g1")
    edge_alive(driver, "g2")
    for k in range(3):  # near g1's base
        found(driver, f"T{k}", "damaged_tank", 1.0 + k, 1.0)
    batch(driver)
    on_g1 = sorted(t for t, (g, _) in planned(driver).items() if g == "g1")
    assert on_g1
    effects = edge_alive(driver, "g1", alive=False)
    assert [e.subject for e in events(driver, "edge_failure", effects)] == ["edge-g1"]
    assert driver.timers == [(driver.now + 10.0, EvacuateIfLost("edge-g1", "g1"))]
    if comes_back:
        driver.advance(5.0)
        effects = edge_alive(driver, "g1")
        assert [e.subject for e in events(driver, "edge_recovered", effects)] == ["edge-g1"]
    effects = driver.advance(10.0)
    if comes_back:
        assert not driver.sent(GroupPlan, effects)
        assert sorted(t for t, (g, _) in planned(driver).items() if g == "g1") == on_g1
        assert all(driver.core.tasks[t].tried == () for t in on_g1)
        return
    assert latest_plans(driver)["g1"].tasks == ()
    assert {t for t, (g, _) in planned(driver).items() if g == "g2"} == {"T0", "T1", "T2"}
    assert all(driver.core.tasks[t].tried == ("g1",) for t in on_g1)


class Repository:
    """What the shell's store keeps of the Persist effects (tasks, missions, meta)."""

    def __init__(self) -> None:
        self.tasks: dict[str, TaskRecord] = {}
        self.missions: dict[str, tuple[MissionRecord, dict[str, Any]]] = {}
        self.meta: dict[str, Any] = {}

    def write(self, driver: CoreDriver) -> Repository:
        for persist in driver.of(Persist):
            self.tasks.update({r.task_id: r for r in persist.tasks})
            self.missions.update({m.mission_id: (m, meta) for m, meta in persist.missions})
            self.meta.update(dict(persist.meta))
        return self

    def restored(self, roster: Roster) -> Restored:
        """The repository as a starting cloud reads it."""
        return Restored(
            tasks=tuple(self.tasks.values()), missions=tuple(self.missions.values()),
            known_types=self.meta.get("known_types", {}),
            declared=tuple(self.meta.get("declared_missions", ())),
            mission_seq=self.meta.get("mission_seq", 0),
            revisions={g: self.meta.get(f"plan_revision:{g}", 0) for g in roster.groups})


def restarted(driver: CoreDriver, **options: Any) -> CoreDriver:
    """A new cloud core that takes back what `driver`'s core wrote."""
    again = CoreDriver(cloud("b", **options).core, now=driver.now)
    again.feed(Repository().write(driver).restored(ROSTER))
    return again


def test_a_restarted_cloud_takes_back_its_tasks_and_missions_and_plans_again():
    """A restarted cloud has its tasks, missions and numbering back and sends every plan again."""
    first = cloud()
    three_tasks(first)
    status(first, "T-tp", "completed")
    before = latest_plans(first)
    again = restarted(first)
    core = again.core
    assert {t: (c.state, c.group, c.after) for t, c in core.tasks.items()} == {
        t: (c.state, c.group, c.after) for t, c in first.core.tasks.items()}
    assert core.missions["m1"].state == first.core.missions["m1"].state
    assert core.missions["m1"].trace == ["tp_1"]
    assert set(core.known_types) == {"tp", "af", "htlf"}
    resent = latest_plans(again)
    assert set(resent) == {t.group for t in first.core.tasks.values() if t.open}
    for group, plan in resent.items():
        assert plan.revision == before[group].revision + 1
        assert plan.tasks == plan_tasks(first.core.tasks.values(), group)  # as it stood
    verdict = again.sent(MissionStatus, status(again, "T-af", "completed"))[0]
    assert verdict.trace == ("tp_1", "af_1")
    found(again, "T-af2", "alkane_gas_flame", 40.0)
    effects = batch(again)
    assert planned(again)["T-af2"][1].proposition == "af_2"
    assert [s.mission_id for s in again.sent(MissionStatus, effects)] == ["m2"]
    assert [e.subject for e in events(again, "new_task_instance")] == ["T-af2"]


def test_a_type_waiting_for_the_operator_is_asked_again_after_a_restart():
    """A type awaiting the operator's verdict is asked about again after a restart, then planned."""
    asking = {"ask_operator_new_types": True, "operator_timeouts": {"new_task_type": 60.0}}
    first = cloud(**asking)
    found(first, "T-tank", "damaged_tank", 110.0, robot="g2_uav0")
    batch(first)
    (asked,) = first.sent(OperatorRequest)
    assert (asked.kind, asked.group_id) == ("new_task_type", "g2") and not planned(first)
    again = restarted(first, **asking)
    assert again.core.tasks["T-tank"].held
    (asked_again,) = again.sent(OperatorRequest)
    assert "restart" in asked_again.prompt and asked_again.request_id != asked.request_id
    again.feed(Received(KEYS.operator_responses("g2"), OperatorResponse(
        request_id=asked_again.request_id, operator_id="op", decision="accept",
        time=again.now)))
    batch(again)
    assert "T-tank" in planned(again) and again.core.known_types == {
        "tank": "equipment_protection"}


# ---------------------------------------------------------------- operators' declared missions
HVF_FIRST = "G(found_hvf -> (!start_tank W (start_hvf | ended_hvf)))"
DOMAIN_MISSIONS = {"s1_response", "s1_rescue_first", "s1_alkane_first"}


def submit(driver, name: str, formula: str = "", withdraw: bool = False) -> list:
    return driver.feed(Received(KEYS.missions(), MissionSpec(
        mission_id=name, formula=formula, operator_id="op1", withdraw=withdraw,
        issued_at=driver.now)))


def answer(driver, effects: list, name: str) -> MissionStatus:
    (reply,) = [m for m in driver.sent(MissionStatus, effects)
                if m.mission_id == name and m.detail.startswith(("accepted", "rejected",
                                                                   "withdrawn"))]
    return reply


def two_hazards(driver) -> None:
    found(driver, "T-hvf", "high-voltage_electrical_flame", 10.0)
    found(driver, "T-tank", "damaged_tank", 20.0)
    batch(driver)
    assert planned(driver)["T-tank"][1].after == ()  # S1 leaves them concurrent


def test_a_mission_submitted_mid_run_is_obeyed_from_then_on() -> None:
    """A new ordering rule: the queued tank task now waits for the electrical flame (its
    group gets a plan saying so), and a tank started before it breaks the new mission."""
    driver = cloud()
    two_hazards(driver)
    effects = submit(driver, "hvf_first", HVF_FIRST)
    assert answer(driver, effects, "hvf_first").detail.startswith("accepted from op1")
    assert set(driver.core.monitor.missions) == DOMAIN_MISSIONS | {"hvf_first"}
    assert planned(driver)["T-tank"][1].after == ("T-hvf",)
    assert driver.sent(GroupPlan, effects), "the waiting task's group is told"
    effects = status(driver, "T-tank", "running")
    violations = driver.sent(AdaptationEvent, effects, lambda e: e.kind == "ltl_violation")
    assert [e.subject for e in violations] == ["hvf_first"]


def test_a_rule_waiting_for_a_task_to_be_done_says_so_in_the_plan() -> None:
    """`!start_tank W (done_hvf | ended_hvf)`: the tank waits for the flame to END — its
    plan names the flame in `after` and in `after_end`; S1's start-waits do not."""
    driver = cloud()
    two_hazards(driver)
    submit(driver, "hvf_done_first",
           "G(found_hvf -> (!start_tank W (done_hvf | ended_hvf)))")
    tank = planned(driver)["T-tank"][1]
    assert tank.after == ("T-hvf",) and tank.after_end == ("T-hvf",)
    status(driver, "T-hvf", "running")
    assert planned(driver)["T-tank"][1].after_end == ("T-hvf",)  # started: still waits
    status(driver, "T-hvf", "completed")  # the edges see it: the tank may start now
    effects = status(driver, "T-tank", "running")
    assert not driver.sent(AdaptationEvent, effects, lambda e: e.kind == "ltl_violation")


def test_a_withdrawn_mission_is_no_longer_kept() -> None:
    driver = cloud()
    two_hazards(driver)
    submit(driver, "hvf_first", HVF_FIRST)
    effects = submit(driver, "hvf_first", withdraw=True)
    assert answer(driver, effects, "hvf_first").detail == "withdrawn by op1"
    assert set(driver.core.monitor.missions) == DOMAIN_MISSIONS
    effects = status(driver, "T-tank", "running")
    assert not driver.sent(AdaptationEvent, effects, lambda e: e.kind == "ltl_violation")


@pytest.mark.parametrize(("name", "formula", "reason"), [
    ("syntax", "G(found_tp -> ", "column 15"),
    ("vocabulary", "G(found_tp -> F rescued)", "other propositions (rescued)"),
    ("no_event", "G(finished_tp -> F done_tp)", "other propositions (finished_tp)"),
    ("unknown_type", "G(found_dragon -> F done_dragon)", "unknown task type 'dragon'"),
    ("mixed", "G(found_tp -> F tp_1)", "mixes typed events"),
    ("flames_first", "G(found_af -> (!start_tp W (start_af | ended_af)))",
     "cannot be kept together with G (found_tp -> F done_tp) (of s1_response)"),
    ("never", "G !start_tp & G(found_tp -> F done_tp)", "cannot be kept on its own"),
    ("s1_response", "G(found_tp -> F done_tp)", "already active"),
])
def test_a_bad_mission_is_refused_with_the_reason(name: str, formula: str, reason: str) -> None:
    driver = cloud()
    two_hazards(driver)
    before = {n: m.formula for n, m in driver.core.monitor.missions.items()}
    effects = submit(driver, name, formula)
    reply = answer(driver, effects, name)
    assert reply.detail.startswith("rejected:") and reason in reply.detail, reply.detail
    assert {n: m.formula for n, m in driver.core.monitor.missions.items()} == before
    assert not driver.sent(GroupPlan, effects)


def test_a_mission_over_a_type_no_group_can_do_is_refused() -> None:
    """With the only groups' rescuers gone, a rule about trapped persons cannot be kept."""
    driver = cloud()
    two_hazards(driver)
    driver.core.domain = _without_skill(driver.core.domain, "rescue")
    effects = submit(driver, "rescue_dogs",
                     "G(found_tp -> F done_tp) & G(found_poi -> F start_poi)")
    reply = answer(driver, effects, "rescue_dogs")
    assert reply.detail.startswith("rejected: no live group can do poi (needs")


def test_withdrawing_a_mission_that_is_not_active_is_refused() -> None:
    driver = cloud()
    effects = submit(driver, "ghost", withdraw=True)
    assert answer(driver, effects, "ghost").detail == "rejected: no active mission ghost"


def test_an_accepted_mission_survives_a_cloud_restart() -> None:
    driver = cloud()
    two_hazards(driver)
    submit(driver, "hvf_first", HVF_FIRST)
    again = restarted(driver)
    assert set(again.core.monitor.missions) == DOMAIN_MISSIONS | {"hvf_first"}
    assert again.core.monitor.missions["hvf_first"].source == "operator op1"


def _without_skill(domain, skill: str):
    """The domain with `skill` removed from every robot type."""
    from dataclasses import replace

    robot_types = {name: replace(kind, skills=frozenset(s for s in kind.skills if s != skill))
                   for name, kind in domain.robot_types.items()}
    return replace(domain, robot_types=robot_types)
