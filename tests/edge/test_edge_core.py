"""The edge core without a bus: synthetic inputs in, effects out (`EdgeCore.handle`).

A group g1 of two multirotors, two dogs, two tracked and two wheeled UGVs at its base
(100, 100); the scheme generator is the offline plan reader; jobs run inline
(helpers.edge_driver). A trapped person's scheme is inspection (2 robots), clearing (2),
rescue (1, a dog), monitoring (2).
"""

from __future__ import annotations

import pytest

from ltlswarm.planners.assignment.rolling import RollingDispatcher, TaskAdded
from ltlswarm.planners.edge.assignment import DISPATCHER
from ltlswarm.planners.edge.base import EdgeSettings
from ltlswarm.planners.edge.core import EdgeCore
from ltlswarm.planners.effects import Job, Log
from ltlswarm.planners.subtasks import SchemeGenerator
from ltlswarm.protocols.messages import Dispatch, PlannedTask
from ltlswarm.protocols.mission import TaskStatus
from ltlswarm.protocols.roster import EdgeSpec, RobotSpec, Roster

from helpers.assign_helpers import robot, subtask
from helpers.edge_driver import EdgeDriver
from helpers.world_helpers import domain

SPEEDS = {"uav": 10.0, "dog": 4.5, "tugv": 5.0, "ugv": 6.0}
MEMBERS = tuple(f"g1_{kind}{n}" for kind in SPEEDS for n in (1, 2))


def make_core() -> EdgeCore:
    robots = tuple(RobotSpec(r, r[3:-1], "g1", (100.0, 100.0, 0.0), SPEEDS[r[3:-1]])
                   for r in MEMBERS)
    roster = Roster("coretest", "cloud", (EdgeSpec("edge_g1", "g1"),), robots, speedup=20.0)
    settings = EdgeSettings(domain=domain(), generator=SchemeGenerator(domain()),
                            robot_types={r.robot_id: r.robot_type for r in robots},
                            solver_seconds=5.0)  # ends at the optimum, whatever the load
    return EdgeCore("edge_g1", "g1", roster, settings, incarnation="test")


@pytest.fixture
def edge() -> EdgeDriver:
    """The core with every member up."""
    driver = EdgeDriver(make_core())
    driver.join(*MEMBERS)
    return driver


def finish_all(edge: EdgeDriver, state: str = "succeeded") -> None:
    """Every robot reports its open dispatches done, 20 s apart, until none is left. The
    test plays the world: the last step of a scheme completes its task (`completed`)."""
    for _ in range(20):
        open_now = edge.open_dispatches()
        if not open_now:
            return
        edge.now += 20.0
        for dispatch in open_now:
            edge.report(dispatch, state, edge.world.says(dispatch) if state == "succeeded"
                        else "")
    raise AssertionError("dispatches kept coming")


def by_subtask(dispatches: list[Dispatch]) -> dict[str, list[Dispatch]]:
    grouped: dict[str, list[Dispatch]] = {}
    for dispatch in dispatches:
        grouped.setdefault(dispatch.subtask.subtask_id, []).append(dispatch)
    return grouped


def test_a_planned_task_is_dispatched_to_its_robots_with_their_partners(edge) -> None:
    """Each robot of a two-robot step gets its own Dispatch, reliably, naming the other."""
    effects = edge.task("f001", "trapped_person", 150, 150)
    sent = by_subtask(edge.dispatches(effects))
    assert sent, "nothing dispatched"
    first = min(sent, key=lambda sid: min(d.start_at for d in sent[sid]))
    assert sent[first][0].subtask.skill == "inspection"
    for dispatches in sent.values():
        robots = {d.robot_id for d in dispatches}
        assert len(robots) == len(dispatches) == dispatches[0].subtask.robot_count
        for dispatch in dispatches:
            assert set(dispatch.partners) == robots - {dispatch.robot_id}
            assert dispatch.group_id == "g1" and dispatch.start_at >= edge.now
    assert not edge.core.failures


def test_a_task_goes_assigned_generating_scheduled_running_completed(edge) -> None:
    """The cloud hears every step of the task's life, in order, and once each."""
    edge.task("f001", "trapped_person", 150, 150)
    finish_all(edge)
    assert edge.states("f001") == ["assigned", "generating", "scheduled", "running",
                                   "completed"]
    skills = [d.subtask.skill for d in edge.dispatches()]
    assert {"inspection", "cleanup", "rescue", "monitoring"} <= set(skills)
    statuses = [s for s in edge.of(TaskStatus) if s.task_id == "f001"]
    assert all(s.group_id == "g1" for s in statuses)
    assert edge.core.module_counts["subtask_generation"] == 1


def test_a_lost_member_raises_robot_failure_and_its_step_is_sent_to_others(edge) -> None:
    """A multirotor's token vanishes mid-inspection: robot_failure, the inspection goes to
    two other robots, the step sent ahead after it is taken back, and a late report from
    the lost robot changes nothing."""
    edge.task("f001", "trapped_person", 150, 150)
    inspection = next(d for d in edge.dispatches() if d.subtask.skill == "inspection")
    lost = inspection.robot_id
    ahead = [d for d in edge.dispatches() if d.subtask.skill != "inspection"]
    assert ahead, "the clearing after the inspection was sent ahead"
    before = len(edge.dispatches())
    effects = edge.lose(lost)
    assert [(e.kind, e.subject) for e in edge.events()] == [("robot_failure", lost)]
    again = [d for d in edge.dispatches(effects)
             if d.subtask.subtask_id == inspection.subtask.subtask_id]
    assert len(again) == 2 and lost not in {d.robot_id for d in again}
    assert lost not in edge.core.dispatcher.robots
    recalled = {c.dispatch_id for c in edge.cancels()}
    assert {d.dispatch_id for d in ahead} <= recalled
    late = edge.report(inspection)
    assert not edge.dispatches(late) and edge.states("f001")[-1] == "running"
    finish_all(edge)
    assert edge.states("f001")[-1] == "completed"
    assert lost not in {d.robot_id for d in edge.dispatches()[before:]}


def test_a_superseded_dispatchs_report_does_not_fail_the_new_round(edge) -> None:
    """After a member is lost its partner gets the inspection again; the partner's report
    that its first order was superseded is about that order only: no subtask_failed, the
    new round runs on and the task completes."""
    edge.task("f001", "trapped_person", 150, 150)
    first = [d for d in edge.dispatches() if d.subtask.skill == "inspection"]
    lost, partner = first[0].robot_id, first[1]
    effects = edge.lose(lost)
    again = [d for d in edge.dispatches(effects)
             if d.subtask.subtask_id == partner.subtask.subtask_id]
    assert partner.robot_id in {d.robot_id for d in again}, "the partner keeps the step"
    edge.report(partner, "cancelled", "superseded by a new dispatch")
    assert [e.kind for e in edge.events()] == ["robot_failure"]
    assert partner.subtask.subtask_id in edge.core.dispatcher.running
    finish_all(edge)
    assert edge.states("f001")[-1] == "completed"


def test_a_staged_task_acts_only_after_its_predecessor_completes(edge) -> None:
    """f002 waits for f001 (another group's): it is inspected at once, its clearing and
    rescue are held, and it reports `running` (naming f001) only once f001 is completed."""
    edge.task("f002", "trapped_person", 150, 150, after=("f001",))
    preparatory = set(domain().preparatory_skills)
    finish_all(edge)
    prepared = {d.subtask.skill for d in edge.dispatches()}
    assert prepared and prepared <= preparatory
    assert edge.core.dispatcher.held, "the acting steps are held"
    assert "running" not in edge.states("f002")
    effects = edge.status_of("f001", "completed", group="g2")
    acting = [d for d in edge.dispatches(effects) if d.subtask.skill not in preparatory]
    assert acting and not edge.core.dispatcher.held
    (running,) = [s for s in edge.of(TaskStatus, effects) if s.state == "running"]
    assert running.task_id == "f002" and running.after_done == ("f001",)
    finish_all(edge)
    assert edge.states("f002")[-1] == "completed"


def test_a_task_waiting_for_another_to_end_is_not_released_by_its_start(edge) -> None:
    """`after_end`: f002 waits for f001 to be done — f001 running does not release its
    acting steps; f001 completed does."""
    edge.task("f002", "trapped_person", 150, 150, after=("f001",))
    edge.plan([PlannedTask(task_id="f002", proposition="p_f002", earliest_start=1.0,
                           expected_end=100.0, after=("f001",), after_end=("f001",))])
    preparatory = set(domain().preparatory_skills)
    finish_all(edge)
    assert edge.core.dispatcher.held, "the acting steps are held"
    effects = edge.status_of("f001", "running", group="g2")
    assert not [d for d in edge.dispatches(effects) if d.subtask.skill not in preparatory]
    assert edge.core.dispatcher.held and "running" not in edge.states("f002")
    effects = edge.status_of("f001", "completed", group="g2")
    assert [d for d in edge.dispatches(effects) if d.subtask.skill not in preparatory]
    assert not edge.core.dispatcher.held


@pytest.mark.parametrize("when", ["generating", "scheduled"])
def test_a_released_task_not_started_is_held_again_when_it_must_wait(edge, when) -> None:
    """f002 is released (nothing before it) but has not started when a new revision says it
    waits for f001 (e.g. a rescue found meanwhile): only its observing prefix runs, and it
    acts once f001 is completed."""
    from dataclasses import replace

    edge.hold_jobs = True
    edge.task("f002", "trapped_person", 150, 150)
    (generation,) = edge.pending
    if when == "scheduled":
        edge.run_job(generation)
        edge.settle()
        (solve,) = edge.pending  # its steps are in the dispatcher, the solve is out
        assert edge.core.tasks["f002"].state == "scheduled"
    (planned,) = edge._planned
    edge.plan([replace(planned, after=("f001",))])
    edge.hold_jobs = False
    edge.run_job(generation if when == "generating" else solve)
    edge.settle()
    preparatory = set(domain().preparatory_skills)
    finish_all(edge)
    assert {d.subtask.skill for d in edge.dispatches()} <= preparatory
    assert "running" not in edge.states("f002") and edge.core.dispatcher.held
    effects = edge.status_of("f001", "completed", group="g2")
    assert [d for d in edge.dispatches(effects) if d.subtask.skill not in preparatory]
    finish_all(edge)
    assert edge.states("f002")[-1] == "completed"
    assert edge.core.module_counts["subtask_generation"] == 1  # not generated twice


def test_a_rescue_found_anywhere_holds_a_queued_flame_at_once(edge) -> None:
    """f002 (an alkane flame) is released but not started when another group's robot finds
    a trapped person: the edge holds f002's acting steps at once (the plant's declared
    rescue-first rule), before any new plan, and lets them go when the rescue starts."""
    from ltlswarm.planners.effects import Received
    from ltlswarm.protocols.messages import Position, TaskInstance

    edge.hold_jobs = True
    edge.task("f002", "alkane_gas_flame", 150, 150)
    (generation,) = edge.pending
    edge.feed(Received(edge.keys.tasks(), TaskInstance(
        task_id="f009", task_type="trapped_person", category="casualty_rescue", site="plant",
        position=Position(x=400.0, y=400.0), proposition="tp_9", detected_by="g2_uav1",
        detected_at=edge.now)))
    assert edge.core.tasks["f002"].after == ("f009",) and not edge.core.tasks["f002"].released
    edge.hold_jobs = False
    edge.run_job(generation)
    edge.settle()
    preparatory = set(domain().preparatory_skills)
    finish_all(edge)
    assert {d.subtask.skill for d in edge.dispatches()} <= preparatory
    effects = edge.status_of("f009", "running", group="g2")
    assert [d for d in edge.dispatches(effects) if d.subtask.skill not in preparatory]
    finish_all(edge)
    assert edge.states("f002")[-1] == "completed"


def test_the_dispatcher_takes_one_update_at_a_time(edge) -> None:
    """While one re-plan's solve is out, a second task's update waits for it (no second
    solve, no refused update); it starts when the first is done, with the second task."""
    edge.hold_jobs = True
    edge.task("f001", "trapped_person", 150, 150)
    (generation,) = edge.pending
    edge.run_job(generation)
    edge.settle()
    (first,) = edge.pending
    assert first.compute.module == "subtask_assignment" and edge.core.dispatcher_busy
    edge.task("f003", "trapped_person", 300, 100)
    edge.run_job(next(j for j in edge.pending if j.compute.module == "subtask_generation"))
    edge.settle()
    assert edge.pending == [first], "a second solve started while the first was out"
    assert edge.core.waiting(DISPATCHER)
    after_first = edge.run_job(first)
    (second,) = [e for e in after_first if isinstance(e, Job)]
    assert second.compute.module == "subtask_assignment" and not edge.core.waiting(DISPATCHER)
    assert {d.subtask.task_id for d in edge.dispatches(after_first)} == {"f001"}
    planned = {s.task for s in second.compute.args[0].instance.subtasks}
    assert "f003" in planned  # the second update saw the first one's outcome and f003
    edge.run_job(second)
    refused = [e for e in edge.effects if isinstance(e, Log) and "refused" in e.event]
    assert not refused and not edge.core.failures


def test_a_report_that_waited_behind_a_replan_of_its_step_is_stale(edge) -> None:
    """While a solve is out, the inspection fails (its clearing, already sent, is recalled
    and both are sent again) and then the clearing's robots report the first round done:
    that report is about a round that is over, so it completes nothing; the step's second
    round runs and the task still completes."""
    edge.task("f001", "trapped_person", 150, 150)
    rounds = by_subtask(edge.dispatches())
    inspection, clearing = (rounds[f"f001.scheme_1r1.step_{n}"] for n in (1, 2))
    assert clearing[0].subtask.skill == "cleanup" and inspection[0].subtask.skill == "inspection"
    edge.hold_jobs = True
    edge.task("f003", "trapped_person", 300, 100)  # its solve holds the dispatcher
    edge.run_job(next(j for j in edge.pending if j.compute.module == "subtask_generation"))
    edge.settle()
    (solve,) = edge.pending
    assert solve.compute.module == "subtask_assignment" and edge.core.dispatcher_busy
    edge.report(inspection[0], "failed", "blocked")  # waits its turn
    edge.report(clearing[0])
    edge.report(clearing[1])  # the clearing's round 1 is done: waits behind the failure
    edge.hold_jobs = False
    before = len(edge.dispatches())
    edge.run_job(solve)
    stale = [e for e in edge.effects if isinstance(e, Log) and e.event == "edge.stale_report"]
    assert [e.fields["subtask"] for e in stale] == [clearing[0].subtask.subtask_id]
    assert edge.core.dispatcher.state[clearing[0].subtask.subtask_id] == "dispatched"
    again = by_subtask(edge.dispatches()[before:])
    assert clearing[0].subtask.subtask_id in again, "the clearing runs again after the retry"
    finish_all(edge)
    assert edge.states("f001")[-1] == "completed" and not edge.core.failures
    refused = [e for e in edge.effects if isinstance(e, Log) and "refused" in e.event]
    assert not refused


def test_a_task_withdrawn_during_a_solve_is_not_dispatched() -> None:
    """`begin`, then the task is withdrawn while its solve runs: `finish` sends nothing of
    it, only the other task's work."""
    dispatcher = RollingDispatcher([robot("r1", ["a"]), robot("r2", ["a"])],
                                   uncertainty_budget=100.0, seconds=1.0, seed=7)
    steps = [subtask("t1.s.1", "a", task="t1", scheme="s"),
             subtask("t2.s.1", "a", task="t2", scheme="s", at=(5.0, 0.0))]
    job = dispatcher.begin(TaskAdded(0.0, tuple(steps)))
    assert job is not None
    withdrawal = dispatcher.withdraw_task("t1", "cancelled")
    plan = job.run()
    assert {e.subtask for e in plan.schedule} == {"t1.s.1", "t2.s.1"}  # planned before
    decisions = dispatcher.finish(plan)
    assert [d.subtask for d in decisions] == ["t2.s.1"]
    assert withdrawal.abandoned == ("t1.s.1",) and dispatcher.state["t1.s.1"] == "abandoned"
    assert "t1.s.1" not in dispatcher.running
