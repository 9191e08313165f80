"""Validated schemes -> assignment subtasks and Subtask messages (pure).

- `generation_context(resources, task_xy, domain, control_radius_m, unavailable, reach_m)`:
  the `PerceptionContext` for subtask generation: portable resources the group knows
  within `reach_m` of the task, fixed ones (valves, switches) only within
  `control_radius_m` (farther ones act on nothing there); every other resource gets the
  `search_pattern` around the task as candidate locations, so the validator inserts an
  exploration step for it.
- `rank_schemes(schemes)`: the order offered to the operator: schemes without exploration
  first, then by critical path (the "top scheme" is the first).
- `scheme_subtasks(scheme, task_id, task_xy)`: the scheme's steps as `planners/assignment`
  subtask JSON objects with ids `<task>.<scheme>.<step>` (valid key chunks); action steps
  happen at the task, exploration steps start at the task (the robot searches the
  `search_pattern` around it).
- `acting_steps(subtasks, preparatory_skills)`: what a task may not run before its LTL
  predecessors are done (all but the observing prefix).
- `without_done_steps(subtasks, done)`: a regenerated scheme without the steps already done.
- `subtask_message(spec)`: the `Subtask` message of one such object (sent in `Dispatch`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from ltlswarm.planners.assignment.reuse import done_prefix, is_exploration
from ltlswarm.protocols.messages import Position, Subtask

Point = tuple[float, float]
SEARCH_RADIUS_M = 70.0
_UNSAFE = re.compile(r"[^A-Za-z0-9_.:\-]")


def search_pattern(center: Sequence[float], radius: float = SEARCH_RADIUS_M) -> tuple[Point, ...]:
    """Where an exploration around `center` looks: the centre, then four points on a ring."""
    x, y = float(center[0]), float(center[1])
    ring = tuple(
        (round(x + radius * math.cos(a), 2), round(y + radius * math.sin(a), 2))
        for a in (0.0, math.pi / 2, math.pi, 3 * math.pi / 2)
    )
    return ((x, y), *ring)


def generation_context(
    resources: Mapping[str, Mapping[str, Point]],
    task_xy: Point,
    domain: Any,
    control_radius_m: float,
    unavailable: Iterable[str] = (),
    reach_m: float = math.inf,
):
    """The perception context for generating the schemes of a task at `task_xy`; portable
    resources farther than `reach_m` are not at hand (the group searches nearby first)."""
    from ltlswarm.planners.subtasks import PerceptionContext, ResourceSighting

    sightings = []
    for resource_type, instances in sorted(resources.items()):
        spec = domain.resources.get(resource_type)
        if spec is None or not instances:
            continue
        best = min(instances.values(), key=lambda p: math.dist(p, task_xy))
        limit = reach_m if spec.portable else control_radius_m
        if math.dist(best, task_xy) > limit:
            continue
        sightings.append(ResourceSighting(resource_type, (float(best[0]), float(best[1]))))
    pattern = search_pattern(task_xy)
    return PerceptionContext(
        resources=tuple(sightings),
        candidate_locations={"*": pattern},
        unavailable=frozenset(unavailable),
    )


def rank_schemes(schemes: Sequence[Any], group: Any = None) -> list[Any]:
    """Schemes without exploration first, then the lightest load on scarce robots (robots
    per step over the group's capable robots, when `group` is given), then shorter critical
    path, then the given order."""

    def scarcity(scheme: Any) -> float:
        if group is None:
            return 0.0
        return sum(step.robots / max(1, group.capable(step.skill)) for step in scheme.steps)

    indexed = list(enumerate(schemes))
    indexed.sort(
        key=lambda item: (
            sum(step.kind == "exploration" for step in item[1].steps),
            round(scarcity(item[1]), 6),
            item[1].critical_path_s(),
            item[0],
        )
    )
    return [scheme for _, scheme in indexed]


def offered_skills(
    robot_type: str,
    own: Sequence[str],
    reserved: Mapping[str, Sequence[str]],
    covered: Iterable[str] | None = None,
) -> list[str]:
    """The skills a robot is offered for in the dispatcher: a type with `reserved` skills
    (the domain's `reserved_skills`: say the skills only that type has, and the step just
    before them) is offered only those, so the group's few robots of that type do not
    inspect or monitor while their own work waits — unless nobody else can: with
    `covered` (the skills the group's alive robots of unreserved types have), it is also
    offered every skill of its own that no such robot has (the group lost the others).
    `covered=None` means every other skill is covered. Other types are offered all their
    skills."""
    keep = reserved.get(robot_type)
    if not keep:
        return sorted(own)
    others = None if covered is None else set(covered)
    return sorted(s for s in own if s in keep or (others is not None and s not in others))


def safe_chunk(text: str) -> str:
    """`text` with every character that cannot be in an Id replaced by `_`."""
    return _UNSAFE.sub("_", text)[:60] or "x"


def scheme_subtasks(scheme: Any, task_id: str, task_xy: Point) -> list[dict[str, Any]]:
    """Assignment subtask JSON objects of one scheme (see module docstring)."""
    prefix = f"{safe_chunk(task_id)}.{safe_chunk(scheme.scheme_id)}."
    location = [float(task_xy[0]), float(task_xy[1])]
    out = []
    for step in scheme.steps:
        out.append(
            {
                "id": prefix + safe_chunk(step.id),
                "skill": step.skill,
                "robots": int(step.robots),
                "duration": float(step.duration),
                "success": float(step.success),
                "location": list(location),
                "after": [prefix + safe_chunk(d) for d in step.depends_on],
                "task": task_id,
                "scheme": scheme.scheme_id,
                "resource": step.resource,
                "kind": step.kind,
                "layer": int(step.layer),
            }
        )
    return out


def acting_steps(
    subtasks: Sequence[Mapping[str, Any]], preparatory_skills: Iterable[str]
) -> tuple[str, ...]:
    """Ids of the subtasks that act on the world, and of every subtask after one: all but
    the preparatory prefix (subtasks of `preparatory_skills`, e.g. inspection and
    exploration, whose predecessors are all preparatory too). While a task's LTL
    predecessors are open, only that prefix may run: it changes nothing the mission's
    propositions read."""
    observing = set(preparatory_skills)
    by_id = {spec["id"]: spec for spec in subtasks}
    prefix: set[str] = set()
    changed = True
    while changed:
        changed = False
        for sid, spec in by_id.items():
            if sid in prefix or spec["skill"] not in observing:
                continue
            if all(a in prefix for a in spec.get("after", ()) if a in by_id):
                prefix.add(sid)
                changed = True
    return tuple(sid for sid in by_id if sid not in prefix)


def without_done_steps(
    subtasks: Sequence[Mapping[str, Any]], done: Iterable[tuple[str, str | None]]
) -> tuple[list[dict[str, Any]], list[str]]:
    """A regenerated scheme keeps the work its task already did: per scheme, each step
    whose (skill, resource) matches a step done under an earlier scheme, and whose
    predecessors are all such steps too (a done prefix of the DAG), is left out, and the
    remaining steps lose those predecessors. Exploration steps always run again (a search
    is about the resource, not the site). A scheme is never emptied: its last step stays.
    Returns (kept subtasks, ids left out)."""
    done_steps: dict[tuple[str, str | None], list[str]] = {}
    for step in done:
        done_steps.setdefault(step, []).append(str(step))
    by_scheme: dict[Any, list[Mapping[str, Any]]] = {}
    for spec in subtasks:
        by_scheme.setdefault(spec.get("scheme"), []).append(spec)
    kept: list[dict[str, Any]] = []
    dropped: list[str] = []
    for specs in by_scheme.values():
        ordered = sorted(specs, key=lambda s: int(s.get("layer", 0)))
        steps = [(str(spec["id"]),
                  None if is_exploration(spec) else (str(spec["skill"]), spec.get("resource")),
                  tuple(spec.get("after", ()))) for spec in ordered]
        gone = set(done_prefix(steps, done_steps, limit=len(specs) - 1))
        dropped += sorted(gone)
        for spec in specs:
            if spec["id"] not in gone:
                after = [a for a in spec.get("after", ()) if a not in gone]
                kept.append({**spec, "after": after})
    return kept, dropped


def subtask_message(spec: Mapping[str, Any]) -> Subtask:
    """The `Subtask` message for one assignment subtask object."""
    x, y = spec["location"]
    return Subtask(
        subtask_id=spec["id"],
        task_id=spec["task"],
        skill=spec["skill"],
        resource=spec.get("resource"),
        robot_count=int(spec["robots"]),
        duration=float(spec["duration"]),
        success_probability=float(spec["success"]),
        depends_on=tuple(spec.get("after", ())),
        layer=int(spec.get("layer", 0)),
        location=Position(x=float(x), y=float(y)),
        kind="exploration" if spec.get("kind") == "exploration" else "action",
    )
