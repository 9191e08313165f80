"""Validation of candidate schemes: the only way a `Scheme` comes into being.

An answer (from an LLM or the offline reasoner) is JSON: `{"schemes": [{"steps": [...]}]}`
with steps `{"id", "required_skill", "resource", "dependency", "robots"?, "duration"?,
"success"?}` (the paper's Fig. S6 keys; `skill` and `depends_on` are accepted too; steps
may also be a mapping id -> step, as in the authors' data). Checks, each failure a reason
in words:

- schema: types, 1..3 schemes, 1..MAX_STEPS steps, unique step ids;
- every skill exists in the domain (aliases resolve) and some robot of the group has it;
- every resource exists in the domain, the step's skill uses it, and it is not one the
  group searched for in vain (`PerceptionContext.unavailable`);
- robot counts are integers, at least the domain's count for the task type and skill (the
  world needs that many), within the number of capable robots of the group;
- durations > 0, success estimates in (0, 1];
- dependencies point at existing steps and are acyclic.

Repairs (recorded in `Scheme.notes`, never silent): a resource the group has not seen
gets an exploration step before the step that needs it, labelled with candidate
locations (G ∪ {(σ_r^exp, ℓ_r)}); a missing or smaller robot count takes the domain's
(table S3's) count. A group that cannot field it has no valid scheme: the task goes back
to the cloud (edge `infeasible`), never with a count the world would not accept.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ltlswarm.planners.subtasks.domain_model import Domain
from ltlswarm.planners.subtasks.models import (
    GroupProfile,
    PerceptionContext,
    Scheme,
    Step,
    TaskRequest,
)

MAX_SCHEMES = 3
MAX_STEPS = 16


@dataclass
class AnswerCheck:
    """Outcome of validating one answer: the valid schemes and the reasons for the rest."""

    schemes: list[Scheme] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True if the whole answer was valid (at least one scheme, no errors)."""
        return bool(self.schemes) and not self.errors


@dataclass(frozen=True)
class Origin:
    """Who produced an answer (copied onto every scheme)."""

    reasoner: str
    used_llm: bool
    plan_id: str | None = None
    notes: tuple[str, ...] = ()  # prepended to every scheme's notes


def validate_answer(answer: Any, task: TaskRequest, group: GroupProfile,
                    context: PerceptionContext, domain: Domain, origin: Origin) -> AnswerCheck:
    """Validate an answer; return its valid schemes and a reason for every problem."""
    check = AnswerCheck()
    if not isinstance(answer, dict) or not isinstance(answer.get("schemes"), list):
        check.errors.append('answer must be a JSON object with a list "schemes"')
        return check
    raw_schemes = answer["schemes"]
    if not raw_schemes:
        check.errors.append("answer has no schemes (give 1 to 3)")
        return check
    if len(raw_schemes) > MAX_SCHEMES:
        check.errors.append(f"answer has {len(raw_schemes)} schemes; at most {MAX_SCHEMES}")
        raw_schemes = raw_schemes[:MAX_SCHEMES]
    seen: set[tuple] = set()
    for index, raw in enumerate(raw_schemes):
        label = f"scheme {index + 1}"
        errors: list[str] = []
        scheme = _scheme(raw, f"scheme_{index + 1}", task, group, context, domain, origin, errors)
        if errors:
            check.errors += [f"{label}: {e}" for e in errors]
        elif scheme is not None:
            signature = tuple((s.skill, s.resource, s.depends_on) for s in scheme.steps)
            if signature not in seen:
                seen.add(signature)
                check.schemes.append(scheme)
    return check


def _steps_list(raw: Any, errors: list[str]) -> list[tuple[str, dict]] | None:
    steps = raw.get("steps") if isinstance(raw, dict) else None
    if isinstance(steps, dict):
        steps = [{"id": key, **value} if isinstance(value, dict) else value
                 for key, value in steps.items()]
    if not isinstance(steps, list) or not steps:
        errors.append('needs a non-empty list "steps"')
        return None
    if len(steps) > MAX_STEPS:
        errors.append(f"has {len(steps)} steps; at most {MAX_STEPS}")
        return None
    out = []
    for i, step in enumerate(steps):
        if not isinstance(step, dict):
            errors.append(f"step {i + 1} is not an object")
            continue
        step_id = step.get("id")
        if isinstance(step_id, int) and not isinstance(step_id, bool):
            step_id = str(step_id)
        if not isinstance(step_id, str) or not step_id.strip():
            errors.append(f'step {i + 1} needs a string "id"')
            continue
        out.append((step_id.strip(), step))
    ids = [i for i, _ in out]
    duplicates = sorted({i for i in ids if ids.count(i) > 1})
    if duplicates:
        errors.append(f"duplicate step ids {duplicates}")
    return out


def _scheme(raw: Any, scheme_id: str, task: TaskRequest, group: GroupProfile,
            context: PerceptionContext, domain: Domain, origin: Origin,
            errors: list[str]) -> Scheme | None:
    entries = _steps_list(raw, errors)
    if entries is None or errors:
        return None
    ids = {step_id for step_id, _ in entries}
    notes: list[str] = []
    steps = [_step(step_id, spec, ids, task, group, context, domain, errors, notes)
             for step_id, spec in entries]
    if errors:
        return None
    cycle = _find_cycle({s.id: s.depends_on for s in steps})
    if cycle:
        errors.append("dependency cycle " + " -> ".join(cycle))
        return None
    steps = _insert_exploration(steps, group, context, domain, errors, notes)
    if errors:
        return None
    return Scheme(scheme_id, task.task_id, task.task_type, tuple(_layered(steps)),
                  origin.reasoner, origin.used_llm, origin.plan_id, origin.notes + tuple(notes))


def _step(step_id: str, spec: dict, ids: set[str], task: TaskRequest, group: GroupProfile,
          context: PerceptionContext, domain: Domain, errors: list[str],
          notes: list[str]) -> Step:
    where = f"step {step_id}"
    bad = len(errors)
    raw_skill = spec.get("required_skill", spec.get("skill"))
    skill = domain.canonical_skill(raw_skill) if isinstance(raw_skill, str) else None
    if skill is None:
        errors.append(f"{where}: unknown skill {raw_skill!r} (known: {', '.join(domain.skills)})")
    elif skill != raw_skill:
        notes.append(f"{where}: skill {raw_skill!r} read as {skill!r}")
    if skill is not None and group.capable(skill) == 0:
        errors.append(f"{where}: no robot of group {group.group_id!r} has skill {skill!r}")
    resource = _resource(spec.get("resource", spec.get("required_resources")), skill, domain,
                         where, errors, context.unavailable)
    robots = _robot_count(spec.get("robots"), skill, task, group, domain, where, errors, notes)
    default = domain.skills.get(skill) if skill else None
    duration = _bounded(spec.get("duration"), default.duration_s if default else 1.0,
                        where, "duration", errors, low=0.0, open_low=True, high=1e6)
    success = _bounded(spec.get("success"), default.success if default else 1.0,
                       where, "success", errors, low=0.0, open_low=True, high=1.0)
    depends = _dependencies(spec.get("dependency", spec.get("depends_on", [])), step_id, ids,
                            where, errors)
    kind = "exploration" if skill in domain.exploration_skills else "action"
    if len(errors) > bad:
        return Step(step_id, str(raw_skill), None, 1, 1.0, 1.0)
    return Step(step_id, skill or "", resource, robots, duration, success, depends, kind)


def _resource(raw: Any, skill: str | None, domain: Domain, where: str,
              errors: list[str], unavailable: frozenset[str] = frozenset()) -> str | None:
    if isinstance(raw, list):
        if len(raw) > 1:
            errors.append(f"{where}: at most one resource per step, got {raw!r}")
            return None
        raw = raw[0] if raw else None
    if raw is None or (isinstance(raw, str) and raw.strip().lower() in ("", "none", "null")):
        return None
    resource = domain.canonical_resource(raw) if isinstance(raw, str) else None
    if resource is None:
        errors.append(f"{where}: unknown resource {raw!r} (known: {', '.join(domain.resources)})")
        return None
    if resource in unavailable:
        errors.append(f"{where}: resource {resource!r} was searched for and not found; "
                      f"use another resource or way")
        return resource
    users = domain.resources[resource].used_by
    if skill is not None and skill not in users and skill not in domain.exploration_skills:
        errors.append(f"{where}: resource {resource!r} is not used by skill {skill!r} "
                      f"(used by {', '.join(sorted(users))})")
    return resource


def _robot_count(raw: Any, skill: str | None, task: TaskRequest, group: GroupProfile,
                 domain: Domain, where: str, errors: list[str], notes: list[str]) -> int:
    capable = group.capable(skill) if skill else 0
    wanted = 1
    canonical = domain.canonical_feature(task.task_type) if task.task_type else None
    if canonical is not None and skill:
        wanted = domain.feature_types[canonical].robot_count(skill)
    if raw is None:
        count = wanted
    elif isinstance(raw, bool) or not isinstance(raw, int) or raw < 1:
        errors.append(f"{where}: robots must be an integer >= 1, got {raw!r}")
        return 1
    else:
        count = raw
    if count < wanted:  # the world needs the domain's count: fewer never get the work done
        notes.append(f"{where}: the domain asks {wanted} robots with {skill!r}; "
                     f"raised from {count}")
        count = wanted
    if skill is not None and 0 < capable < count:
        errors.append(f"{where}: needs {count} robots with {skill!r}; group "
                      f"{group.group_id!r} has {capable}")
    if count > len(group.robots):
        errors.append(f"{where}: needs {count} robots; group has {len(group.robots)}")
    return count


def _bounded(raw: Any, default: float, where: str, key: str, errors: list[str], *,
             low: float, open_low: bool, high: float) -> float:
    if raw is None:
        return default
    ok = (not isinstance(raw, bool) and isinstance(raw, (int, float))
          and (raw > low if open_low else raw >= low) and raw <= high)
    if not ok:
        errors.append(f"{where}: {key} must be a number in ({low}, {high}], got {raw!r}")
        return default
    return float(raw)


def _dependencies(raw: Any, step_id: str, ids: set[str], where: str,
                  errors: list[str]) -> tuple[str, ...]:
    if not isinstance(raw, list):
        errors.append(f"{where}: dependency must be a list of step ids, got {raw!r}")
        return ()
    out: list[str] = []
    for item in raw:
        ref = str(item) if isinstance(item, int) and not isinstance(item, bool) else item
        if isinstance(ref, str) and ref not in ids and f"step_{ref}" in ids:
            ref = f"step_{ref}"
        if not isinstance(ref, str) or ref not in ids:
            errors.append(f"{where}: depends on {item!r}, which is not a step of the scheme")
        elif ref == step_id:
            errors.append(f"{where}: depends on itself")
        elif ref not in out:
            out.append(ref)
    return tuple(out)


def _find_cycle(graph: dict[str, tuple[str, ...]]) -> list[str] | None:
    """A dependency cycle as a list of ids (first repeated at the end), or None."""
    state: dict[str, int] = {}  # 1 = on the stack, 2 = done
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in graph.get(node, ()):
            if state.get(nxt) == 1:
                return [*stack[stack.index(nxt):], nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        stack.pop()
        state[node] = 2
        return None

    for node in graph:
        if node not in state and (found := visit(node)):
            return found
    return None


def _insert_exploration(steps: list[Step], group: GroupProfile, context: PerceptionContext,
                        domain: Domain, errors: list[str], notes: list[str]) -> list[Step]:
    available = context.available()
    explored = {s.resource for s in steps if s.kind == "exploration" and s.resource}
    missing = [r for r in dict.fromkeys(s.resource for s in steps if s.kind == "action")
               if r and r not in available and r not in explored]
    if not missing:
        return steps
    explorer = next((k for k in domain.exploration_skills if group.capable(k)), None)
    if explorer is None:
        errors.append(f"resources {missing} are not known to the group and no robot of group "
                      f"{group.group_id!r} can explore for them")
        return steps
    ids = {s.id for s in steps}
    added, explore_id = [], {}
    for resource in missing:
        new_id = f"explore_{resource}"
        while new_id in ids:
            new_id += "_"
        ids.add(new_id)
        explore_id[resource] = new_id
        candidates = context.candidates_for(resource)
        added.append(Step(new_id, explorer, resource, 1, domain.exploration_duration_s,
                          domain.exploration_success, (), "exploration", candidates))
        where = ", ".join(f"({x:g}, {y:g})" for x, y in candidates) or "no candidate location"
        notes.append(f"resource {resource!r} not known nearby: exploration step {new_id} "
                     f"({explorer}) inserted, candidates: {where}")
    updated = [Step(s.id, s.skill, s.resource, s.robots, s.duration, s.success,
                    s.depends_on + ((explore_id[s.resource],)
                                    if s.kind == "action" and s.resource in explore_id else ()),
                    s.kind, s.candidate_locations)
               for s in steps]
    return added + updated


def _layered(steps: list[Step]) -> list[Step]:
    by_id = {s.id: s for s in steps}
    layer: dict[str, int] = {}

    def depth(step_id: str) -> int:
        if step_id not in layer:
            layer[step_id] = 1 + max((depth(d) for d in by_id[step_id].depends_on), default=-1)
        return layer[step_id]

    out = [Step(s.id, s.skill, s.resource, s.robots, s.duration, s.success, s.depends_on,
                s.kind, s.candidate_locations, depth(s.id)) for s in steps]
    return sorted(out, key=lambda s: s.layer)
