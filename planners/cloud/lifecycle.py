"""The task lifecycle at the cloud: edges' reports, the monitors, escalation.

`TaskStatus` from an edge moves a task along the table of `protocols.lifecycle`
(allocated -> scheduled -> executing -> completed | failed | cancelled). Each start,
completion and end joins the global trace the declared missions are judged on (module
declared: a broken rule is an `ltl_violation` the moment its report arrives, timed by
when it happened; a start whose report names predecessors its edge saw start,
`after_done`, counts them as started by then, even when their own reports are still on
their way). A completion also advances the batch missions (`F p` per task: the
allocation's progress) and the operator missions over task instances that read it
(module monitoring; a violation of one of those is an `ltl_violation` too). `escalated`
(or a lost edge) re-allocates a task to another capable group, else it fails with the
cause; a failed or cancelled task leaves its batch mission, whose formula is rebuilt over
the rest, and the `after` lists of the tasks that waited for it.
"""

from __future__ import annotations

from collections.abc import Generator, Sequence
from dataclasses import dataclass, replace
from typing import Any

from ltlswarm.planners.cloud import declared
from ltlswarm.planners.cloud.allocation import best_group_for
from ltlswarm.planners.cloud.base import CloudBase, Persist
from ltlswarm.planners.cloud.batches import facts
from ltlswarm.planners.cloud.missions import batch_formula
from ltlswarm.planners.cloud.state import CloudTask, MissionRun
from ltlswarm.planners.ltl import MissionAutomata, MissionState
from ltlswarm.protocols.lifecycle import Act, act_on
from ltlswarm.protocols.mission import TaskStatus

Flow = Generator[Any, Any, None]


@dataclass(frozen=True)
class EvacuateIfLost:
    """Timer: a lost edge's grace is over; move its tasks if it is still lost."""

    edge_id: str
    group: str


def on_task_status(cloud: CloudBase, msg: TaskStatus) -> Flow:
    """An edge's report on one task: what to do is `protocols.lifecycle`'s table."""
    task = cloud.tasks.get(msg.task_id)
    if task is None:
        cloud.log("info", "cloud.status_of_unknown_task", task=msg.task_id, group=msg.group_id)
        return
    from_holder = not task.group or msg.group_id == task.group
    act = act_on(task.state, msg.state, from_holder)
    if act is Act.IGNORE:
        return  # duplicates, stale reports, the echo of our own withdrawals
    task.updated_at = max(0.0, cloud.now)
    if act is Act.COMPLETE:
        yield from complete_task(cloud, task, msg.time)
    elif act is Act.DROP:
        yield from drop_task(cloud, task, msg.state, msg.detail or f"{msg.state} by {msg.group_id}",
                             msg.time)
    elif act is Act.ESCALATE:
        yield from escalate(cloud, task, msg.group_id, msg.missing_skills, msg.detail,
                            prefer=msg.prefer_group)
    elif act is Act.START:
        task.state = "executing"
        for seen in msg.after_done:  # its edge saw them start first: they did, by then
            if seen in cloud.tasks and seen in task.after:
                declared.record(cloud, cloud.tasks[seen], "start", msg.time)
        declared.record(cloud, task, "start", msg.time)
        cloud.persist("task_status", [task])
    else:  # Act.SCHEDULE
        task.state = "scheduled"
        cloud.persist("task_status", [task])


def runs_of(cloud: CloudBase, task: CloudTask) -> list[MissionRun]:
    """The missions that read `task`: its batch's, and operator missions naming it."""
    runs = [cloud.missions[task.mission]] if task.mission in cloud.missions else []
    runs += [r for r in cloud.missions.values()
             if r.kind == "operator" and task.proposition in r.propositions]
    return runs


def _advance_all(steps: Sequence[tuple[MissionAutomata, MissionState]], letter: str
                 ) -> list[tuple[MissionState, bool, bool]]:
    """(new state, was violated, is violated) per mission after `letter`."""
    out = []
    for automata, state in steps:
        after = automata.advance(state, letter)
        out.append((after, automata.is_violated(state), automata.is_violated(after)))
    return out


def complete_task(cloud: CloudBase, task: CloudTask, time: float | None = None) -> Flow:
    """A completion: the declared missions' `done` (timed by `time`, when the edge saw it),
    then the batch and instance missions' letter, their verdicts and violations."""
    task.state, task.cause = "completed", ""
    declared.record(cloud, task, "done", cloud.now if time is None else time)
    runs = runs_of(cloud, task)
    now = max(0.0, cloud.now)
    stepped = yield from cloud.compute("monitoring", "task_completed", _advance_all,
                                       tuple((r.automata, r.state) for r in runs),
                                       task.proposition)
    for run, (state, _, _) in zip(runs, stepped, strict=True):
        run.state = state
        run.trace.append(task.proposition)
        run.updated_at = now
    cloud.persist("task_completed", [task], runs)
    for run, (_, was_violated, violated) in zip(runs, stepped, strict=True):
        if violated and not was_violated:
            detail = f"completion of {task.task_id} ({task.proposition}) violates {run.formula}"
            cloud.publish_mission(run, detail)
            cloud.raise_event("ltl_violation", run.mission_id, detail, task.group or "")
        else:
            cloud.publish_mission(run, f"{task.proposition} completed")


def _revised(remaining: Sequence[Any]) -> tuple[str, MissionAutomata]:
    formula = batch_formula(list(remaining))
    return formula, MissionAutomata.from_formula(formula)


def drop_task(cloud: CloudBase, task: CloudTask, state: str, cause: str,
              time: float | None = None) -> Flow:
    """A task that will not complete: revise its batch mission and free its dependents."""
    task.state, task.cause = state, cause
    declared.record(cloud, task, "ended", cloud.now if time is None else time)
    changed = {task.group} if task.group else set()
    for other in cloud.tasks.values():
        if task.task_id in other.after:
            other.after = tuple(a for a in other.after if a != task.task_id)
            other.after_end = tuple(a for a in other.after_end if a != task.task_id)
            if other.open and other.group:
                changed.add(other.group)
    runs: list[MissionRun] = []
    run = cloud.missions.get(task.mission or "")
    if run is not None and run.kind == "batch":
        remaining = [cloud.tasks[t] for t in run.task_ids
                     if t in cloud.tasks and cloud.tasks[t].state not in ("failed", "cancelled")]
        formula, automata = yield from cloud.compute(
            "task_reasoning", "task_dropped", _revised, tuple(facts(t) for t in remaining))
        run.formula, run.automata = formula, automata
        run.task_ids = tuple(t.task_id for t in remaining)
        run.state = automata.run([p for p in run.trace if p in automata.propositions])
        runs.append(run)
    cloud.persist("task_dropped", [task], runs)
    cloud.publish_plans({g for g in changed if g})
    for revised in runs:
        cloud.publish_mission(revised, f"{task.task_id} {state} ({cause}); mission revised")


def _best_group(task: Any, views: Sequence[Any], budget_s: float) -> Any:
    return best_group_for(task, views, budget_s=budget_s)


def escalate(cloud: CloudBase, task: CloudTask, from_group: str, missing: tuple[str, ...],
             detail: str, prefer: str = "") -> Flow:
    """Re-allocate a task its group cannot do to another capable group, else fail it.
    `prefer`: the group the reporting edge expects to start it soonest; used when that
    group is live, untried and capable, else the search picks among all of them."""
    now = max(0.0, cloud.now)
    tried = tuple(dict.fromkeys((*task.tried, from_group)))
    skills = task.skills | frozenset(missing)
    views = cloud.group_views(now, exclude=set(tried))
    wanted = replace(cloud.to_allocate(task), skills=skills)
    views = [v for v in views if v.id == prefer and v.can_do(wanted)] or views
    placement = yield from cloud.compute("task_reasoning", "escalated", _best_group, wanted,
                                         tuple(views), cloud.settings.escalation_budget_s)
    task.tried, task.skills = tried, skills
    if placement is None:
        cause = (f"escalated by {from_group} ({detail or 'missing ' + ', '.join(missing)}); "
                 f"no other live group has {', '.join(sorted(skills))}")
        cloud.publish_status(task, "failed", cause)
        yield from drop_task(cloud, task, "failed", cause)
        return
    task.group, task.state = placement.group_id, "allocated"
    task.start, task.end = placement.start, placement.end
    cloud.log("info", "cloud.escalated", task=task.task_id, source=from_group, target=task.group)
    cloud.emit(Persist(events=((now, "escalation", cloud.actor_id,
                                {"task": task.task_id, "from": from_group, "to": task.group}),)))
    cloud.persist("escalated", [task])
    cloud.publish_plans({from_group, placement.group_id})


def evacuate_group(cloud: CloudBase, group: str) -> Flow:
    """A group's edge is gone: every open task of it is escalated to the others."""
    for task in [t for t in cloud.tasks.values() if t.open and t.group == group]:
        yield from escalate(cloud, task, group, (), f"edge of {group} lost")
