"""Direct LTL semantics on lasso words: the translator's independent oracle.

A lasso word is `prefix · cycle^ω`. It has finitely many distinct suffixes, one per
position 0 .. len(prefix)+len(cycle)-1, where the position after the last one is
`len(prefix)` again. Each subformula is evaluated to a truth value per position, bottom
up over the syntax tree as written (no normal form, no automaton): `U` is the least and
`R` the greatest fixpoint of its one-step unfolding over these positions. Nothing here
shares code with the translator.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from ltlswarm.planners.ltl.syntax import (
    And,
    Constant,
    Equiv,
    Finally,
    Formula,
    Globally,
    Implies,
    Next,
    Not,
    Or,
    Prop,
    Release,
    StrongRelease,
    Until,
    WeakUntil,
)


def holds_on_lasso(formula: Formula, prefix: Sequence[Iterable[str]],
                   cycle: Sequence[Iterable[str]]) -> bool:
    """Whether prefix · cycle^ω satisfies `formula` at position 0."""
    if not cycle:
        raise ValueError("the cycle of a lasso word must contain at least one letter")
    letters = [frozenset(x) for x in prefix] + [frozenset(x) for x in cycle]
    successor = [i + 1 for i in range(len(letters))]
    successor[-1] = len(prefix)
    return _evaluate(formula, letters, successor, {})[0]


def _fixpoint(now: list[bool], later_ok: list[bool], successor: list[int],
              start: bool) -> list[bool]:
    """Solve v[i] = now[i] or (later_ok[i] and v[succ i]) (least if start False)."""
    values = [start] * len(now)
    changed = True
    while changed:
        changed = False
        for i in reversed(range(len(now))):
            value = now[i] or (later_ok[i] and values[successor[i]])
            if value != values[i]:
                values[i] = value
                changed = True
    return values


def _evaluate(f: Formula, letters: list[frozenset[str]], successor: list[int],
              memo: dict[Formula, list[bool]]) -> list[bool]:
    if f in memo:
        return memo[f]
    n = len(letters)

    def sub(g: Formula) -> list[bool]:
        return _evaluate(g, letters, successor, memo)

    if isinstance(f, Constant):
        result = [f.value] * n
    elif isinstance(f, Prop):
        result = [f.name in letter for letter in letters]
    elif isinstance(f, Not):
        result = [not v for v in sub(f.operand)]
    elif isinstance(f, And):
        result = [a and b for a, b in zip(sub(f.left), sub(f.right), strict=True)]
    elif isinstance(f, Or):
        result = [a or b for a, b in zip(sub(f.left), sub(f.right), strict=True)]
    elif isinstance(f, Implies):
        result = [(not a) or b for a, b in zip(sub(f.left), sub(f.right), strict=True)]
    elif isinstance(f, Equiv):
        result = [a == b for a, b in zip(sub(f.left), sub(f.right), strict=True)]
    elif isinstance(f, Next):
        inner = sub(f.operand)
        result = [inner[successor[i]] for i in range(n)]
    elif isinstance(f, Finally):
        result = _fixpoint(sub(f.operand), [True] * n, successor, False)
    elif isinstance(f, Globally):
        inner = sub(f.operand)
        # G a = not F not a
        result = [not v for v in _fixpoint([not v for v in inner], [True] * n, successor, False)]
    elif isinstance(f, Until):
        result = _fixpoint(sub(f.right), sub(f.left), successor, False)
    elif isinstance(f, WeakUntil):
        # a W b: greatest fixpoint of b or (a and next)
        result = _fixpoint(sub(f.right), sub(f.left), successor, True)
    elif isinstance(f, Release):
        left, right = sub(f.left), sub(f.right)
        # a R b = b and (a or X(a R b)): greatest fixpoint
        both = [a and b for a, b in zip(left, right, strict=True)]
        result = _fixpoint(both, right, successor, True)
    elif isinstance(f, StrongRelease):
        left, right = sub(f.left), sub(f.right)
        both = [a and b for a, b in zip(left, right, strict=True)]
        result = _fixpoint(both, right, successor, False)
    else:
        raise TypeError(f"not an LTL formula node: {f!r}")
    memo[f] = result
    return result
