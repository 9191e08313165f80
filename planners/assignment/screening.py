"""Structural screening before any solver runs: what can never be dispatched, and why.

A subtask is set aside (with a reason a person can act on) when its `after` names an unknown
subtask, it lies on a cycle of `after`, the group lacks enough robots with its skill, or its
failure probability alone exceeds the whole uncertainty budget. Whatever depends on a set-
aside subtask follows it, and so does every other subtask of the same scheme (a scheme is
dispatched in full or not at all). Everything else stays a candidate: the solvers see only
candidates, so bad input never blocks what can still be dispatched.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass

from ltlswarm.planners.assignment.instance import Instance, Subtask, budget_units, risk_units
from ltlswarm.planners.ltl.buchi import strongly_connected  # the one iterative Tarjan of planners/


@dataclass(frozen=True)
class Unit:
    """A dispatch decision of the lexicographic first level: one task or one lone subtask.

    `options` lists the alternative subtask sets: a task with schemes has one option per
    scheme (at most one is dispatched), a mandatory subtask has the single option of itself.
    """

    name: str
    weight: float
    options: tuple[tuple[str, tuple[str, ...]], ...]  # (scheme or "", subtask ids)


@dataclass(frozen=True)
class Screened:
    """The candidates left after screening and the reasons for the rest."""

    candidates: tuple[Subtask, ...]  # in a topological order of `after`
    capable: dict[str, tuple[str, ...]]  # subtask id -> robot ids with its skill
    units: tuple[Unit, ...]
    unassigned: dict[str, str]  # subtask id -> reason


def find_cycles(subtasks: tuple[Subtask, ...]) -> list[list[str]]:
    """Strongly connected components of `after` that contain a cycle (members sorted)."""
    known = {s.id for s in subtasks}
    successors: dict[str, list[str]] = {s.id: [] for s in subtasks}
    for s in subtasks:
        for before in s.after:
            if before in known:
                successors[before].append(s.id)
    return [sorted(component) for component in strongly_connected(successors)
            if len(component) > 1 or any(m in successors[m] for m in component)]


def topological(subtasks: tuple[Subtask, ...]) -> tuple[Subtask, ...]:
    """Subtasks ordered so that every `after` predecessor in the set comes first (Kahn)."""
    by_id = {s.id: s for s in subtasks}
    pending = {s.id: sum(1 for a in s.after if a in by_id) for s in subtasks}
    successors: dict[str, list[str]] = defaultdict(list)
    for s in subtasks:
        for before in s.after:
            if before in by_id:
                successors[before].append(s.id)
    ready = [s.id for s in subtasks if pending[s.id] == 0]
    order: list[Subtask] = []
    while ready:
        current = ready.pop(0)
        order.append(by_id[current])
        for nxt in successors[current]:
            pending[nxt] -= 1
            if pending[nxt] == 0:
                ready.append(nxt)
    if len(order) != len(subtasks):
        raise ValueError("topological: the subtasks contain a cycle")
    return tuple(order)


def _first_reasons(instance: Instance) -> dict[str, str]:
    known = {s.id for s in instance.subtasks}
    budget = budget_units(instance.uncertainty_budget)
    reasons: dict[str, str] = {}
    for component in find_cycles(instance.subtasks):
        loop = " -> ".join([*component, component[0]])
        for member in component:
            reasons[member] = f"cycle in 'after': {loop}"
    for s in instance.subtasks:
        if s.id in reasons:
            continue
        unknown = [a for a in s.after if a not in known]
        capable = [r.id for r in instance.robots if s.skill in r.skills]
        if unknown:
            reasons[s.id] = f"'after' names unknown subtask(s) {', '.join(unknown)}"
        elif len(capable) < s.robots:
            have = f"{len(capable)} ({', '.join(capable)})" if capable else "none"
            reasons[s.id] = (
                f"needs {s.robots} robot(s) with skill '{s.skill}'; the group has {have}"
            )
        elif risk_units(s.success) > budget:
            reasons[s.id] = (
                f"failure probability {1 - s.success:.4g} alone exceeds the uncertainty "
                f"budget {instance.uncertainty_budget:.4g}"
            )
    return reasons


def screen(instance: Instance) -> Screened:
    """Split the instance into solver candidates and reasoned exclusions."""
    reasons = _first_reasons(instance)
    schemes: dict[tuple[str, str], list[str]] = defaultdict(list)
    for s in instance.subtasks:
        if s.task is not None and s.scheme is not None:
            schemes[(s.task, s.scheme)].append(s.id)
    scheme_of: dict[str, tuple[str, str]] = {
        s.id: (s.task, s.scheme) for s in instance.subtasks
        if s.task is not None and s.scheme is not None
    }
    changed = True
    while changed:  # propagate to dependants and scheme mates until nothing changes
        changed = False
        for s in instance.subtasks:
            if s.id in reasons:
                continue
            blocked = next((a for a in s.after if a in reasons), None)
            if blocked is not None:
                reasons[s.id] = f"depends on {blocked}, which cannot be dispatched"
                changed = True
                continue
            key = scheme_of.get(s.id)
            if key is not None:
                mate = next((m for m in schemes[key] if m in reasons), None)
                if mate is not None:
                    reasons[s.id] = (
                        f"scheme '{key[1]}' of task '{key[0]}' cannot be dispatched in full: "
                        f"{mate} is excluded"
                    )
                    changed = True
    candidates = topological(tuple(s for s in instance.subtasks if s.id not in reasons))
    capable = {
        s.id: tuple(r.id for r in instance.robots if s.skill in r.skills) for s in candidates
    }
    return Screened(candidates, capable, _units(candidates, instance.subtasks), reasons)


def _units(candidates: tuple[Subtask, ...], everything: tuple[Subtask, ...]) -> tuple[Unit, ...]:
    """One unit per lone candidate and per task; a task weighs the largest priority among
    all its subtasks (excluded ones too, so a weight does not depend on screening)."""
    weights: dict[str, float] = {}
    for s in everything:
        if s.task is not None and s.scheme is not None:
            weights[s.task] = max(weights.get(s.task, 0.0), s.priority)
    units: list[Unit] = []
    tasks: dict[str, dict[str, list[Subtask]]] = defaultdict(lambda: defaultdict(list))
    for s in candidates:
        if s.task is not None and s.scheme is not None:
            tasks[s.task][s.scheme].append(s)
        else:
            units.append(Unit(s.id, s.priority, (("", (s.id,)),)))
    for task, by_scheme in tasks.items():
        weight = weights[task]
        options = tuple(
            (scheme, tuple(s.id for s in members)) for scheme, members in by_scheme.items()
        )
        units.append(Unit(f"task:{task}", weight, options))
    return tuple(units)
