"""A mission as the set of its conjuncts' automata, explored on the fly.

`decompose` splits a formula at its top-level conjunctions (and `G(a & b)` into
`G a`, `G b`); `MissionAutomata` translates each conjunct separately, so the paper's
S1 costs milliseconds instead of a product nobody can build. A `MissionState` is a tuple
with one frozenset of reachable states per automaton.

Trace semantics for completed tasks (shared by every area): each completed task adds
ONE letter — the set containing its proposition only; nothing is assumed between
letters. `advance` is eq. S28 on every automaton. `distance` is the sum over automata of
the least ψ among its reachable states. `is_satisfied` is the paper's criterion: every
automaton has a reachable accepting state on an accepting cycle (distance 0).
`is_violated`: some automaton has no reachable state of finite distance, so no
continuation can satisfy the mission. The strict reading — the lasso w1..wn (∅)^ω is
accepted — is `accepts_lasso(prefix, [frozenset()])`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import structlog

from ltlswarm.planners.ltl.buchi import Buchi
from ltlswarm.planners.ltl.parser import parse
from ltlswarm.planners.ltl.product import product_of
from ltlswarm.planners.ltl.syntax import TRUE, And, Formula, Globally
from ltlswarm.planners.ltl.translate import DEFAULT_STATE_LIMIT, translate

MissionState = tuple[frozenset[int], ...]

log = structlog.get_logger(__name__)


def _conjuncts(formula: Formula) -> list[Formula]:
    if isinstance(formula, And):
        return _conjuncts(formula.left) + _conjuncts(formula.right)
    if isinstance(formula, Globally) and isinstance(formula.operand, (And, Globally)):
        return [g if isinstance(g, Globally) else Globally(g)
                for g in _conjuncts(formula.operand)]
    return [formula]


def decompose(formula: Formula | str) -> list[Formula]:
    """Top-level conjuncts of `formula`, with `G(a & b)` split into `G a`, `G b`.

    Duplicates and `true` conjuncts are dropped; order of first occurrence is kept.
    """
    if isinstance(formula, str):
        formula = parse(formula)
    result: list[Formula] = []
    for part in _conjuncts(formula):
        if part != TRUE and part not in result:
            result.append(part)
    return result or [TRUE]


def as_letter(letter_or_proposition: str | Iterable[str]) -> frozenset[str]:
    """A proposition name means {name}; otherwise an iterable of names (checked)."""
    if isinstance(letter_or_proposition, str):
        return frozenset([letter_or_proposition])
    try:
        letter = frozenset(letter_or_proposition)
    except TypeError:
        raise TypeError("a letter is a proposition name or an iterable of names, "
                        f"not {type(letter_or_proposition).__name__}") from None
    if not all(isinstance(name, str) for name in letter):
        raise TypeError(f"a letter holds proposition names (str), got {sorted(map(repr, letter))}")
    return letter


@dataclass(frozen=True)
class MissionAutomata:
    """One Büchi automaton per conjunct of a mission formula."""

    formula: Formula
    conjuncts: tuple[Formula, ...]
    automata: tuple[Buchi, ...]

    @classmethod
    def from_formula(cls, formula: Formula | str, state_limit: int = DEFAULT_STATE_LIMIT,
                     known: Iterable[str] | None = None) -> MissionAutomata:
        """Parse (if text), decompose and translate every conjunct.

        With `known` (the task vocabulary), propositions it does not define are reported
        at once as a warning `ltl.undefined_propositions` (see `undefined_propositions`).
        """
        if isinstance(formula, str):
            formula = parse(formula)
        conjuncts = tuple(decompose(formula))
        automata = tuple(translate(c, state_limit) for c in conjuncts)
        mission = cls(formula, conjuncts, automata)
        if known is not None:
            undefined = mission.undefined_propositions(known)
            if undefined:
                log.warning("ltl.undefined_propositions", propositions=sorted(undefined),
                            formula=str(formula))
        return mission

    @property
    def propositions(self) -> frozenset[str]:
        """All atomic propositions of the mission."""
        return self.formula.propositions()

    def undefined_propositions(self, known: Iterable[str]) -> set[str]:
        """Propositions of the mission that `known` (a task vocabulary) does not define."""
        return set(self.propositions) - set(known)

    def initial(self) -> MissionState:
        """The reachable-state sets before any task completes."""
        return tuple(a.initial for a in self.automata)

    def advance(self, state: MissionState, letter: str | Iterable[str]) -> MissionState:
        """Eq. S28 for every automaton: a proposition name means the letter {name}."""
        chosen = as_letter(letter)
        return tuple(a.step(s, chosen) for a, s in zip(self.automata, state, strict=True))

    def run(self, letters: Sequence[str | Iterable[str]]) -> MissionState:
        """The state after feeding `letters` from the initial state."""
        state = self.initial()
        for letter in letters:
            state = self.advance(state, letter)
        return state

    def distances(self, state: MissionState) -> tuple[float, ...]:
        """Least ψ over each automaton's reachable states."""
        return tuple(a.min_distance(s) for a, s in zip(self.automata, state, strict=True))

    def distance(self, state: MissionState) -> float:
        """Sum of the automata's least distances; inf when any is inf."""
        parts = self.distances(state)
        return math.inf if math.inf in parts else float(sum(parts))

    def is_violated(self, state: MissionState) -> bool:
        """No continuation can satisfy the mission (some automaton is stuck)."""
        return math.inf in self.distances(state)

    def is_satisfied(self, state: MissionState) -> bool:
        """Every automaton can reach an accepting state on an accepting cycle now."""
        return all(d == 0 for d in self.distances(state))

    def accepts_lasso(self, prefix: Sequence[str | Iterable[str]],
                      cycle: Sequence[str | Iterable[str]]) -> bool:
        """Whether the infinite word prefix · cycle^ω satisfies the whole mission."""
        pre = [as_letter(x) for x in prefix]
        loop = [as_letter(x) for x in cycle]
        return all(a.accepts_lasso(pre, loop) for a in self.automata)

    def product(self, state_limit: int = DEFAULT_STATE_LIMIT) -> Buchi:
        """The explicit product automaton; raise ProductTooLarge beyond `state_limit`."""
        return product_of(self.automata, state_limit)
