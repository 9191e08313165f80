"""Formula rewriting: negation normal form plus language-preserving simplifications.

`to_nnf` pushes negations down to propositions and removes `->`, `<->`, `W`, `M`
(a W b = b R (a | b), a M b = b U (a & b)); the result uses only constants, literals,
`& | X U R F G`. `simplify` then applies the usual ltl2ba/Spot identities bottom up
(constant folding, idempotence, `F F a = F a`, `G F G a = F G a`, `X a & X b = X(a & b)`,
`F a | F b = F(a | b)`, `G a & G b = G(a & b)`, `true U b = F b`, `false R b = G b`, ...).
Each rule is an LTL equivalence, checked by the oracle tests through the translator.
"""

from __future__ import annotations

from functools import lru_cache

from ltlswarm.planners.ltl.syntax import (
    FALSE,
    TRUE,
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


@lru_cache(maxsize=65536)
def to_nnf(formula: Formula, negate: bool = False) -> Formula:
    """`formula` (or its negation) in negation normal form."""
    f = formula
    if isinstance(f, Constant):
        return Constant(f.value != negate)
    if isinstance(f, Prop):
        return Not(f) if negate else f
    if isinstance(f, Not):
        return to_nnf(f.operand, not negate)
    if isinstance(f, Next):
        return Next(to_nnf(f.operand, negate))
    if isinstance(f, Finally):
        inner = to_nnf(f.operand, negate)
        return Globally(inner) if negate else Finally(inner)
    if isinstance(f, Globally):
        inner = to_nnf(f.operand, negate)
        return Finally(inner) if negate else Globally(inner)
    if isinstance(f, And):
        parts = (to_nnf(f.left, negate), to_nnf(f.right, negate))
        return Or(*parts) if negate else And(*parts)
    if isinstance(f, Or):
        parts = (to_nnf(f.left, negate), to_nnf(f.right, negate))
        return And(*parts) if negate else Or(*parts)
    if isinstance(f, Implies):
        return to_nnf(Or(Not(f.left), f.right), negate)
    if isinstance(f, Equiv):
        both = And(f.left, f.right)
        neither = And(Not(f.left), Not(f.right))
        return to_nnf(Or(both, neither), negate)
    if isinstance(f, Until):
        left, right = to_nnf(f.left, negate), to_nnf(f.right, negate)
        return Release(left, right) if negate else Until(left, right)
    if isinstance(f, Release):
        left, right = to_nnf(f.left, negate), to_nnf(f.right, negate)
        return Until(left, right) if negate else Release(left, right)
    if isinstance(f, WeakUntil):
        return to_nnf(Release(f.right, Or(f.left, f.right)), negate)
    if isinstance(f, StrongRelease):
        return to_nnf(Until(f.right, And(f.left, f.right)), negate)
    raise TypeError(f"not an LTL formula node: {f!r}")


def _negated_literal(a: Formula, b: Formula) -> bool:
    return (isinstance(a, Not) and a.operand == b) or (isinstance(b, Not) and b.operand == a)


@lru_cache(maxsize=65536)
def simplify(formula: Formula) -> Formula:
    """Simplify a formula in negation normal form (result is NNF too)."""
    f = formula
    if isinstance(f, (Constant, Prop, Not)):
        return f
    if isinstance(f, Next):
        return _next(simplify(f.operand))
    if isinstance(f, Finally):
        return _finally(simplify(f.operand))
    if isinstance(f, Globally):
        return _globally(simplify(f.operand))
    if isinstance(f, And):
        return _and(simplify(f.left), simplify(f.right))
    if isinstance(f, Or):
        return _or(simplify(f.left), simplify(f.right))
    if isinstance(f, Until):
        return _until(simplify(f.left), simplify(f.right))
    if isinstance(f, Release):
        return _release(simplify(f.left), simplify(f.right))
    raise TypeError(f"simplify() needs negation normal form, got {type(f).__name__}")


def _next(a: Formula) -> Formula:
    if isinstance(a, Constant):
        return a
    return Next(a)


def _finally(a: Formula) -> Formula:
    if isinstance(a, (Constant, Finally)):
        return a
    if isinstance(a, Globally) and isinstance(a.operand, Finally):
        return a  # F G F x = G F x
    return Finally(a)


def _globally(a: Formula) -> Formula:
    if isinstance(a, (Constant, Globally)):
        return a
    if isinstance(a, Finally) and isinstance(a.operand, Globally):
        return a  # G F G x = F G x
    return Globally(a)


def _and(a: Formula, b: Formula) -> Formula:
    if a == FALSE or b == FALSE or _negated_literal(a, b):
        return FALSE
    if a == TRUE:
        return b
    if b == TRUE or a == b:
        return a
    if isinstance(a, Next) and isinstance(b, Next):
        return _next(_and(a.operand, b.operand))
    if isinstance(a, Globally) and isinstance(b, Globally):
        return _globally(_and(a.operand, b.operand))
    return And(a, b)


def _or(a: Formula, b: Formula) -> Formula:
    if a == TRUE or b == TRUE or _negated_literal(a, b):
        return TRUE
    if a == FALSE:
        return b
    if b == FALSE or a == b:
        return a
    if isinstance(a, Next) and isinstance(b, Next):
        return _next(_or(a.operand, b.operand))
    if isinstance(a, Finally) and isinstance(b, Finally):
        return _finally(_or(a.operand, b.operand))
    return Or(a, b)


def _until(a: Formula, b: Formula) -> Formula:
    if isinstance(b, Constant) or a in (FALSE, b):
        return b
    if a == TRUE:
        return _finally(b)
    if isinstance(b, Finally):
        return b  # a U F x = F x
    return Until(a, b)


def _release(a: Formula, b: Formula) -> Formula:
    if isinstance(b, Constant) or a in (TRUE, b):
        return b
    if a == FALSE:
        return _globally(b)
    if isinstance(b, Globally):
        return b  # a R G x = G x
    return Release(a, b)


def normalize(formula: Formula) -> Formula:
    """NNF then simplification: the form the translator works on."""
    return simplify(to_nnf(formula))
