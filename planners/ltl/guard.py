"""Propositional guards over a fixed, ordered tuple of atomic propositions.

A guard is stored as its truth table: an int whose bit `m` is set when the guard holds
for the minterm `m` (bit `i` of `m` set means proposition `variables[i]` is true). Boolean
operations are then single integer operations, and two guards are equal exactly when they
denote the same propositional function. `cubes()` gives an irredundant sum of products
(Minato–Morreale ISOP), which is what the text, HOA and dot outputs print.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from functools import lru_cache

MAX_VARIABLES = 20  # truth tables have 2^n bits; beyond this, decompose the formula

Cube = tuple[tuple[str, bool], ...]  # (proposition, polarity) pairs, in variable order


@lru_cache(maxsize=256)
def full_mask(count: int) -> int:
    """The truth table of `true` over `count` variables."""
    return (1 << (1 << count)) - 1


@lru_cache(maxsize=4096)
def variable_mask(index: int, count: int) -> int:
    """The truth table of variable number `index` over `count` variables."""
    half = 1 << index
    mask = ((1 << half) - 1) << half  # one period: 2^index zeros, then 2^index ones
    length = half << 1
    total = 1 << count
    while length < total:  # repeat the period by doubling
        mask |= mask << length
        length <<= 1
    return mask


def letter_index(variables: tuple[str, ...], letter: Iterable[str]) -> int:
    """The minterm number of `letter` (a set of true propositions) over `variables`."""
    true_names = letter if isinstance(letter, (set, frozenset)) else set(letter)
    index = 0
    bit = 1
    for name in variables:
        if name in true_names:
            index |= bit
        bit <<= 1
    return index


@dataclass(frozen=True, slots=True)
class Guard:
    """A propositional formula over `variables`, stored as a truth-table bit mask."""

    variables: tuple[str, ...]
    mask: int

    @classmethod
    def true(cls, variables: tuple[str, ...]) -> Guard:
        return cls(variables, full_mask(len(variables)))

    @classmethod
    def false(cls, variables: tuple[str, ...]) -> Guard:
        return cls(variables, 0)

    @classmethod
    def literal(cls, variables: tuple[str, ...], name: str, positive: bool = True) -> Guard:
        mask = variable_mask(variables.index(name), len(variables))
        return cls(variables, mask if positive else full_mask(len(variables)) ^ mask)

    def holds(self, letter: Iterable[str]) -> bool:
        """Whether the guard is true when exactly the propositions in `letter` are true."""
        return bool((self.mask >> letter_index(self.variables, letter)) & 1)

    def is_true(self) -> bool:
        return self.mask == full_mask(len(self.variables))

    def is_false(self) -> bool:
        return self.mask == 0

    def __and__(self, other: Guard) -> Guard:
        return Guard(self.variables, self.mask & other.mask)

    def __or__(self, other: Guard) -> Guard:
        return Guard(self.variables, self.mask | other.mask)

    def __invert__(self) -> Guard:
        return Guard(self.variables, full_mask(len(self.variables)) ^ self.mask)

    def cubes(self) -> list[Cube]:
        """An irredundant sum-of-products cover of the guard (empty list for false)."""
        return _isop_cubes(self.mask, self.mask, len(self.variables), self.variables)

    def to_text(self, names: dict[str, str] | None = None) -> str:
        """The guard as text: `true`, `false`, or cubes like `a & !b | c`."""
        if self.is_true():
            return "true"
        if self.is_false():
            return "false"
        rename = names or {}
        parts = []
        for cube in self.cubes():
            literals = [("" if pos else "!") + rename.get(name, name) for name, pos in cube]
            parts.append(" & ".join(literals) if literals else "true")
        return " | ".join(parts)

    def __str__(self) -> str:
        return self.to_text()


def _cofactors(mask: int, index: int, count: int) -> tuple[int, int]:
    """The negative and positive cofactors of `mask` on variable `index`, as full tables."""
    shift = 1 << index
    positive_part = mask & variable_mask(index, count)
    negative_part = mask & ~variable_mask(index, count) & full_mask(count)
    return negative_part | (negative_part << shift), positive_part | (positive_part >> shift)


def _isop_cubes(lower: int, upper: int, count: int, variables: tuple[str, ...]) -> list[Cube]:
    cubes, _ = _isop(lower, upper, count, 0)
    return [tuple((variables[i], pos) for i, pos in sorted(cube)) for cube in cubes]


def _isop(lower: int, upper: int, count: int, start: int) -> tuple[list[frozenset], int]:
    """Minato–Morreale: an irredundant cover C with lower <= C <= upper, and C's table."""
    everything = full_mask(count)
    if lower == 0:
        return [], 0
    if upper == everything:
        return [frozenset()], everything
    index = start
    while index < count:
        l0, l1 = _cofactors(lower, index, count)
        u0, u1 = _cofactors(upper, index, count)
        if l0 != l1 or u0 != u1:
            break
        index += 1
    else:  # constant functions are handled above; unreachable for consistent bounds
        return [frozenset()], everything
    cubes0, table0 = _isop(l0 & ~u1 & everything, u0, count, index + 1)
    cubes1, table1 = _isop(l1 & ~u0 & everything, u1, count, index + 1)
    rest_lower = (l0 & ~table0 & everything) | (l1 & ~table1 & everything)
    cubes_both, table_both = _isop(rest_lower, u0 & u1, count, index + 1)
    var = variable_mask(index, count)
    table = (table0 & ~var & everything) | (table1 & var) | table_both
    cubes = [cube | {(index, False)} for cube in cubes0]
    cubes += [cube | {(index, True)} for cube in cubes1]
    cubes += cubes_both
    return cubes, table
