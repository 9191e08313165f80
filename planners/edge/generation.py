"""Subtask generation at the edge: schemes for a task, the operator's confirmation, the
dispatcher's alternatives, and what happens when the group cannot do a task.

`generate(edge, task, trigger)` (a process): hands an overloaded task on; otherwise asks
the scheme generator (retrieval + reasoning + validation; a job, module
subtask_generation) with the group's perception context, ranks the schemes, asks the
operator (`scheme_confirmation`, default: the top scheme) and offers the usable schemes to
the dispatcher (`next_scheme`): a staged task (its LTL predecessors still open) has its
acting steps held. `infeasible`: ask the operator, then escalate, wait or fail.
"""

from __future__ import annotations

import math
from collections.abc import Generator
from dataclasses import replace
from typing import Any

from ltlswarm.planners.assignment import rolling
from ltlswarm.planners.edge.assignment import assign
from ltlswarm.planners.edge.base import EdgeBase
from ltlswarm.planners.edge.policy import blocked, committed, overload
from ltlswarm.planners.edge.schemes import (
    acting_steps,
    generation_context,
    rank_schemes,
    scheme_subtasks,
    without_done_steps,
)
from ltlswarm.planners.edge.tasks import EdgeTask
from ltlswarm.planners.effects import Compute
from ltlswarm.planners.subtasks.models import TaskRequest

Flow = Generator[Any, Any, None]


def generate(edge: EdgeBase, task: EdgeTask, trigger: str) -> Flow:
    """Generate and confirm schemes for `task`, then hand them to the dispatcher."""
    if trigger == "group_plan" and (handoff := overload(edge, task))[0]:
        yield from infeasible(edge, task, handoff[0], (), prefer=handoff[1])
        if not task.open:
            return
    task.generation_round += 1
    current = task.generation_round
    edge.status(task, "generating", trigger)
    context = generation_context(
        edge.analyzer.resources, task.position, edge.domain, edge.settings.control_radius_m,
        blocked(edge, task),
        edge.settings.resource_reach_m if not task.unavailable else math.inf)
    request = TaskRequest(task.task_id, task.task_type.replace("_", " "),
                          task_type=task.task_type, location=task.position)
    result = yield Compute("subtask_generation", trigger, edge.settings.generator.generate_async,
                           (request, edge.group_profile(), context), awaitable=True)
    if current != task.generation_round or not task.open:
        return  # a newer generation superseded this one
    if task.scheme_index >= 0 and committed(edge, task):
        return  # already executing a scheme
    if not result.schemes:
        yield from infeasible(edge, task, "no feasible scheme: " + _event_text(result))
        return
    ranked = rank_schemes(result.schemes, edge.group_profile())
    options = [s.scheme_id for s in ranked]
    answer = yield from edge.ask(
        "scheme_confirmation", task.task_id,
        f"task {task.task_id} ({task.task_type}): schemes {options}; top {options[0]}",
        {"task_id": task.task_id, "schemes": options})
    if answer.choice == "reject":
        edge.status(task, "failed", "the operator rejected the schemes")
        task.state = "failed"
        return
    if answer.choice == "choose" and answer.value in options:
        ranked = [ranked[options.index(answer.value)]]  # the operator's pick only
    if current != task.generation_round or not task.open:
        return
    task.schemes, task.scheme_index = ranked, -1
    yield from next_scheme(edge, task, trigger)


def next_scheme(edge: EdgeBase, task: EdgeTask, trigger: str) -> Flow:
    """Offer the task's usable schemes to the dispatcher as alternatives (it picks one,
    and falls back to another when one is abandoned); regenerate or give up if none."""
    lacking = blocked(edge, task)
    usable = [
        scheme for scheme in task.schemes
        if not any(step.resource in lacking
                   or (step.kind == "exploration" and step.resource in task.unavailable)
                   for step in scheme.steps)
    ]
    if usable and not any(step.kind == "exploration" for step in usable[0].steps):
        usable = usable[:1]  # the top scheme needs no search: keep scarce robots free
    if not usable:
        if task.unavailable and task.generation_round < 3:
            yield from generate(edge, task, trigger)
            return
        edge.status(task, "failed", f"no scheme left ({sorted(task.unavailable)} missing)")
        task.state = "failed"
        return
    subtasks: list[dict[str, Any]] = []
    for scheme in usable:
        scheme_id = f"{scheme.scheme_id}r{task.generation_round}"
        if scheme_id in task.scheme_ids:
            scheme_id = f"{scheme_id}x{len(task.scheme_ids)}"
        task.scheme_ids.append(scheme_id)
        subtasks += scheme_subtasks(replace(scheme, scheme_id=scheme_id), task.task_id,
                                    task.position)
    done = [(skill, resource) for sid, (skill, resource, kind) in task.steps.items()
            if kind != "exploration" and edge.dispatcher.state.get(sid) == "done"
            and sid not in edge.dispatcher.credited]  # done once, not twice
    subtasks, kept_done = without_done_steps(subtasks, done)
    if kept_done:
        edge.log("info", "edge.scheme_keeps_done_steps", task=task.task_id, left_out=kept_done)
    for spec in subtasks:
        spec["priority"] = task.priority
        task.steps[spec["id"]] = (spec["skill"], spec.get("resource"), spec.get("kind", ""))
    task.scheme_index = 0
    held = () if task.released else acting_steps(subtasks, edge.domain.preparatory_skills)
    detail = f"schemes {task.scheme_ids[-len(usable):]}"
    edge.status(task, "scheduled", detail + (f"; {len(held)} steps wait" if held else ""))
    yield from assign(edge, rolling.TaskAdded(max(0.0, edge.now), tuple(subtasks), held), trigger)


def infeasible(edge: EdgeBase, task: EdgeTask, why: str, missing: tuple[str, ...] = (),
               prefer: str = "") -> Flow:
    """The group cannot do `task`: ask the operator, then escalate (to `prefer`, if the
    cloud agrees), wait or drop."""
    if not missing:
        profile = edge.group_profile()
        need = edge.domain.feature_types[task.task_type].required_skills
        missing = tuple(sorted({s for s, n in need if profile.capable(s) < n}))
    answer = yield from edge.ask(
        "infeasible_assignment", task.task_id,
        f"group {edge.group} cannot do {task.task_id}: {why}; missing {list(missing)}",
        {"task_id": task.task_id, "missing_skills": list(missing)})
    if not task.open or answer.choice == "wait":
        return
    state = "escalated" if answer.choice == "escalate" else "failed"
    task.state = state
    edge.status(task, state, why, missing_skills=missing, prefer_group=prefer)


def _event_text(result: Any) -> str:
    return "; ".join(f"{e.kind}: {e.detail}" for e in result.events
                     if e.kind != "retrieval")[:300]
