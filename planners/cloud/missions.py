"""Batch missions of the cloud: propositions, formulas and precedence (pure, no I/O).

Mission semantics of the running system (docs/system.md, "Cloud, operator and recorder"):

- every task INSTANCE has its own proposition `<type abbreviation>_<n>` (`af_3`, `tp_12`);
  abbreviations are the domain's task types' `proposition`s, exploration tasks
  are `exp_<n>`; `PropositionNamer` hands out the numbers (unique over the run);
- the RULES are the domain's declared missions over task types (planners.ltl.parametric,
  planners.cloud.declared): what a task waits for comes from them, across batches and
  groups, into its `after` list (the task ids that must have STARTED, or ended, before
  it may start — the rules' own reading);
- a batch of newly allocated tasks becomes one planning mission for the tree search:
  `F p` for every task p (`batch_formula`);
- `type_order` reads the type-level precedence (Fig. S2) off the declared missions.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

EXPLORATION_ABBREVIATION = "exp"
_NUMBERED = re.compile(r"^([a-z][a-z0-9]*)_([1-9][0-9]*)$")


class MissionBuildError(ValueError):
    """A batch or type set that cannot form a mission; the message names the task."""


@dataclass(frozen=True)
class TaskFacts:
    """What the mission builder needs to know about one task instance."""

    task_id: str
    proposition: str  # `<abbreviation>_<n>`
    abbreviation: str  # the type's proposition abbreviation (the domain's)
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


def batch_formula(tasks: Sequence[TaskFacts]) -> str:
    """The batch (planning) mission: `F p` for every task of the batch — the allocation's
    objective and progress. The order between tasks is the declared missions' business
    (`after` lists from `planners.cloud.declared.waits_of`), not this formula's."""
    seen: set[str] = set()
    for task in tasks:
        if task.proposition in seen:
            raise MissionBuildError(f"task {task.task_id}: proposition {task.proposition} twice")
        seen.add(task.proposition)
    return " & ".join(f"F {t.proposition}" for t in tasks) if tasks else "true"
