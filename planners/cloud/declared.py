"""The declared missions at the cloud: the global trace, its live verdicts, the waits.

The cloud owns the global trace of task events (planners.ltl.parametric): `found` when it
accepts a task, `start` at its first `running` report, `done` at its completion, `ended`
when it fails or is cancelled, each timed by the report's mission time. Every event is
checked at once against every active declared mission (the domain's missions file and
the type-level `MissionSpec`s operators submit); a broken binding is an `ltl_violation`
event and a `MissionStatus` with the offending slice, the moment it is recorded.

What planning must do follows from the same monitor: a task may not start while
starting it would break a binding (`waits_of`); the tasks that binding still waits for
join its `after` list (the edges release it when they are completed, which is at least
as strict as the rules' start order). A newly found task can make queued tasks of any
group and batch wait (`hold_back`); a rule that can no longer be kept is reported as
`ltl_unkeepable` with the reason, and does not block.
"""

from __future__ import annotations

from collections.abc import Iterable

from ltlswarm.planners.cloud.base import CloudBase
from ltlswarm.planners.cloud.state import CloudTask
from ltlswarm.planners.ltl.parametric import DeclaredMission, EventKind, Violation
from ltlswarm.protocols.mission import MissionStatus, MissionVerdict, TraceEvent

NOT_STARTED = frozenset({"found", "allocated", "scheduled"})


def declare_all(cloud: CloudBase, missions: Iterable[DeclaredMission]) -> None:
    """Start monitoring `missions` (the past trace is judged too) and announce them."""
    for mission in missions:
        broken = cloud.monitor.add(mission)
        publish_verdict(cloud, mission.name, f"declared ({mission.source})")
        for violation in broken:
            _report_violation(cloud, violation)


def record(cloud: CloudBase, task: CloudTask, kind: EventKind, time: float) -> None:
    """One event of the global trace: check it, publish it, keep it with the task."""
    if task.abbreviation == "" or any(k == kind for k, _ in task.events):
        return
    at = max(0.0, time)
    task.events = (*task.events, (kind, at))
    broken = cloud.monitor.record(task.task_id, task.abbreviation, kind, at)
    event = cloud.monitor.trace[-1] if cloud.monitor.trace else None
    if event is not None and event.task_id == task.task_id and event.kind == kind:
        cloud.publish(cloud.keys.trace(), TraceEvent(
            task_id=task.task_id, task_type=task.abbreviation, kind=kind, time=at,
            seq=event.seq))
    for violation in broken:
        _report_violation(cloud, violation)
    retracted = cloud.monitor.take_retracted()
    for violation in retracted:
        cloud.raise_event("ltl_violation_retracted", violation.mission,
                          f"{violation.describe()}: retracted, {task.task_id}'s {kind} at "
                          f"{at:.1f} s was heard late", task.group or "")
    touched = {v.mission for v in (*broken, *retracted)}
    for name in sorted(touched):
        publish_verdict(cloud, name, f"{kind} of {task.task_id}")


def _report_violation(cloud: CloudBase, violation: Violation) -> None:
    detail = violation.describe()
    cloud.log("warning", "cloud.ltl_violation", mission=violation.mission,
              rule=violation.rule, binding=dict(violation.binding), time=violation.time)
    group = cloud.tasks[violation.event.task_id].group if (
        violation.event.task_id in cloud.tasks) else ""
    cloud.raise_event("ltl_violation", violation.mission, detail, group or "")


def publish_verdict(cloud: CloudBase, name: str, detail: str = "") -> None:
    """The MissionStatus of declared mission `name` (verdict over the trace so far)."""
    verdict = cloud.monitor.verdict(name)
    status: MissionVerdict = "violated" if verdict.verdict == "violated" else "pending"
    trace: tuple[str, ...] = ()
    if verdict.violations:
        trace = tuple(f"{e.time:.1f} {e.letter} {e.task_id}"
                      for e in verdict.violations[-1].prefix)
    cloud.publish(cloud.keys.mission_status(), MissionStatus(
        mission_id=name, status=status, time=max(0.0, cloud.now), distance=None,
        trace=trace, detail=detail[:2000], formula=verdict.formula[:8000],
        declared=True))


def waits_of(cloud: CloudBase, task: CloudTask) -> tuple[str, ...]:
    """The open tasks `task` must wait for under the active missions (nothing when it
    has started); reports each rule that can no longer be kept, once."""
    blocked = cloud.monitor.blockers(task.task_id)
    for reason in blocked.unkeepable:
        if (task.task_id, reason) not in cloud.unkeepable:
            cloud.unkeepable.add((task.task_id, reason))
            cloud.raise_event("ltl_unkeepable", task.task_id,
                              f"{task.task_id} may start although {reason}: the order can "
                              "no longer be kept", task.group or task.source_group)
    return tuple(p for p in blocked.predecessors if p in cloud.tasks)


def hold_back(cloud: CloudBase, found: CloudTask) -> None:
    """After `found` joined the trace: every allocated task not started yet that must now
    wait for it (or for anything else) gets the wait in its `after`, its group a plan."""
    changed: set[str] = set()
    touched: list[CloudTask] = []
    for task in cloud.tasks.values():
        if task is found or task.state not in NOT_STARTED or task.state == "found":
            continue
        extra = tuple(w for w in waits_of(cloud, task) if w not in task.after)
        if extra:
            task.after = (*task.after, *extra)
            touched.append(task)
            if task.group:
                changed.add(task.group)
            cloud.log("info", "cloud.task_waits", task=task.task_id, waits_for=list(extra),
                      because=found.task_id)
    if touched:
        cloud.persist("mission_wait", touched)
        cloud.publish_plans(changed)

