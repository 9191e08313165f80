"""Missions as the search sees them: automaton sets behind a small typed interface, cached.

The allocator depends only on `MissionAutomatonSet` (a `typing.Protocol`), which the LTL
engine's `ltlswarm.planners.ltl.MissionAutomata` satisfies; tests may pass any object with the same
methods. `MissionBank` holds the active missions and memoises the two operations the search
calls millions of times: advancing every mission's reachable-state set by one letter (eq.
S12, Q+_k = delta_k(Q_k, omega)) and the distance to acceptance (eq. S10's psi term).

Letters. A completed task contributes ONE letter, the set holding its proposition (the
contract's default). Each mission reads only its own propositions: a task whose proposition
a mission does not mention is, for that mission, the empty letter (nothing it watches
happened). A task whose proposition appears in no mission is still allocated (eq. S4 asks
for complete allocation) and costs time, but it advances no automaton beyond that empty
letter, which may matter: `a U b` is broken by ANY letter without a or b, so such a task can
only run once b has happened.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Iterable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import structlog

from ltlswarm.planners.ltl.mission import MissionAutomata
from ltlswarm.planners.ltl.rposet import rposet

log = structlog.get_logger(__name__)


@runtime_checkable
class MissionAutomatonSet(Protocol):
    """One mission as a set of automata explored on the fly (contract of planners.ltl).

    States are opaque hashable values (for MissionAutomata: a tuple of frozensets)."""

    @property
    def propositions(self) -> frozenset[str]: ...

    def initial(self) -> Any: ...

    def advance(self, state: Any, letter: frozenset[str]) -> Any: ...

    def distance(self, state: Any) -> float: ...

    def is_violated(self, state: Any) -> bool: ...

    def is_satisfied(self, state: Any) -> bool: ...


MissionFactory = Callable[[str], MissionAutomatonSet]


class MissionError(ValueError):
    """A mission formula that cannot be compiled; names the mission."""

    def __init__(self, mission_id: str, formula: str, reason: str) -> None:
        super().__init__(f"mission {mission_id!r}: {reason} (formula: {formula})")
        self.mission_id = mission_id
        self.formula = formula
        self.reason = reason


def ltl_mission(formula: str) -> MissionAutomatonSet:
    """The default factory: planners.ltl's MissionAutomata for one formula."""
    from ltlswarm.planners.ltl import MissionAutomata

    return MissionAutomata.from_formula(formula)


MissionStates = tuple[Hashable, ...]
"""One automaton-set state per active mission, in mission order."""


@dataclass(frozen=True)
class SyncConstraints:
    """Execution synchronisation from the missions' R-posets, over propositions.

    `precedence` (a, b): a task of b that comes after a task of a in the trace starts no
    earlier than it. `exclusion` {a, b}: a task of b after a task of a starts after it ends.
    """

    precedence: frozenset[tuple[str, str]] = frozenset()
    exclusion: frozenset[tuple[str, str]] = frozenset()

    @property
    def propositions(self) -> frozenset[str]:
        """Every proposition named by some constraint."""
        pairs = self.precedence | self.exclusion
        return frozenset(p for pair in pairs for p in pair)


NO_SYNC = SyncConstraints()
"""No synchronisation beyond the trace order."""


class MissionBank:
    """The active missions, with state tuples interned to small ints and every operation
    memoised per (state id, proposition): the search hashes ints, not nested tuples."""

    def __init__(self, missions: Iterable[tuple[str, MissionAutomatonSet]] = ()) -> None:
        self.ids: list[str] = []
        self.automata: list[MissionAutomatonSet] = []
        self._props: list[frozenset[str]] = []
        for mission_id, automata in missions:
            self.ids.append(mission_id)
            self.automata.append(automata)
            self._props.append(frozenset(automata.propositions))
        self._index: dict[MissionStates, int] = {}
        self._states: list[MissionStates] = []
        self._distances: list[tuple[float, ...]] = []
        self._distance: list[float] = []
        self._violated: list[bool] = []
        self._satisfied: list[bool | None] = []
        self._step: dict[tuple[int, str], int] = {}

    @property
    def propositions(self) -> frozenset[str]:
        """Union of every mission's propositions."""
        return frozenset().union(*self._props)

    def intern(self, states: MissionStates) -> int:
        """The id of a state tuple (one reachable-state set per mission)."""
        found = self._index.get(states)
        if found is None:
            found = len(self._states)
            self._index[states] = found
            self._states.append(states)
            distances = tuple(
                float(a.distance(s)) for a, s in zip(self.automata, states, strict=True))
            self._distances.append(distances)
            self._distance.append(math.inf if math.inf in distances else sum(distances))
            self._violated.append(math.inf in distances)
            self._satisfied.append(None)
        return found

    def states_of(self, state: int) -> MissionStates:
        """The state tuple behind an id."""
        return self._states[state]

    def initial(self) -> int:
        """Id of every mission's initial reachable-state set."""
        return self.intern(tuple(a.initial() for a in self.automata))

    def letter_for(self, index: int, proposition: str) -> frozenset[str]:
        """The letter mission `index` reads when a task of `proposition` completes."""
        return frozenset((proposition,)) & self._props[index]

    def step(self, state: int, proposition: str) -> int:
        """Advance every mission by the letter of one completed task (eq. S12, memoised)."""
        key = (state, proposition)
        found = self._step.get(key)
        if found is None:
            states = self._states[state]
            found = self.intern(tuple(
                automata.advance(part, self.letter_for(index, proposition))
                for index, (automata, part) in enumerate(zip(self.automata, states, strict=True))
            ))
            self._step[key] = found
        return found

    def distances(self, state: int) -> tuple[float, ...]:
        """Per mission: min psi over its reachable states (inf: violated)."""
        return self._distances[state]

    def distance(self, state: int) -> float:
        """Sum over missions of min psi (the eta2 term of chi); inf if any is violated."""
        return self._distance[state]

    def violated(self, state: int) -> bool:
        """Some mission can no longer be satisfied by any continuation."""
        return self._violated[state]

    def satisfied(self, state: int) -> bool:
        """Every mission meets the acceptance criterion (paper S16)."""
        found = self._satisfied[state]
        if found is None:
            found = all(a.is_satisfied(s)
                        for a, s in zip(self.automata, self._states[state], strict=True))
            self._satisfied[state] = found
        return found

    def replay(self, propositions: Iterable[str]) -> int:
        """The state id after a sequence of completed tasks, from the initial states."""
        state = self.initial()
        for proposition in propositions:
            state = self.step(state, proposition)
        return state


def compile_missions(
    missions: Iterable[tuple[str, str]], factory: MissionFactory | None = None
) -> list[tuple[str, MissionAutomatonSet]]:
    """Compile (id, formula) pairs; raises MissionError naming the first bad mission."""
    make = factory or ltl_mission
    compiled: list[tuple[str, MissionAutomatonSet]] = []
    for mission_id, formula in missions:
        try:
            compiled.append((mission_id, make(formula)))
        except (ValueError, RuntimeError) as error:  # syntax, or an automaton too large
            raise MissionError(mission_id, formula, str(error) or type(error).__name__) from error
    return compiled


def poset_constraints(missions: Iterable[MissionAutomatonSet]) -> SyncConstraints:
    """Union of the missions' R-poset relations (planners.ltl.rposet). A mission given as
    some other automaton set than planners.ltl's `MissionAutomata` has no R-poset and adds
    no constraint."""
    precedence: set[tuple[str, str]] = set()
    exclusion: set[tuple[str, str]] = set()
    for automata in missions:
        if not isinstance(automata, MissionAutomata):
            continue
        try:
            poset = rposet(automata)
        except Exception as error:  # a poset failure must not stop allocation
            log.warning("allocation.poset_failed", mission=repr(automata)[:80], error=str(error))
            continue
        precedence.update((str(a), str(b)) for a, b in poset.precedence if a != b)
        for a, b in poset.exclusion:
            if a != b:
                exclusion.add((str(a), str(b)))
                exclusion.add((str(b), str(a)))
    return SyncConstraints(frozenset(precedence), frozenset(exclusion))
