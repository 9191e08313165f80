"""Seeded formula and lasso-word generators shared by the LTL tests and the benchmark."""

from __future__ import annotations

import random

from ltlswarm.planners.ltl.syntax import (
    FALSE,
    TRUE,
    And,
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

_UNARY = [Not, Next, Finally, Globally]
_BINARY = [And, Or, Implies, Equiv, Until, Release, WeakUntil, StrongRelease]


def random_formula(rng: random.Random, propositions: list[str], size: int) -> Formula:
    """A random formula with about `size` operators over `propositions`."""
    if size <= 0:
        roll = rng.random()
        if roll < 0.05:
            return TRUE if rng.random() < 0.5 else FALSE
        return Prop(rng.choice(propositions))
    if rng.random() < 0.4:
        return rng.choice(_UNARY)(random_formula(rng, propositions, size - 1))
    left_size = rng.randint(0, size - 1)
    kind = rng.choice(_BINARY)
    return kind(random_formula(rng, propositions, left_size),
                random_formula(rng, propositions, size - 1 - left_size))


def random_formulas(count: int, seed: int = 2026) -> list[Formula]:
    """`count` random formulas, each mentioning 3 or 4 propositions, sizes 2..9 operators.

    A draw that uses fewer of its alphabet's propositions is drawn again, so every formula
    really is over 3-4 propositions (not merely drawn from such an alphabet)."""
    rng = random.Random(seed)
    result: list[Formula] = []
    while len(result) < count:
        props = ["a", "b", "c"] if rng.random() < 0.5 else ["a", "b", "c", "d"]
        formula = random_formula(rng, props, rng.randint(2, 9))
        if len(formula.propositions()) >= 3:
            result.append(formula)
    return result


def random_lasso(rng: random.Random, propositions: list[str], max_prefix: int = 4,
                 max_cycle: int = 4) -> tuple[list[frozenset[str]], list[frozenset[str]]]:
    """A random lasso word: prefix of 0..max_prefix letters, cycle of 1..max_cycle."""
    def letter() -> frozenset[str]:
        return frozenset(p for p in propositions if rng.random() < 0.5)

    prefix = [letter() for _ in range(rng.randint(0, max_prefix))]
    cycle = [letter() for _ in range(rng.randint(1, max_cycle))]
    return prefix, cycle
