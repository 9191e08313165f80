"""Syntactic implication between NNF formulas (sound, incomplete).

`implies(f, g)` returning True guarantees every word satisfying f satisfies g; False
means "not shown". The tableau uses it to drop obligations implied by other obligations
of the same state (the state's language, the conjunction, is unchanged) and to
recognise terms that another term makes redundant. Rules in the spirit of Somenzi and
Bloem's "Efficient Büchi automata from LTL formulae" (CAV 2000).
"""

from __future__ import annotations

from functools import lru_cache

from ltlswarm.planners.ltl.syntax import (
    FALSE,
    TRUE,
    And,
    Finally,
    Formula,
    Globally,
    Next,
    Or,
    Release,
    Until,
)


@lru_cache(maxsize=262144)
def implies(f: Formula, g: Formula) -> bool:
    """Whether f ⇒ g can be shown syntactically."""
    if f in (g, FALSE) or g == TRUE:
        return True
    # decompose the conclusion first where that is exact
    if isinstance(g, And):
        return implies(f, g.left) and implies(f, g.right)
    if isinstance(f, Or):
        return implies(f.left, g) and implies(f.right, g)
    if isinstance(g, Or) and (implies(f, g.left) or implies(f, g.right)):
        return True
    if isinstance(f, And) and (implies(f.left, g) or implies(f.right, g)):
        return True
    if isinstance(f, Globally) and implies(f.operand, g):
        return True
    if isinstance(f, Until) and implies(f.left, g) and implies(f.right, g):
        return True
    if isinstance(f, Release) and implies(f.right, g):
        return True
    return _temporal_conclusion(f, g)


def _temporal_conclusion(f: Formula, g: Formula) -> bool:
    if isinstance(g, Finally):
        if implies(f, g.operand):
            return True
        if isinstance(f, (Finally, Until)) and implies(_eventual(f), g):
            return True
        if isinstance(f, Next) and implies(f.operand, g):
            return True
    if isinstance(g, Globally):
        if isinstance(f, Globally) and implies(f, g.operand):
            return True
        if isinstance(f, Release) and f.left == FALSE and implies(f.right, g.operand):
            return True
    if isinstance(g, Until):
        if implies(f, g.right):
            return True
        if isinstance(f, Until) and implies(f.left, g.left) and implies(f.right, g.right):
            return True
    if isinstance(g, Release):
        if implies(f, And(g.left, g.right)):
            return True
        if isinstance(f, Globally) and implies(f.operand, g.right):
            return True
        if isinstance(f, Release) and implies(f.left, g.left) and implies(f.right, g.right):
            return True
    if isinstance(g, Next) and isinstance(f, Next):
        return implies(f.operand, g.operand)
    return False


def _eventual(f: Formula) -> Formula:
    """The formula that F f / a U b promises to reach eventually (f, resp. b)."""
    return f.operand if isinstance(f, Finally) else f.right  # type: ignore[attr-defined]


@lru_cache(maxsize=65536)
def has_eventuality(f: Formula) -> bool:
    """Whether an NNF formula contains `U` or `F` (something acceptance must track)."""
    if isinstance(f, (Until, Finally)):
        return True
    return any(has_eventuality(child) for child in f.children())


def without_implied(obligations: frozenset[Formula]) -> frozenset[Formula]:
    """Drop every eventuality-free obligation that another obligation implies.

    Only eventuality-free obligations may go: dropping an eventuality that another
    obligation implies would let the construction fake its fulfilment (alternating
    between postponing it and postponing its implier), which the oracle tests caught.
    """
    if len(obligations) < 2:
        return obligations
    kept = set(obligations)
    for formula in sorted(obligations, key=lambda x: (x.size(), str(x))):
        if has_eventuality(formula):
            continue
        if any(other != formula and implies(other, formula) for other in kept):
            kept.discard(formula)
    return frozenset(kept)
