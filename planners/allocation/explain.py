"""Infeasibility explanations that name the task, mission or constraint at fault.

Checked before any search, in this order, each cheap:

1. a formula that does not compile (`bad_formula`, with the parser's message);
2. a task no group can do (`no_capable_group`: its skills, and what the closest group
   lacks);
3. missions that no sequence of the available letters can satisfy, whatever the counts
   (`missing_propositions` when a mission needs a proposition no task provides;
   `unsatisfiable_mission` for one mission, naming a minimal set of its conjuncts that
   conflict; `contradictory_missions` naming a minimal set of missions that conflict);
4. no order of exactly these task instances satisfies every mission (`no_order`, naming a
   minimal set of missions and the task counts) - decided by `CompletionOracle`.

Minimal sets come from deletion: drop one member at a time and keep it dropped while the
rest still conflicts. Every answer is a proof (exhaustive over the automaton states), not a
timeout; when a state limit cuts a check short, that check says nothing.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence

import structlog

from ltlswarm.planners.allocation.feasibility import CompletionOracle
from ltlswarm.planners.allocation.instance import Group, Task
from ltlswarm.planners.allocation.missions import (
    MissionAutomatonSet,
    MissionBank,
    MissionError,
    MissionFactory,
    ltl_mission,
)
from ltlswarm.planners.allocation.result import Explanation
from ltlswarm.planners.ltl.mission import decompose

log = structlog.get_logger(__name__)

REACH_LIMIT = 50_000


def capability_explanations(tasks: Sequence[Task], groups: Sequence[Group]) -> list[Explanation]:
    """One explanation per task that no group has all the skills for."""
    found = []
    for task in tasks:
        if any(group.can_do(task) for group in groups):
            continue
        if not groups:
            message = f"task {task.id!r} cannot be allocated: there are no groups"
        else:
            closest = min(groups, key=lambda g: (len(task.skills - g.skills), g.id))
            lacking = ", ".join(sorted(task.skills - closest.skills))
            message = (f"task {task.id!r} ({task.proposition}) needs skills "
                       f"{{{', '.join(sorted(task.skills))}}}; no group has all of them "
                       f"(closest: group {closest.id!r} lacks {{{lacking}}})")
        found.append(Explanation("no_capable_group", task.id, message))
    return found


def formula_explanations(errors: Sequence[MissionError]) -> list[Explanation]:
    """One explanation per mission whose formula did not compile."""
    return [Explanation("bad_formula", e.mission_id, str(e)) for e in errors]


def _satisfiable_with_letters(bank: MissionBank, propositions: Sequence[str]) -> bool | None:
    """Can some sequence of these letters (any counts) satisfy every mission? None: unsure."""
    start = bank.initial()
    if bank.violated(start):
        return False
    seen = {start}
    stack = [start]
    while stack:
        states = stack.pop()
        if bank.satisfied(states):
            return True
        for proposition in propositions:
            following = bank.step(states, proposition)
            if following not in seen and not bank.violated(following):
                if len(seen) >= REACH_LIMIT:
                    return None
                seen.add(following)
                stack.append(following)
    return False


def _minimal_conflict(
    members: list[tuple[str, MissionAutomatonSet]],
    conflicts: Callable[[list[tuple[str, MissionAutomatonSet]]], bool],
) -> list[tuple[str, MissionAutomatonSet]]:
    """Deletion-based minimal subset of `members` that still conflicts."""
    core = list(members)
    index = 0
    while index < len(core):
        trial = core[:index] + core[index + 1 :]
        if trial and conflicts(trial):
            core = trial
        else:
            index += 1
    return core


def _conjunct_core(formula: str, letters: Sequence[str], factory: MissionFactory) -> list[str]:
    """A minimal set of a formula's conjuncts that no letter sequence satisfies together."""
    try:
        conjuncts = [str(c) for c in decompose(formula)]
        members = [(text, factory(text)) for text in conjuncts]
    except ValueError as error:
        log.warning("allocation.conjunct_core_failed", formula=formula, error=str(error))
        return [formula]
    core = _minimal_conflict(
        members, lambda subset: _satisfiable_with_letters(MissionBank(subset), letters) is False
    )
    return [text for text, _ in core]


def mission_explanations(
    bank: MissionBank,
    formulas: Sequence[str],
    tasks: Sequence[Task],
    factory: MissionFactory | None = None,
) -> list[Explanation]:
    """Explain missions that cannot be satisfied by the available tasks (checks 3 and 4)."""
    make = factory or ltl_mission
    letters = sorted({t.proposition for t in tasks})
    members = list(zip(bank.ids, bank.automata, strict=True))
    if not members:
        return []

    def no_sequence(subset: list[tuple[str, MissionAutomatonSet]]) -> bool:
        return _satisfiable_with_letters(MissionBank(subset), letters) is False

    if no_sequence(members):
        core = _minimal_conflict(members, no_sequence)
        ids = [mission_id for mission_id, _ in core]
        if len(core) == 1:
            mission_id, automata = core[0]
            formula = formulas[bank.ids.index(mission_id)]
            missing = sorted(set(automata.propositions) - set(letters))
            conjuncts = _conjunct_core(formula, letters, make)
            detail = f"conflicting part: {' & '.join(f'({c})' for c in conjuncts)}"
            if missing:
                return [Explanation(
                    "missing_propositions", mission_id,
                    f"mission {mission_id!r} cannot be satisfied by the known tasks: no task "
                    f"provides {', '.join(repr(p) for p in missing)}; {detail}")]
            return [Explanation(
                "unsatisfiable_mission", mission_id,
                f"mission {mission_id!r} is unsatisfiable when each completed task is one "
                f"letter: {detail}")]
        return [Explanation(
            "contradictory_missions", ",".join(ids),
            f"missions {', '.join(repr(i) for i in ids)} contradict each other: no sequence "
            f"of completed tasks satisfies them together "
            f"({'; '.join(formulas[bank.ids.index(i)] for i in ids)})")]
    propositions = sorted({t.proposition for t in tasks})
    counts = Counter(t.proposition for t in tasks)

    def no_order(subset: list[tuple[str, MissionAutomatonSet]]) -> bool:
        sub_bank = MissionBank(subset)
        oracle = CompletionOracle(sub_bank, propositions)
        answer = oracle.can_finish(sub_bank.initial(), tuple(counts[p] for p in propositions))
        return not answer and not oracle.exhausted

    if not no_order(members):
        return []
    core = _minimal_conflict(members, no_order)
    ids = [mission_id for mission_id, _ in core]
    tally = ", ".join(f"{counts[p]} x {p}" for p in propositions)
    return [Explanation(
        "no_order", ",".join(ids),
        f"no order of the {len(tasks)} task instances ({tally}) satisfies "
        f"{'mission' if len(ids) == 1 else 'missions'} {', '.join(repr(i) for i in ids)} "
        f"({'; '.join(formulas[bank.ids.index(i)] for i in ids)}); the mission needs "
        f"tasks that are not there, or forbids an order the counts force")]
