"""Batch missions: waiting tasks become a mission, allocated to groups by the tree search.

Pending tasks form a mission every `batch_window_s` of mission time after the first one
waits, or as soon as `batch_size` wait, one batch per detecting group. Each task's
`after` list is what the declared missions make it wait for (`declared.add_waits`, over
every open task, whatever its batch or group); the batch's planning formula is `F p` per
task. The tree search
(`planners.allocation`) places the batch on the live groups after their current queues, in
a worker thread (module task_reasoning) over immutable inputs; each changed group gets a
`GroupPlan` with all its open tasks in scheduled order.
"""

from __future__ import annotations

from collections.abc import Generator, Sequence
from typing import Any

from ltlswarm.planners.allocation.instance import Group, Task
from ltlswarm.planners.allocation.timing import ScheduledTask
from ltlswarm.planners.cloud.allocation import (
    BatchAllocation,
    allocate_batch,
    missing_skills,
    nearest_placements,
)
from ltlswarm.planners.cloud.base import CloudBase
from ltlswarm.planners.cloud.declared import add_waits
from ltlswarm.planners.cloud.missions import TaskFacts, batch_formula
from ltlswarm.planners.cloud.state import CloudTask, MissionRun
from ltlswarm.planners.ltl import MissionAutomata

Flow = Generator[Any, Any, None]


def facts(task: CloudTask) -> TaskFacts:
    """What the mission builder needs of a task."""
    return TaskFacts(task.task_id, task.proposition, task.abbreviation, task.category)


def form_batches(cloud: CloudBase, now: float) -> Flow:
    """Turn waiting tasks into batch missions when the batch is full or has waited enough."""
    pending = sorted((t for t in cloud.tasks.values() if t.state == "found" and not t.held),
                     key=lambda t: (t.detected_at, t.task_id))
    if not pending:
        cloud.pending_since = None
        return
    if cloud.pending_since is None:
        cloud.pending_since = now
    size = max(1, cloud.settings.batch_size)
    if len(pending) < size and now - cloud.pending_since < cloud.settings.batch_window_s:
        return
    buckets: dict[str, list[CloudTask]] = {}
    for task in pending:
        key = task.source_group if cloud.settings.batch_by_group else ""
        buckets.setdefault(key, []).append(task)
    for bucket in buckets.values():
        for first in range(0, len(bucket), size):
            chunk = bucket[first:first + size]
            fresh = any(t.abbreviation in cloud.fresh_types for t in chunk)
            yield from allocate_tasks(cloud, chunk, now,
                                      "new_task_type" if fresh else "new_task_instance")
    cloud.pending_since = None
    cloud.fresh_types.clear()


Reasoned = tuple[dict[str, tuple[str, ...]], str, tuple[ScheduledTask, ...],
                 BatchAllocation, MissionAutomata]


def reason_batch(mission_id: str, batch: Sequence[tuple[Task, TaskFacts]],
                 views: Sequence[Group], budget_s: float, seed: int) -> Reasoned:
    """Pure (runs in a worker thread): the batch's skill gaps, planning formula,
    placements (the search's, else the nearest capable groups), result and automata."""
    gaps = {task.id: missing_skills(task, views) for task, _ in batch}
    placeable = [(task, fact) for task, fact in batch if not gaps[task.id]]
    formula = batch_formula([fact for _, fact in placeable])
    allocs = [task for task, _ in placeable]
    result = allocate_batch(mission_id, formula, allocs, views, budget_s=budget_s, seed=seed)
    placements = result.placements or nearest_placements(allocs, views)
    return gaps, formula, placements, result, MissionAutomata.from_formula(formula)


def allocate_tasks(cloud: CloudBase, batch: list[CloudTask], now: float, trigger: str) -> Flow:
    """One batch: mission formula, `after` lists, tree search, plans, mission status."""
    views = cloud.group_views(now)
    mission_id = cloud.next_mission_id()
    inputs = tuple((cloud.to_allocate(t), facts(t)) for t in batch)
    gaps, formula, placements, result, automata = yield from cloud.compute(
        "task_reasoning", trigger, reason_batch, mission_id, inputs, tuple(views),
        cloud.settings.allocation_budget_s, cloud.settings.seed)
    changed: set[str] = set()
    for task in batch:
        if gaps[task.task_id]:
            task.state = "failed"
            task.cause = f"no live group has the skills {', '.join(gaps[task.task_id])}"
            cloud.publish_status(task, "failed", task.cause)
    for placement in placements:
        task = cloud.tasks[placement.task_id]
        task.state, task.group, task.mission = "allocated", placement.group_id, mission_id
        # what the declared missions make it wait for now, in any batch or group
        task.start, task.end = placement.start, placement.end
        add_waits(cloud, task)
        task.updated_at = now
        changed.add(placement.group_id)
    run = MissionRun(mission_id, formula, automata, automata.initial(),
                     task_ids=tuple(p.task_id for p in placements), updated_at=now)
    cloud.missions[mission_id] = run
    cloud.log("info", "cloud.batch_allocated", mission=mission_id, tasks=len(placements),
              status=result.status, groups=sorted(changed))
    cloud.persist(trigger, batch, [run])
    cloud.publish_plans(changed)
    cloud.publish_mission(run, f"batch of {len(placements)} tasks; allocation {result.status}")
