"""R-posets (tasks, precedence, exclusion) derived from a mission's automata.

The paper (section "Directed Acyclic Graphs of Tasks", Fig. S2) defines the R-poset
P = (Ω, ≺, ≠): (ω_h, ω_ℓ) ∈ ≺ means ω_ℓ can only commence after the *initiation* of
ω_h; (ω_h, ω_ℓ) ∈ ≠ means they cannot execute concurrently. It says the NBA "is
algorithmically parsed" into the poset but omits the algorithm, and reads S1 with
"each task atom is a task". What the paper leaves open, and what we chose:

1. *Which propositions are tasks.* Not derivable from the formula; the caller passes the
   task vocabulary (for the plant's S1, configs/domain/chemical_plant/s1_paper.ltl, the
   bold atoms of Table S1: `examples.paper_example().tasks`). By default every
   proposition is a task. Other propositions are response actions.
2. *Which runs count.* S1 taken literally implies none of Fig. S2's pairs: a word that
   repeats one hazard task with its response atoms, forever, satisfies S1 with no rescue
   at all (tests/ltl/test_rposet.py checks this), so a sound "every accepting run" reading gives
   an empty relation. The R-poset is a *relaxed* reading, computed per conjunct
   automaton over the runs in which tasks start one at a time: letters with at most one
   task atom and any response atoms ("one task per letter", the monitor's trace model).
3. *The derivation*, for each conjunct automaton A, each state q reachable by such runs
   and each task b: b is *blocked* at q when the letter {b} alone (no other task, no
   response) has no transition from q. Then A needs something else to hold when b
   starts. Every task atom a ≠ b that occurs positively in a cube (irredundant
   sum-of-products) of the guards b could take from q is a task that must be active
   when b starts, so a was initiated first: (a, b) ∈ ≺. If b does not occur in A at all
   (A constrains every step, b's included) and A also offers a cube with no other task
   that leads to a state of distance 0 — b may instead start exactly when A's pending
   obligations are discharged by the helpers' responses — the relaxed reading is
   "b after a, not during a", and (a, b) ∈ ≠ too. When b does occur in A, the rule is
   A's own rule for b (b starts while a is active): precedence only. Finally
   (a, b) ∈ ≠ when {a} and {b} each have a transition from q but {a, b} has none
   (never true together).
   The union over automata and states is the relaxed relation (the paper's "family" of
   R-posets collapsed into one, as Fig. S2 shows it).

For S1 this yields Fig. S2 from the automata: in its conjunct G((r1 | r2) U (x & y)) —
r1, r2 the rescue tasks, x, y response atoms — every hazard task h is blocked (it needs
r1 or r2 active, or the discharge x & y), so r1, r2 ≺ h and r1, r2 ≠ h; in
G(h2 -> (h1 U ...)) the hazard h2 is blocked and the only other task in its cubes is the
hazard h1, and h2 occurs in that automaton, so h1 ≺ h2 without exclusion;
the other conjuncts block tasks only on response atoms, which yields nothing.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ltlswarm.planners.ltl.buchi import Buchi
from ltlswarm.planners.ltl.guard import Guard, full_mask, letter_index, variable_mask
from ltlswarm.planners.ltl.mission import MissionAutomata

if TYPE_CHECKING:
    import networkx as nx

Pair = tuple[str, str]


@dataclass(frozen=True)
class RPoset:
    """Tasks, precedence (a before b) and exclusion (a, b not concurrently)."""

    tasks: tuple[str, ...]
    precedence: frozenset[Pair]
    exclusion: frozenset[Pair]

    def to_networkx(self) -> nx.DiGraph:
        """Nodes are tasks; edges are precedence pairs; exclusion is kept as attributes."""
        import networkx as nx  # imported here: it costs 0.2 s and most callers never draw

        graph = nx.DiGraph(exclusion=sorted(self.exclusion))
        graph.add_nodes_from(self.tasks)
        for a, b in sorted(self.precedence):
            exclusive = (a, b) in self.exclusion or (b, a) in self.exclusion
            graph.add_edge(a, b, relation="precedence", exclusive=exclusive)
        return graph

    def is_acyclic(self) -> bool:
        """Whether the precedence relation is a DAG (it is for S1)."""
        import networkx as nx

        return nx.is_directed_acyclic_graph(self.to_networkx())

    def to_dict(self) -> dict:
        return {
            "tasks": list(self.tasks),
            "precedence": [list(p) for p in sorted(self.precedence)],
            "exclusion": [list(p) for p in sorted(self.exclusion)],
        }

    def to_json(self) -> str:
        """`{"tasks": [...], "precedence": [[a, b], ...], "exclusion": [[a, b], ...]}`."""
        return json.dumps(self.to_dict())


def _one_task_letters(automaton: Buchi, tasks: frozenset[str]) -> int:
    """Truth table of 'at most one task atom is true' over the automaton's variables."""
    variables = automaton.propositions
    count = len(variables)
    everything = full_mask(count)
    task_masks = [variable_mask(i, count) for i, v in enumerate(variables) if v in tasks]
    none = everything
    for mask in task_masks:
        none &= everything ^ mask
    allowed = none
    for i, mask in enumerate(task_masks):
        only = mask
        for j, other in enumerate(task_masks):
            if j != i:
                only &= everything ^ other
        allowed |= only
    return allowed


def _reachable_one_at_a_time(automaton: Buchi, tasks: frozenset[str]) -> list[int]:
    allowed = _one_task_letters(automaton, tasks)
    seen = set(automaton.initial)
    stack = list(automaton.initial)
    while stack:
        state = stack.pop()
        for edge in automaton.outgoing(state):
            if edge.guard.mask & allowed and edge.target not in seen:
                seen.add(edge.target)
                stack.append(edge.target)
    return sorted(seen)


def _enabled(automaton: Buchi, state: int, letter: Iterable[str]) -> bool:
    index = letter_index(automaton.propositions, letter)
    return any(edge.guard.mask >> index & 1 for edge in automaton.outgoing(state))


def _with_task(guard: Guard, task: str) -> Guard:
    if task not in guard.variables:
        return guard
    count = len(guard.variables)
    return Guard(guard.variables, guard.mask & variable_mask(guard.variables.index(task), count))


def relations_of(automaton: Buchi, tasks: frozenset[str]) -> tuple[set[Pair], set[Pair]]:
    """Precedence and exclusion pairs that one automaton contributes (see module doc)."""
    precedence: set[Pair] = set()
    exclusion: set[Pair] = set()
    for state in _reachable_one_at_a_time(automaton, tasks):
        for task in sorted(tasks):
            if _enabled(automaton, state, {task}):
                continue
            helpers: set[str] = set()
            discharge = False
            for edge in automaton.outgoing(state):
                for cube in _with_task(edge.guard, task).cubes():
                    others = {name for name, positive in cube
                              if positive and name in tasks and name != task}
                    helpers |= others
                    if (not others and task not in automaton.propositions
                            and automaton.distance(edge.target) == 0):
                        discharge = True
            for helper in helpers:
                precedence.add((helper, task))
                if discharge:
                    exclusion.add((helper, task))
        present = sorted(t for t in tasks if t in automaton.propositions)
        for i, a in enumerate(present):
            for b in present[i + 1:]:
                if (_enabled(automaton, state, {a}) and _enabled(automaton, state, {b})
                        and not _enabled(automaton, state, {a, b})):
                    exclusion.add((a, b))
    return precedence, exclusion


def rposet(mission: MissionAutomata, tasks: Iterable[str] | None = None) -> RPoset:
    """The relaxed R-poset of a mission; `tasks` defaults to every proposition."""
    chosen = frozenset(mission.propositions if tasks is None else tasks)
    precedence: set[Pair] = set()
    exclusion: set[Pair] = set()
    for automaton in mission.automata:
        more_precedence, more_exclusion = relations_of(automaton, chosen)
        precedence |= more_precedence
        exclusion |= more_exclusion
    return RPoset(tuple(sorted(chosen)), frozenset(precedence), frozenset(exclusion))
