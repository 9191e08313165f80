"""The declared missions at the cloud: the global trace, its live verdicts, the waits.

The cloud owns the global trace of task events (planners.ltl.parametric): `found` when it
accepts a task, `start` at its first `running` report, `done` at its completion, `ended`
when it fails or is cancelled, each timed by the report's mission time. Every event is
checked at once against every active declared mission (the domain's missions file and
the type-level `MissionSpec`s operators submit); a broken binding is an `ltl_violation`
event and a `MissionStatus` with the offending slice, the moment it is recorded.

What planning must do follows from the same monitor: a task may not start while starting
it would break a binding (`waits_of`); the tasks that binding still waits for join its
`after` list (the edges release it once they have started or ended: the rules' own start
order), and those whose start does not lift the block (a rule that waits for a task to be
done) its `after_end` too (released once they have ended). A newly found task can make
queued tasks of any group and batch wait (`hold_back`); a rule that can no longer be kept
is reported as `ltl_unkeepable` with the reason, and does not block.
"""

from __future__ import annotations

from collections.abc import Generator, Iterable
from typing import Any

from ltlswarm.planners.cloud.base import CloudBase
from ltlswarm.planners.cloud.state import CloudTask
from ltlswarm.planners.ltl import LtlSyntaxError
from ltlswarm.planners.ltl.parametric import (
    DeclaredMission,
    EventKind,
    MissionDeclarationError,
    Violation,
    conflicting,
    declare,
    typed_proposition,
)
from ltlswarm.protocols.messages import MissionSpec
from ltlswarm.protocols.mission import MissionStatus, MissionVerdict, TraceEvent

Flow = Generator[Any, Any, None]
QUEUED = frozenset({"allocated", "scheduled"})  # with a group, not started


def declare_all(cloud: CloudBase, missions: Iterable[DeclaredMission]) -> None:
    """Start monitoring `missions` (the past trace is judged too) and announce them."""
    for mission in missions:
        broken = cloud.monitor.add(mission)
        publish_verdict(cloud, mission.name, f"declared ({mission.source})")
        for violation in broken:
            _report_violation(cloud, violation)


def record(cloud: CloudBase, task: CloudTask, kind: EventKind, time: float) -> None:
    """One event of the global trace: check it, publish it, keep it with the task. A
    repeat is news only when it is timed earlier (a later report says the task started
    before the first one heard did): the event moves there (same seq, earlier time)."""
    at = max(0.0, time)
    known = next((t for k, t in task.events if k == kind), None)
    if task.abbreviation == "" or (known is not None and known <= at):
        return
    broken = cloud.monitor.record(task.task_id, task.abbreviation, kind, at)
    instance = cloud.monitor.instances.get(task.task_id)
    event = next((e for e in instance.events if e.kind == kind), None) if instance else None
    if event is not None:
        task.events = (*((k, t) for k, t in task.events if k != kind), (kind, event.time))
        cloud.publish(cloud.keys.trace(), TraceEvent(
            task_id=task.task_id, task_type=task.abbreviation, kind=kind, time=event.time,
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
    """The MissionStatus of declared mission `name`: violated (the latest violation's
    slice as its trace) or pending, from the monitor's standing violations — not a walk
    over every binding, which this runs after each event that broke one."""
    broken = [v for v in cloud.monitor.violations if v.mission == name]
    status: MissionVerdict = "violated" if broken else "pending"
    trace = tuple(f"{e.time:.1f} {e.letter} {e.task_id}" for e in broken[-1].prefix) \
        if broken else ()
    cloud.publish(cloud.keys.mission_status(), MissionStatus(
        mission_id=name, status=status, time=max(0.0, cloud.now), distance=None,
        trace=trace, detail=detail[:2000],
        formula=cloud.monitor.missions[name].formula[:8000], declared=True))


def add_waits(cloud: CloudBase, task: CloudTask) -> tuple[str, ...]:
    """Add what the active missions make `task` wait for to its `after` (and `after_end`,
    the waits for a task to end); the tasks newly waited for (or waited for longer)."""
    starts, ends = waits_of(cloud, task)
    extra = tuple(w for w in starts if w not in task.after)
    longer = tuple(w for w in ends if w not in task.after_end)
    task.after = (*task.after, *extra)
    task.after_end = (*task.after_end, *longer)
    return tuple(dict.fromkeys((*extra, *longer)))


def waits_of(cloud: CloudBase, task: CloudTask) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The open tasks `task` must wait for under the active missions (nothing when it has
    started), and those of them it must wait to END; reports each rule that can no longer
    be kept, once."""
    blocked = cloud.monitor.blockers(task.task_id)
    for reason in blocked.unkeepable:
        if (task.task_id, reason) not in cloud.unkeepable:
            cloud.unkeepable.add((task.task_id, reason))
            cloud.raise_event("ltl_unkeepable", task.task_id,
                              f"{task.task_id} may start although {reason}: the order can "
                              "no longer be kept", task.group or task.source_group)
    return (tuple(p for p in blocked.predecessors if p in cloud.tasks),
            tuple(p for p in blocked.until_end if p in cloud.tasks))


def hold_back(cloud: CloudBase, found: CloudTask | None = None) -> None:
    """After `found` joined the trace (or a mission was declared): every allocated task not
    started yet that must now wait gets the wait in its `after`, its group a plan."""
    changed: set[str] = set()
    touched: list[CloudTask] = []
    for task in cloud.tasks.values():
        if task is found or task.state not in QUEUED:
            continue
        extra = add_waits(cloud, task)
        if extra:
            touched.append(task)
            if task.group:
                changed.add(task.group)
            cloud.log("info", "cloud.task_waits", task=task.task_id, waits_for=list(extra),
                      because=found.task_id if found else "a new mission")
    if touched:
        cloud.persist("mission_wait", touched)
        cloud.publish_plans(changed)


def is_declared(formula_propositions: frozenset[str]) -> bool | None:
    """True: all typed events (a declared mission); False: none (instance propositions);
    None: a mix (refused)."""
    typed = {p for p in formula_propositions if typed_proposition(p)}
    if typed and typed == formula_propositions:
        return True
    return None if typed else False


def submit(cloud: CloudBase, msg: MissionSpec) -> Flow:
    """An operator's declared mission: checked (syntax, vocabulary, a group able to do
    each type, no conflict with the active missions), then monitored from the trace so
    far and planned with; or refused with the reason, the active missions untouched."""
    name = msg.mission_id
    if name in cloud.monitor.missions:
        refuse(cloud, msg, f"rejected: a mission {name} is already active (withdraw it first)")
        return
    try:
        mission = declare(name, msg.formula, cloud.domain.task_propositions(),
                          text=msg.description, source=f"operator {msg.operator_id}")
    except (LtlSyntaxError, MissionDeclarationError, RecursionError) as error:
        refuse(cloud, msg, f"rejected: {error}")
        return
    undoable = [t for t in sorted(mission.types) if not _some_group_can(cloud, t)]
    if undoable:
        refuse(cloud, msg, "rejected: no live group can do " + "; ".join(
            f"{t} (needs {', '.join(sorted(_skills_of(cloud, t)))})" for t in undoable))
        return
    reasons = yield from cloud.compute("task_comprehension", "mission_spec", conflicting,
                                       mission, tuple(cloud.monitor.missions.values()))
    if reasons:
        refuse(cloud, msg, "rejected: it cannot be kept together with " + "; ".join(reasons))
        return
    if name in cloud.monitor.missions:  # the same name was accepted while we checked
        refuse(cloud, msg, f"rejected: a mission {name} is already active")
        return
    declare_all(cloud, [mission])
    remember_missions(cloud)
    cloud.log("info", "cloud.mission_declared", mission=name, source=mission.source,
              rules=len(mission.rules))
    publish_verdict(cloud, name, f"accepted from {msg.operator_id}: {len(mission.rules)} rules")
    hold_back(cloud)


def withdraw_mission(cloud: CloudBase, msg: MissionSpec) -> None:
    """Stop monitoring and planning with mission `msg.mission_id` (waits already placed
    stay until their tasks start)."""
    name = msg.mission_id
    if name not in cloud.monitor.missions:
        refuse(cloud, msg, f"rejected: no active mission {name}")
        return
    mission = cloud.monitor.withdraw(name)
    remember_missions(cloud)
    cloud.log("info", "cloud.mission_withdrawn", mission=name, by=msg.operator_id)
    cloud.publish(cloud.keys.mission_status(), MissionStatus(
        mission_id=name, status="pending", time=max(0.0, cloud.now),
        detail=f"withdrawn by {msg.operator_id}", formula=mission.formula[:8000],
        declared=True))


def remember_missions(cloud: CloudBase) -> None:
    """The operators' declared missions, for a restarted cloud (the domain's come back
    with the domain)."""
    cloud.remember("declared_missions", [
        {"name": m.name, "formula": m.formula, "text": m.text, "source": m.source}
        for m in cloud.monitor.missions.values() if m.source != "domain"])


def refuse(cloud: CloudBase, msg: MissionSpec, detail: str) -> None:
    """A MissionSpec refused: the reason as a MissionStatus whose detail starts with
    `rejected:` (the active missions are untouched)."""
    cloud.log("warning", "cloud.mission_rejected", mission=msg.mission_id, detail=detail)
    cloud.publish(cloud.keys.mission_status(), MissionStatus(
        mission_id=msg.mission_id, status="pending", time=max(0.0, cloud.now),
        distance=None, detail=detail[:2000]))


def _skills_of(cloud: CloudBase, task_type: str) -> frozenset[str]:
    feature = cloud.domain.task_with_proposition(task_type)
    return frozenset(skill for skill, _ in feature.required_skills) if feature else frozenset()


def _some_group_can(cloud: CloudBase, task_type: str) -> bool:
    needed = _skills_of(cloud, task_type)
    return any(needed <= view.skills for view in cloud.group_views(max(0.0, cloud.now)))
