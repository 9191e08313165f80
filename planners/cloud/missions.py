"""Batch missions of the cloud: propositions, formulas and precedence (pure, no I/O).

Mission semantics of the running system (docs/system.md, "Cloud, operator and recorder"):

- every task INSTANCE has its own proposition `<type abbreviation>_<n>` (`af_3`, `tp_12`);
  abbreviations come from the domain (tp, poi, af, htlf, hvf, h2s, tank), exploration tasks
  are `exp_<n>`; `PropositionNamer` hands out the numbers (unique over the run);
- a batch of newly confirmed tasks becomes one mission whose formula is the conjunction of
  `F p` for every task p and the S1 priority rules over the batch: `!h U r` for each rescue
  r (casualty_rescue) and each hazard h (fire_suppression, leak_containment,
  equipment_protection), and `!l U a` for each alkane gas flame a and high-temperature
  liquid flame l (`batch_formula`);
- the same rules over task TYPES form the mission template (`template_formula`); its
  R-poset (planners.ltl.rposet, computed once per new task type) gives the type-level
  precedence, instantiated per batch into each task's `after` list (`instance_after`):
  the task ids that must be COMPLETED before the task may start.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from ltlswarm.planners.ltl import MissionAutomata, rposet

RESCUE_CATEGORIES = frozenset({"casualty_rescue"})
HAZARD_CATEGORIES = frozenset({"fire_suppression", "leak_containment", "equipment_protection"})
FLAME_BEFORE = (("af", "htlf"),)  # (a, l): liquid flame l waits for gas flame a (S1)
EXPLORATION_ABBREVIATION = "exp"
_NUMBERED = re.compile(r"^([a-z][a-z0-9]*)_([1-9][0-9]*)$")


class MissionBuildError(ValueError):
    """A batch or type set that cannot form a mission; the message names the task."""


@dataclass(frozen=True)
class TaskFacts:
    """What the mission builder needs to know about one task instance."""

    task_id: str
    proposition: str  # `<abbreviation>_<n>`
    abbreviation: str  # the type's proposition abbreviation (af, tp, ...)
    category: str  # the paper's task category


def abbreviation_of(task_type: str, category: str, domain: object | None) -> str:
    """The type's proposition abbreviation: the domain's, else derived from the type name."""
    if category == "exploration":
        return EXPLORATION_ABBREVIATION
    if domain is not None:
        try:
            feature = domain.task(task_type)  # type: ignore[attr-defined]
        except (KeyError, AttributeError):
            feature = None
        if feature is not None and feature.proposition:
            return str(feature.proposition)
    letters = re.sub(r"[^a-z0-9]", "", task_type.lower())
    if not letters or not letters[0].isalpha():
        letters = "t" + letters
    return letters[:12]


class PropositionNamer:
    """Hands out `<abbreviation>_<n>` propositions, unique over the run."""

    def __init__(self, used: Iterable[str] = ()) -> None:
        self.used: set[str] = set(used)
        self._next: dict[str, int] = {}
        for proposition in self.used:
            match = _NUMBERED.match(proposition)
            if match:
                abbreviation, number = match.group(1), int(match.group(2))
                self._next[abbreviation] = max(self._next.get(abbreviation, 1), number + 1)

    def name(self, abbreviation: str, proposed: str = "") -> str:
        """`proposed` if it is `<abbreviation>_<n>` and unused, else the next free number."""
        match = _NUMBERED.match(proposed or "")
        if match and match.group(1) == abbreviation and proposed not in self.used:
            chosen = proposed
        else:
            number = self._next.get(abbreviation, 1)
            while f"{abbreviation}_{number}" in self.used:
                number += 1
            chosen = f"{abbreviation}_{number}"
        self.used.add(chosen)
        match = _NUMBERED.match(chosen)
        assert match is not None
        self._next[abbreviation] = max(self._next.get(abbreviation, 1), int(match.group(2)) + 1)
        return chosen


def _is_rescue(category: str) -> bool:
    return category in RESCUE_CATEGORIES


def _is_hazard(category: str) -> bool:
    return category in HAZARD_CATEGORIES


def priority_pairs(items: Sequence[tuple[str, str, str]]) -> list[tuple[str, str]]:
    """(before, after) pairs of the S1 rules over `(name, abbreviation, category)` items."""
    pairs: list[tuple[str, str]] = []
    for rescue, _, rescue_category in items:
        if not _is_rescue(rescue_category):
            continue
        pairs += [(rescue, hazard) for hazard, _, cat in items if _is_hazard(cat)]
    for first, second in FLAME_BEFORE:
        pairs += [
            (a, b)
            for a, a_abbr, _ in items
            if a_abbr == first
            for b, b_abbr, _ in items
            if b_abbr == second
        ]
    return pairs


def _formula(eventually: Sequence[str], pairs: Sequence[tuple[str, str]]) -> str:
    parts = [f"F {p}" for p in eventually]
    parts += [f"(!{after} U {before})" for before, after in pairs]
    return " & ".join(parts) if parts else "true"


def batch_formula(tasks: Sequence[TaskFacts]) -> str:
    """The mission formula of one batch (see the module docstring)."""
    seen: set[str] = set()
    for task in tasks:
        if task.proposition in seen:
            raise MissionBuildError(f"task {task.task_id}: proposition {task.proposition} twice")
        seen.add(task.proposition)
    items = [(t.proposition, t.abbreviation, t.category) for t in tasks]
    return _formula([t.proposition for t in tasks], priority_pairs(items))


def template_formula(types: Mapping[str, str]) -> str:
    """The type-level template: `F a` per abbreviation and the S1 rules over the types.

    `types` maps abbreviation -> category.
    """
    items = [(abbr, abbr, category) for abbr, category in sorted(types.items())]
    return _formula([abbr for abbr, _, _ in items], priority_pairs(items))


def type_precedence(types: Mapping[str, str]) -> frozenset[tuple[str, str]]:
    """Type-level precedence pairs (a before b), read off the template's R-poset."""
    mission = MissionAutomata.from_formula(template_formula(types))
    return rposet(mission, tasks=list(types)).precedence


def instance_after(
    tasks: Sequence[TaskFacts], precedence: Iterable[tuple[str, str]]
) -> dict[str, tuple[str, ...]]:
    """Per task id, the task ids of the same batch that must complete before it starts."""
    pairs = set(precedence)
    return {
        task.task_id: tuple(
            other.task_id
            for other in tasks
            if other.task_id != task.task_id and (other.abbreviation, task.abbreviation) in pairs
        )
        for task in tasks
    }
