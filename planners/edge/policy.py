"""The edge's judgement calls (pure functions of its state): load balancing, resources,
robots that can staff a scheme, and look-ups from dispatcher subtasks back to scheme steps.

- `overload(edge, task)`: a scarce skill queued too deep here while another group would
  start the task clearly sooner, its holders' walk included (then the task is handed on);
- `blocked(edge, task)`: resources searched for in vain and known nowhere usable;
- `open_schemes`, `missing_skills`, `committed`, `waiting_on`;
- `step_of`, `resource_of`, `layer_of`: a dispatcher subtask id's scheme step.
"""

from __future__ import annotations

import math
from typing import Any

from ltlswarm.planners.edge.base import EdgeBase
from ltlswarm.planners.edge.tasks import FINAL_STATES, EdgeTask

OVERLOAD = 2.0  # queued tasks per holder of a scarce skill before handing work to others
HOLDER_TASK_S = 100.0  # a holder's time per queued task: a 40 s rescue + ~250 m at 4.5 m/s
HANDOFF_MARGIN_S = 100.0  # another group must start that much sooner (one task) to hand off


def overload(edge: EdgeBase, task: EdgeTask) -> tuple[str, str]:
    """Why this group should hand `task` to another: a skill it needs is held by few
    robots here and queued by at least `OVERLOAD` tasks per holder, and some other
    group would start the task at least `HANDOFF_MARGIN_S` sooner (`task_start`:
    every needed skill's queue and its holders' travel): (why, that group); else
    ("", ""). A task some group already gave up is never handed on again: each edge
    judges the others' queues from its own view, and a chain of hand-offs would end
    with every group tried and the task failed."""
    if task.tried:
        return "", ""
    needed = [s for s, _ in edge.domain.feature_types[task.task_type].required_skills]
    deep = [
        skill
        for skill in needed
        if (count := holder_count(edge, edge.group, skill)) > 0
        and (load(edge, edge.group, skill, exclude=task.task_id) + 1) / count >= OVERLOAD
    ]
    if not deep:
        return "", ""
    here = task_start(edge, edge.group, needed, task)
    others = {
        g: task_start(edge, g, needed, task)
        for g in sorted({r.group for r in edge.roster.robots} - {edge.group})
    }
    best = min(others, key=lambda g: others[g], default=None)
    if best is None or here - others[best] < HANDOFF_MARGIN_S:
        return "", ""
    skill = deep[0]
    why = (
        f"overloaded: {load(edge, edge.group, skill, exclude=task.task_id) + 1} tasks need "
        f"{skill} and {holder_count(edge, edge.group, skill)} robot(s) here have it (start in "
        f"~{here:.0f} s); {best} would start in ~{others[best]:.0f} s"
    )
    return why, best


def task_start(edge: EdgeBase, group: str, skills: list[str], task: EdgeTask) -> float:
    """Rough seconds until `group` could start `task`: the latest over its skills of
    `expected_start` with the group's queue for that skill plus this task."""
    exclude = task.task_id if group == edge.group else ""
    return max(
        expected_start(edge, group, s, load(edge, group, s, exclude=exclude) + 1, task.position)
        for s in skills
    )


def expected_start(edge: EdgeBase, group: str, skill: str, queued: int,
                   where: tuple[float, float]) -> float:
    """Rough seconds until a holder of `skill` in `group` could start a task at `where`
    with `queued` tasks (this one included) needing it: queue per holder times
    `HOLDER_TASK_S`, plus the nearest holder's travel from its start (its group's base)."""
    capable = [
        r
        for r in edge.roster.robots
        if r.group == group
        and skill in edge.domain.robot_types[r.robot_type].skills
        and (group != edge.group or r.robot_id in edge.members.healthy)
    ]
    if not capable:
        return math.inf
    travel = min(math.dist(r.position[:2], where) / max(r.speed, 0.1) for r in capable)
    return (queued - 1) / len(capable) * HOLDER_TASK_S + travel


def holder_count(edge: EdgeBase, group: str, skill: str) -> int:
    """Robots of `group` with `skill` (here: healthy ones only)."""
    robots = [r for r in edge.roster.robots if r.group == group]
    if group == edge.group:
        robots = [r for r in robots if r.robot_id in edge.members.healthy]
    return sum(skill in edge.domain.robot_types[r.robot_type].skills for r in robots)


def load(edge: EdgeBase, group: str, skill: str, exclude: str = "") -> int:
    """Open tasks of `group` that need `skill` — or, for a reserved skill (the
    domain's reserved_skills of a robot type), any skill of the same reserved family: one
    robot of that type does them all, one at a time."""
    family = next((set(v) for v in edge.reserved_skills.values() if skill in v), {skill})
    count = 0
    for task_id, (holder, state) in edge.task_groups.items():
        if holder != group or task_id == exclude or state in FINAL_STATES:
            continue
        instance = edge.instances.get(task_id)
        kind = instance and edge.domain.canonical_feature(instance.task_type)
        if kind in edge.domain.feature_types and any(
            s in family for s, _ in edge.domain.feature_types[kind].required_skills
        ):
            count += 1
    return count


def blocked(edge: EdgeBase, task: EdgeTask) -> set[str]:
    """Resources searched for in vain near the task that the group knows nowhere usable
    (a portable one known anywhere can be fetched; a fixed one must be in range)."""
    found = set()
    for resource in task.unavailable:
        spec = edge.domain.resources.get(resource)
        known = edge.analyzer.resources.get(resource, {})
        limit = math.inf if spec is None or spec.portable else edge.settings.control_radius_m
        if not any(math.dist(p, task.position) <= limit for p in known.values()):
            found.add(resource)
    return found


def open_schemes(edge: EdgeBase, task: EdgeTask) -> list[str]:
    """Scheme ids of the task still open in the dispatcher."""
    return [
        sid for sid in task.scheme_ids if (task.task_id, sid) not in edge.dispatcher.dropped
    ]


def missing_skills(edge: EdgeBase, task: EdgeTask) -> tuple[str, ...]:
    """Skills no open scheme of the task can staff with the alive robots (() if one can)."""
    profile = edge.group_profile()
    gaps = []
    for scheme in task.schemes:
        if any(sid.startswith(scheme.scheme_id) for sid in open_schemes(edge, task)):
            need = {s.skill for s in scheme.steps if profile.capable(s.skill) < s.robots}
            if not need:
                return ()
            gaps.append(tuple(sorted(need)))
    return min(gaps, key=len) if gaps else ()


def committed(edge: EdgeBase, task: EdgeTask) -> bool:
    """A subtask of the task was dispatched: it is committed to that scheme."""
    return edge.dispatcher.commitment.get(task.task_id) is not None


def waiting_on(edge: EdgeBase, task: EdgeTask, resource: str) -> bool:
    """Scheduled, nothing dispatched yet, and a scheme of it explores for `resource`."""
    if task.scheme_index < 0 or committed(edge, task):
        return False
    return any(
        s.kind == "exploration" and s.resource == resource
        for scheme in task.schemes
        for s in scheme.steps
    )


def step_of(edge: EdgeBase, subtask_id: str) -> Any:
    """The scheme step a dispatcher subtask came from (None: not one of ours)."""
    spec = edge.dispatcher.subtasks[subtask_id]
    task = edge.tasks.get(spec.task or "")
    if task is None:
        return None
    for scheme in task.schemes:
        for step in scheme.steps:
            if subtask_id.endswith("." + step.id) and spec.skill == step.skill:
                return step
    return None


def resource_of(edge: EdgeBase, subtask_id: str) -> str | None:
    """The resource a subtask uses or searches for."""
    step = step_of(edge, subtask_id)
    return step.resource if step is not None else None


def layer_of(edge: EdgeBase, subtask_id: str) -> int:
    """The layer of a subtask's step in its scheme's DAG."""
    step = step_of(edge, subtask_id)
    return int(step.layer) if step is not None else 0
