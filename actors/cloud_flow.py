"""Batches, allocation and the task lifecycle of the mission cloud (see actors.mission_cloud).

New input (tasks, type approvals, resources, operator missions) is `ltlswarm.actors.cloud_intake`.

Functions take the `MissionCloud` as first argument and run in its actor order (one at a
time); CPU work (comprehension, allocation, monitor steps, store writes) goes through
`cloud.timed`, i.e. a worker thread, with its `ModuleTiming` published.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import replace
from typing import TYPE_CHECKING

import structlog

from ltlswarm.actors.cloud_allocation import (
    allocate_batch,
    best_group_for,
    missing_skills,
    nearest_placements,
)
from ltlswarm.actors.cloud_state import OPEN_STATES, CloudTask, MissionRun
from ltlswarm.actors.missions_builder import TaskFacts, batch_formula, instance_after
from ltlswarm.planners.ltl import MissionAutomata
from ltlswarm.protocols.mission import TaskStatus

if TYPE_CHECKING:
    from ltlswarm.actors.mission_cloud import MissionCloud

log = structlog.get_logger("ltlswarm.cloud")


def _facts(task: CloudTask) -> TaskFacts:
    return TaskFacts(task.task_id, task.proposition, task.abbreviation, task.category)


async def persist(cloud: MissionCloud, trigger: str, tasks: Sequence[CloudTask],
                  runs: Sequence[MissionRun] = ()) -> None:
    """Write tasks and missions in one transaction (module data_management)."""
    store = cloud.store
    if store is None:
        return
    records = [t.to_record() for t in tasks]
    missions = [(r.to_record(), r.meta()) for r in runs]

    def write() -> None:
        with store.transaction():
            for task_record in records:
                store.upsert_task(task_record)
            for mission_record, meta in missions:
                store.save_mission(mission_record)
                store.put_meta(f"mission:{mission_record.mission_id}", meta)

    await cloud.timed("data_management", trigger, write)

# ---------------------------------------------------------------- batches and allocation
async def form_batches(cloud: MissionCloud, now: float) -> None:
    """Turn waiting tasks into batch missions when the batch is full or has waited enough."""
    pending = sorted(
        (t for t in cloud.tasks.values() if t.state == "found" and not t.held),
        key=lambda t: (t.detected_at, t.task_id),
    )
    if not pending:
        cloud.pending_since = None
        return
    if cloud.pending_since is None:
        cloud.pending_since = now
    size = max(1, cloud.settings.batch_size)
    if len(pending) < size and now - cloud.pending_since < cloud.settings.batch_window_s:
        return
    buckets: dict[str, list[CloudTask]] = {}
    for task in pending:  # one batch per detecting group: S1's rules are local priorities
        key = task.source_group if cloud.settings.batch_by_group else ""
        buckets.setdefault(key, []).append(task)
    for bucket in buckets.values():
        for first in range(0, len(bucket), size):
            chunk = bucket[first:first + size]
            fresh = any(t.abbreviation in cloud._fresh_types for t in chunk)
            await allocate_tasks(cloud, chunk, now, "new_task_type" if fresh else
                                 "new_task_instance")
    cloud.pending_since = None
    cloud._fresh_types.clear()


async def allocate_tasks(cloud: MissionCloud, batch: list[CloudTask], now: float,
                         trigger: str) -> None:
    """One batch: mission formula, `after` lists, tree search, plans, mission status."""
    views = cloud.group_views(now)
    mission_id = cloud.next_mission_id()
    precedence = cloud.precedence
    budget, seed = cloud.settings.allocation_budget_s, cloud.settings.seed

    def reason():
        gaps = {t.task_id: missing_skills(cloud.to_allocate(t), views) for t in batch}
        placeable = [t for t in batch if not gaps[t.task_id]]
        facts = [_facts(t) for t in placeable]
        formula = batch_formula(facts)
        after = instance_after(facts, precedence)
        allocs = [cloud.to_allocate(t) for t in placeable]
        result = allocate_batch(mission_id, formula, allocs, views, budget_s=budget, seed=seed)
        placements = result.placements or nearest_placements(allocs, views)
        return gaps, formula, after, placements, result, MissionAutomata.from_formula(formula)

    gaps, formula, after, placements, result, automata = await cloud.timed(
        "task_reasoning", trigger, reason)
    changed: set[str] = set()
    for task in batch:
        if gaps[task.task_id]:
            task.state = "failed"
            task.cause = f"no live group has the skills {', '.join(gaps[task.task_id])}"
            cloud.publish_status(task, "failed", task.cause)
    for placement in placements:
        task = cloud.tasks[placement.task_id]
        task.state, task.group, task.mission = "allocated", placement.group_id, mission_id
        task.start, task.end, task.after = placement.start, placement.end, after[task.task_id]
        task.updated_at = now
        changed.add(placement.group_id)
    run = MissionRun(mission_id, formula, automata, automata.initial(),
                     task_ids=tuple(p.task_id for p in placements), updated_at=now)
    cloud.missions[mission_id] = run
    log.info("cloud.batch_allocated", mission=mission_id, tasks=len(placements),
             status=result.status, groups=sorted(changed))
    await persist(cloud, trigger, batch, [run])
    cloud.publish_plans(changed)
    cloud.publish_mission(run, f"batch of {len(placements)} tasks; allocation {result.status}")


# ---------------------------------------------------------------- task lifecycle
async def on_task_status(cloud: MissionCloud, msg: TaskStatus) -> None:
    """An edge's report on one task (see the mission_cloud docstring)."""
    task = cloud.tasks.get(msg.task_id)
    if task is None:
        log.info("cloud.status_of_unknown_task", task=msg.task_id, group=msg.group_id)
        return
    if task.final and not (msg.state == "completed" and task.state != "completed"):
        return  # duplicates, and the echo of our own withdrawals
    if msg.state != "completed" and task.group and msg.group_id != task.group:
        return  # stale: from a group that no longer holds it
    now = max(0.0, cloud.now())
    task.updated_at = now
    if msg.state == "completed":
        await complete_task(cloud, task)
    elif msg.state in ("failed", "cancelled"):
        await drop_task(cloud, task, msg.state, msg.detail or f"{msg.state} by {msg.group_id}")
    elif msg.state == "escalated":
        await escalate(
            cloud, task, msg.group_id, msg.missing_skills, msg.detail, prefer=msg.prefer_group
        )
    elif msg.state == "running":
        task.state = "executing"
        task.attested = tuple(a for a in msg.after_done if a in task.after)
        await persist(cloud, "task_status", [task])
        if await _violating_missions(cloud, task):
            # statuses of different groups may arrive out of order: look again a bit later
            cloud.after_sim(cloud.settings.precedence_grace_s, lambda: _recheck(cloud, task))
    elif task.state != "executing":
        task.state = "scheduled"
        await persist(cloud, "task_status", [task])


def _runs_of(cloud: MissionCloud, task: CloudTask) -> list[MissionRun]:
    runs = [cloud.missions[task.mission]] if task.mission in cloud.missions else []
    runs += [r for r in cloud.missions.values()
             if r.kind == "operator" and task.proposition in r.propositions]
    return runs


async def _violating_missions(cloud: MissionCloud, task: CloudTask) -> list[str]:
    """Missions that completing `task` now would violate (module monitoring)."""
    runs = _runs_of(cloud, task)

    def check() -> list[str]:
        return [r.mission_id for r in runs
                if r.automata.is_violated(r.automata.advance(r.state, task.proposition))]

    return await cloud.timed("monitoring", "task_running", check)


async def _recheck(cloud: MissionCloud, task: CloudTask) -> None:
    """A task started too early, still so after the grace: withdraw it before it completes.
    Unless a predecessor's completion may be in flight (`_in_flight`: edges hear each
    other while a link to the cloud is down, and a staged task starts only once its edge
    saw the predecessors complete): look again after another grace."""
    if task.state != "executing":
        return  # completed (the monitor judged it), withdrawn or moved meanwhile
    bad = await _violating_missions(cloud, task)
    if not bad:
        return
    if _in_flight(cloud, task):
        cloud.after_sim(cloud.settings.precedence_grace_s, lambda: _recheck(cloud, task))
        return
    detail = f"{task.proposition} started before its predecessors; completing it would " \
             f"violate {', '.join(bad)}: withdrawn"
    cloud.raise_event("ltl_violation", task.task_id, detail, task.group or "")
    await withdraw(cloud, task, f"ltl_violation prevented: {detail}")


def _in_flight(cloud: MissionCloud, task: CloudTask) -> list[str]:
    """Open predecessors of `task` whose completion may not have reached the cloud yet:
    the task's edge saw them completed before it started (`TaskStatus.after_done`: the
    edges hear each other, but a link to the cloud may be down or between contacts), or
    they are held by another group whose edge is silent. (One edge's messages arrive in
    order: a same-group predecessor is in flight only if attested.)"""
    edges = {e.group: e.edge_id for e in cloud.config.edges}
    waiting = [cloud.tasks[a] for a in task.after if a in cloud.tasks]
    return [t.task_id for t in waiting if t.open and (
        t.task_id in task.attested
        or (t.group in edges and t.group != task.group and cloud.edge_silent(edges[t.group])))]


def _dependent_groups(cloud: MissionCloud, task_id: str) -> set[str]:
    """Groups holding an open task that waits for `task_id`."""
    return {t.group for t in cloud.tasks.values() if t.open and t.group and task_id in t.after}


async def withdraw(cloud: MissionCloud, task: CloudTask, cause: str) -> None:
    """Cancel a task: TaskStatus cancelled, plan revisions without it (and for its waiters)."""
    group = task.group
    task.state, task.cause = "cancelled", cause
    cloud.publish_status(task, "cancelled", cause)
    await persist(cloud, "withdraw", [task])
    cloud.publish_plans(({group} if group else set()) | _dependent_groups(cloud, task.task_id))


async def complete_task(cloud: MissionCloud, task: CloudTask) -> None:
    """A completion letter: advance every mission that reads it, report, handle violation.
    A letter that would violate a mission while a predecessor's completion may be in
    flight (`_in_flight`) waits, a grace at a time, for it: the letters' order at the cloud
    is then the links' doing, not the plant's (the edge acted only after it heard the
    predecessors complete). It waits until that predecessor completes or leaves the batch
    (failed, cancelled: then the letter counts), in memory only."""
    if task.state in OPEN_STATES and (held := _in_flight(cloud, task)) \
            and await _violating_missions(cloud, task):
        log.info("cloud.completion_waits", task=task.task_id, predecessors=held)
        cloud.after_sim(cloud.settings.precedence_grace_s,
                        lambda: _complete_if_open(cloud, task))
        return
    task.state, task.cause = "completed", ""
    runs = _runs_of(cloud, task)
    now = max(0.0, cloud.now())

    def monitor() -> list[tuple[MissionRun, bool]]:
        stepped = []
        for run in runs:
            was_violated = run.automata.is_violated(run.state)
            run.state = run.automata.advance(run.state, task.proposition)
            run.trace.append(task.proposition)
            run.updated_at = now
            stepped.append((run, not was_violated and run.automata.is_violated(run.state)))
        return stepped

    stepped = await cloud.timed("monitoring", "task_completed", monitor)
    await persist(cloud, "task_completed", [task], runs)
    for run, newly_violated in stepped:
        if newly_violated:
            detail = f"completion of {task.task_id} ({task.proposition}) violates {run.formula}"
            cloud.publish_mission(run, detail)
            cloud.raise_event("ltl_violation", run.mission_id, detail, task.group or "")
            await withdraw(cloud, task, f"ltl_violation: {detail}")
        else:
            cloud.publish_mission(run, f"{task.proposition} completed")


async def _complete_if_open(cloud: MissionCloud, task: CloudTask) -> None:
    """A waiting completion letter, tried again (unless withdrawn or moved meanwhile)."""
    if task.state in OPEN_STATES:
        await complete_task(cloud, task)


async def drop_task(cloud: MissionCloud, task: CloudTask, state: str, cause: str) -> None:
    """A task that will not complete: revise its batch mission and free its dependents."""
    task.state, task.cause = state, cause
    changed = {task.group} if task.group else set()
    for other in cloud.tasks.values():
        if task.task_id in other.after:
            other.after = tuple(a for a in other.after if a != task.task_id)
            if other.open and other.group:
                changed.add(other.group)
    runs: list[MissionRun] = []
    run = cloud.missions.get(task.mission or "")
    if run is not None and run.kind == "batch":
        remaining = [cloud.tasks[t] for t in run.task_ids
                     if t in cloud.tasks and cloud.tasks[t].state not in ("failed", "cancelled")]

        def revise() -> tuple[str, MissionAutomata]:
            formula = batch_formula([_facts(t) for t in remaining])
            return formula, MissionAutomata.from_formula(formula)

        formula, automata = await cloud.timed("task_reasoning", "task_dropped", revise)
        run.formula, run.automata = formula, automata
        run.task_ids = tuple(t.task_id for t in remaining)
        run.state = automata.run([p for p in run.trace if p in automata.propositions])
        runs.append(run)
    await persist(cloud, "task_dropped", [task], runs)
    cloud.publish_plans({g for g in changed if g})
    for revised in runs:
        cloud.publish_mission(revised, f"{task.task_id} {state} ({cause}); mission revised")


async def escalate(cloud: MissionCloud, task: CloudTask, from_group: str,
                   missing: tuple[str, ...], detail: str, prefer: str = "") -> None:
    """Re-allocate a task its group cannot do to another capable group, else fail it.
    `prefer`: the group the reporting edge expects to start it soonest (it sees every
    group's queue of scarce skills, which the cloud's per-group queue does not); used when
    that group is live, untried and capable, else the search picks among all of them."""
    now = max(0.0, cloud.now())
    tried = tuple(dict.fromkeys((*task.tried, from_group)))
    skills = task.skills | frozenset(missing)
    views = cloud.group_views(now, exclude=set(tried))
    wanted = replace(cloud.to_allocate(task), skills=skills)
    views = [v for v in views if v.id == prefer and v.can_do(wanted)] or views
    search = functools.partial(best_group_for, budget_s=cloud.settings.escalation_budget_s)
    placement = await cloud.timed("task_reasoning", "escalated", search, wanted, views)
    task.tried, task.skills = tried, skills
    if placement is None:
        cause = (f"escalated by {from_group} ({detail or 'missing ' + ', '.join(missing)}); "
                 f"no other live group has {', '.join(sorted(skills))}")
        cloud.publish_status(task, "failed", cause)
        await drop_task(cloud, task, "failed", cause)
        return
    task.group, task.state = placement.group_id, "allocated"
    task.start, task.end = placement.start, placement.end
    log.info("cloud.escalated", task=task.task_id, source=from_group, target=task.group)
    if cloud.store is not None:
        cloud.store.append_event(now, "escalation", cloud.actor_id,
                                 {"task": task.task_id, "from": from_group, "to": task.group})
    await persist(cloud, "escalated", [task])
    cloud.publish_plans({from_group, placement.group_id})


async def evacuate_group(cloud: MissionCloud, group: str) -> None:
    """A group's edge is gone: every open task of it is escalated to the others."""
    for task in [t for t in cloud.tasks.values() if t.open and t.group == group]:
        await escalate(cloud, task, group, (), f"edge of {group} lost")

