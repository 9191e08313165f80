"""The LTL abstract syntax tree: immutable, hashable formula nodes.

Every node is a frozen dataclass, so formulas can be dictionary keys and set members
(the translator keys its states on sets of formulas). `str(formula)` prints a fully
re-parseable text in the syntax `ltlswarm.planners.ltl.parser` reads (Spot/ltl2ba style):
`!`, `&`, `|`, `->`, `<->`, `X`, `F`, `G`, `U`, `R`, `W`, `M`, `true`, `false`.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from functools import lru_cache
from typing import ClassVar


class Formula:
    """Base class of all LTL formula nodes."""

    __slots__ = ("_hash",)

    def children(self) -> tuple[Formula, ...]:
        """The direct subformulas, left to right."""
        return ()

    def propositions(self) -> frozenset[str]:
        """The atomic propositions that occur in this formula."""
        names: set[str] = set()
        stack: list[Formula] = [self]
        while stack:
            node = stack.pop()
            if isinstance(node, Prop):
                names.add(node.name)
            stack.extend(node.children())
        return frozenset(names)

    def size(self) -> int:
        """Number of nodes in the syntax tree."""
        return _size(self)

    def __and__(self, other: Formula) -> Formula:
        return And(self, other)

    def __or__(self, other: Formula) -> Formula:
        return Or(self, other)

    def __invert__(self) -> Formula:
        return Not(self)


@dataclass(frozen=True, slots=True)
class Constant(Formula):
    """`true` or `false`."""

    value: bool

    def __str__(self) -> str:
        return "true" if self.value else "false"


TRUE = Constant(True)
FALSE = Constant(False)


@dataclass(frozen=True, slots=True)
class Prop(Formula):
    """An atomic proposition such as `a` or `start_x`."""

    name: str

    def __str__(self) -> str:
        return self.name


@dataclass(frozen=True, slots=True)
class Unary(Formula):
    """Base of the unary operators; `symbol` is the printed operator."""

    operand: Formula
    symbol: ClassVar[str] = "?"

    def children(self) -> tuple[Formula, ...]:
        return (self.operand,)

    def __str__(self) -> str:
        return _text(self)

    def _render(self) -> str:
        inner = str(self.operand)
        if isinstance(self.operand, Binary):
            inner = f"({inner})"
        sep = "" if self.symbol == "!" else " "
        return f"{self.symbol}{sep}{inner}"


@dataclass(frozen=True, slots=True)
class Binary(Formula):
    """Base of the binary operators; `symbol` is the printed operator."""

    left: Formula
    right: Formula
    symbol: ClassVar[str] = "?"

    def children(self) -> tuple[Formula, ...]:
        return (self.left, self.right)

    def __str__(self) -> str:
        return _text(self)

    def _render(self) -> str:
        def wrap(part: Formula) -> str:
            return f"({part})" if isinstance(part, Binary) else str(part)

        return f"{wrap(self.left)} {self.symbol} {wrap(self.right)}"


@dataclass(frozen=True, slots=True)
class Not(Unary):
    """Negation `!f`."""

    symbol: ClassVar[str] = "!"


@dataclass(frozen=True, slots=True)
class Next(Unary):
    """`X f`: f holds at the next position."""

    symbol: ClassVar[str] = "X"


@dataclass(frozen=True, slots=True)
class Finally(Unary):
    """`F f`: f holds at some position from now on."""

    symbol: ClassVar[str] = "F"


@dataclass(frozen=True, slots=True)
class Globally(Unary):
    """`G f`: f holds at every position from now on."""

    symbol: ClassVar[str] = "G"


@dataclass(frozen=True, slots=True)
class And(Binary):
    """Conjunction `l & r`."""

    symbol: ClassVar[str] = "&"


@dataclass(frozen=True, slots=True)
class Or(Binary):
    """Disjunction `l | r`."""

    symbol: ClassVar[str] = "|"


@dataclass(frozen=True, slots=True)
class Implies(Binary):
    """Implication `l -> r`."""

    symbol: ClassVar[str] = "->"


@dataclass(frozen=True, slots=True)
class Equiv(Binary):
    """Equivalence `l <-> r`."""

    symbol: ClassVar[str] = "<->"


@dataclass(frozen=True, slots=True)
class Until(Binary):
    """Strong until `l U r`: r eventually holds and l holds until then."""

    symbol: ClassVar[str] = "U"


@dataclass(frozen=True, slots=True)
class Release(Binary):
    """Release `l R r`: r holds up to and including the first position where l holds."""

    symbol: ClassVar[str] = "R"


@dataclass(frozen=True, slots=True)
class WeakUntil(Binary):
    """Weak until `l W r`: l U r, or l forever."""

    symbol: ClassVar[str] = "W"


@dataclass(frozen=True, slots=True)
class StrongRelease(Binary):
    """Strong release `l M r`: l R r and l eventually holds."""

    symbol: ClassVar[str] = "M"


def conjunction(parts: list[Formula] | tuple[Formula, ...]) -> Formula:
    """The conjunction of `parts` (true for none), associated to the left."""
    if not parts:
        return TRUE
    result = parts[0]
    for part in parts[1:]:
        result = And(result, part)
    return result


def disjunction(parts: list[Formula] | tuple[Formula, ...]) -> Formula:
    """The disjunction of `parts` (false for none), associated to the left."""
    if not parts:
        return FALSE
    result = parts[0]
    for part in parts[1:]:
        result = Or(result, part)
    return result


@lru_cache(maxsize=262144)
def _text(formula: Unary | Binary) -> str:
    return formula._render()


@lru_cache(maxsize=262144)
def _size(formula: Formula) -> int:
    return 1 + sum(_size(child) for child in formula.children())


def _cached_hash(self: Formula) -> int:
    """Structural hash computed once per node (the translator hashes formulas a lot)."""
    try:
        return self._hash  # type: ignore[attr-defined]
    except AttributeError:
        value = hash((type(self).__name__, *(getattr(self, f.name) for f in fields(self))))  # type: ignore[arg-type]
        object.__setattr__(self, "_hash", value)
        return value


def _structural_eq(self: Formula, other: object) -> bool:
    """Equality with the cheap checks first: identity, type, cached hash."""
    if self is other:
        return True
    if type(self) is not type(other) or hash(self) != hash(other):
        return False
    return all(getattr(self, f.name) == getattr(other, f.name) for f in fields(self))  # type: ignore[arg-type]


for _node in (Constant, Prop, Not, Next, Finally, Globally, And, Or, Implies, Equiv, Until,
              Release, WeakUntil, StrongRelease):
    _node.__hash__ = _cached_hash  # type: ignore[method-assign,assignment]
    _node.__eq__ = _structural_eq  # type: ignore[method-assign,assignment]
