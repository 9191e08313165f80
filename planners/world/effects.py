"""Effect rules: what applying a skill (with a resource) to a task feature does to it.

Rules are data (`configs/scenarios/effects_plant.toml`), evaluated here with no I/O:

- `common` rules apply to every task type (inspection -> "inspected", ...);
- each task type lists its own `rules` and `requires`, the effects that complete it;
- a rule matches a skill and a resource (`resource = ""`: any or none); rules naming the
  resource are tried before resource-free ones;
- a rule with `forbidden` refuses the action (unless every effect in `unless` already
  holds), e.g. a liquid on a live electrical fire;
- a rule with `needs` works only once those effects hold (rescue a trapped person only
  after the debris is cleared).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any


class EffectRulesError(ValueError):
    """Malformed effect rules; the message names the table and field."""


@dataclass(frozen=True)
class EffectRule:
    """One rule: skill (+ resource) -> effects, or a refusal."""

    skill: str
    resource: str = ""
    effects: tuple[str, ...] = ()
    needs: tuple[str, ...] = ()
    forbidden: str = ""
    unless: tuple[str, ...] = ()


@dataclass(frozen=True)
class TaskEffects:
    """Rules and completion condition of one task type."""

    requires: tuple[str, ...]
    rules: tuple[EffectRule, ...]


@dataclass(frozen=True)
class Verdict:
    """Result of evaluating one application against the rules."""

    ok: bool
    effects: tuple[str, ...] = ()
    cause: str = ""


@dataclass(frozen=True)
class EffectRules:
    """All task types' rules."""

    tasks: Mapping[str, TaskEffects]

    def evaluate(self, task_type: str, skill: str, resource: str, state: frozenset[str]) -> Verdict:
        """What `skill` with `resource` ("" for none) does to a task of `task_type` in `state`."""
        spec = self.tasks.get(task_type)
        if spec is None:
            return Verdict(False, cause=f"no effect rules for task type {task_type!r}")
        matching = [r for r in spec.rules if r.skill == skill and r.resource in (resource, "")]
        matching.sort(key=lambda r: r.resource == "")
        for rule in matching:
            if rule.forbidden and not set(rule.unless) <= state:
                return Verdict(False, cause=f"refused: {rule.forbidden}")
        effect_rules = [r for r in matching if not r.forbidden]
        if not effect_rules:
            with_what = f" with {resource}" if resource else ""
            return Verdict(False, cause=f"{skill}{with_what} has no effect on {task_type}")
        for rule in effect_rules:
            if set(rule.needs) <= state:
                return Verdict(True, effects=rule.effects)
        missing = sorted(set(effect_rules[0].needs) - state)
        return Verdict(False, cause=f"{skill} on {task_type} needs {', '.join(missing)} first")

    def is_complete(self, task_type: str, state: frozenset[str]) -> bool:
        """True once every required effect of the task type holds."""
        spec = self.tasks.get(task_type)
        return spec is not None and set(spec.requires) <= state

    def achievable(self, task_type: str, resources: frozenset[str]) -> bool:
        """Can the required effects be reached using only `resources` (types) and no-resource
        rules? A fixed-point search over effects; refusals are ignored (some order avoids them).
        """
        spec = self.tasks.get(task_type)
        if spec is None:
            return False
        reached: set[str] = set()
        changed = True
        while changed:
            changed = False
            for rule in spec.rules:
                usable = not rule.forbidden and (rule.resource == "" or rule.resource in resources)
                if usable and set(rule.needs) <= reached and not set(rule.effects) <= reached:
                    reached |= set(rule.effects)
                    changed = True
        return set(spec.requires) <= reached


def plan_steps(
    rules: EffectRules, task_type: str, resources: frozenset[str], max_steps: int = 8
) -> list[tuple[str, str]] | None:
    """A shortest sequence of (skill, resource) applications that completes `task_type`
    using only `resources` (types), found by breadth-first search through `evaluate`
    (so it obeys refusals and `needs` exactly as the world does); None if there is none."""
    spec = rules.tasks.get(task_type)
    if spec is None:
        return None
    actions = sorted(
        {(r.skill, r.resource) for r in spec.rules if r.resource == "" or r.resource in resources}
    )
    start: frozenset[str] = frozenset()
    frontier: list[tuple[frozenset[str], list[tuple[str, str]]]] = [(start, [])]
    seen = {start}
    for _ in range(max_steps + 1):
        next_frontier = []
        for state, steps in frontier:
            if rules.is_complete(task_type, state):
                return steps
            for skill, resource in actions:
                verdict = rules.evaluate(task_type, skill, resource, state)
                after = state | set(verdict.effects)
                if verdict.ok and after not in seen:
                    seen.add(after)
                    next_frontier.append((after, [*steps, (skill, resource)]))
        frontier = next_frontier
    return None


def parse_effect_rules(
    data: Mapping[str, Any],
    skills: Sequence[str],
    resources: Sequence[str],
    task_types: Sequence[str],
    where: str = "effects",
) -> EffectRules:
    """Build `EffectRules` from parsed TOML, checking every name against the domain."""
    if not isinstance(data, Mapping):
        raise EffectRulesError(f"{where}: must be a table")
    unknown = set(data) - {"common", "tasks"}
    if unknown:
        raise EffectRulesError(f"{where}: unknown tables {sorted(unknown)}")
    common = tuple(
        _rule(r, skills, resources, f"{where}: common[{i}]")
        for i, r in enumerate(_list(data.get("common", []), f"{where}: common"))
    )
    tasks_table = data.get("tasks", {})
    if not isinstance(tasks_table, Mapping):
        raise EffectRulesError(f"{where}: [tasks] must be a table")
    tasks: dict[str, TaskEffects] = {}
    for name, spec in tasks_table.items():
        ctx = f"{where}: tasks.{name}"
        if name not in task_types:
            raise EffectRulesError(f"{ctx}: not a task type of the domain {sorted(task_types)}")
        if not isinstance(spec, Mapping):
            raise EffectRulesError(f"{ctx}: must be a table")
        extra = set(spec) - {"requires", "rules"}
        if extra:
            raise EffectRulesError(f"{ctx}: unknown fields {sorted(extra)}")
        rules = tuple(
            _rule(r, skills, resources, f"{ctx}.rules[{i}]")
            for i, r in enumerate(_list(spec.get("rules", []), f"{ctx}.rules"))
        )
        requires = _names(spec.get("requires", []), f"{ctx}.requires")
        if not requires:
            raise EffectRulesError(f"{ctx}: requires must name at least one effect")
        produced = {e for r in rules for e in r.effects}
        if not set(requires) <= produced:
            raise EffectRulesError(f"{ctx}: no rule produces {sorted(set(requires) - produced)}")
        tasks[name] = TaskEffects(requires, rules + common)
    missing = sorted(set(task_types) - set(tasks))
    if missing:
        raise EffectRulesError(f"{where}: no effect rules for task types {missing}")
    return EffectRules(tasks)


def _list(value: Any, where: str) -> list:
    if not isinstance(value, list):
        raise EffectRulesError(f"{where}: must be an array of tables")
    return value


def _names(value: Any, where: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
        raise EffectRulesError(f"{where}: must be a list of non-empty strings")
    return tuple(value)


def _rule(spec: Any, skills: Sequence[str], resources: Sequence[str], where: str) -> EffectRule:
    if not isinstance(spec, Mapping):
        raise EffectRulesError(f"{where}: must be a table")
    extra = set(spec) - {"skill", "resource", "effects", "needs", "forbidden", "unless"}
    if extra:
        raise EffectRulesError(f"{where}: unknown fields {sorted(extra)}")
    skill = spec.get("skill")
    if not isinstance(skill, str) or skill not in skills:
        raise EffectRulesError(f"{where}: skill {skill!r} is not a skill of the domain")
    resource = spec.get("resource", "")
    if resource != "" and resource not in resources:
        raise EffectRulesError(f"{where}: resource {resource!r} is not a resource of the domain")
    forbidden = spec.get("forbidden", "")
    if not isinstance(forbidden, str):
        raise EffectRulesError(f"{where}: forbidden must be a reason string")
    effects = _names(spec.get("effects", []), f"{where}.effects")
    if bool(effects) == bool(forbidden):
        raise EffectRulesError(f"{where}: give either effects or forbidden (exactly one)")
    return EffectRule(
        skill,
        resource,
        effects,
        _names(spec.get("needs", []), f"{where}.needs"),
        forbidden,
        _names(spec.get("unless", []), f"{where}.unless"),
    )
