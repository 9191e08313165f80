"""Debian's `lbt` as an independent oracle: formula to prefix text, run, read its GBA.

`lbt` reads one formula in prefix (LBT) notation on stdin — `t f p0 ! | & i e ^ X F G U
V` — and prints a state-based generalized Büchi automaton: `<states> <sets>`, then per
state `<id> <initial 0|1> <acceptance set ids> -1 <transitions> -1`, each transition
`<target> <gate>` with the gate in prefix notation. With 0 sets every state accepts.
It is plain GPVW: it can blow up and it segfaults on some formulas, so every run has a
timeout and a state cap; failures come back as `LbtFailure`, never as an automaton.
"""

from __future__ import annotations

import shutil
import subprocess
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from ltlswarm.planners.ltl.buchi import lasso_accepts
from ltlswarm.planners.ltl.syntax import (
    And,
    Binary,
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
    Unary,
    Until,
    WeakUntil,
)

LBT = shutil.which("lbt") or "/usr/bin/lbt"


class LbtFailure(RuntimeError):
    """lbt crashed, timed out, exceeded the state cap or printed something unreadable."""


def to_lbt(formula: Formula, names: dict[str, str]) -> str:
    """`formula` in lbt's prefix notation; `names` maps our propositions to p0, p1, ..."""
    f = formula
    if isinstance(f, Constant):
        return "t" if f.value else "f"
    if isinstance(f, Prop):
        return names[f.name]
    unary: dict[type, str] = {Not: "!", Next: "X", Finally: "F", Globally: "G"}
    if type(f) in unary and isinstance(f, Unary):
        return f"{unary[type(f)]} {to_lbt(f.operand, names)}"
    binary: dict[type, str] = {And: "&", Or: "|", Implies: "i", Equiv: "e", Until: "U",
                               Release: "V"}
    if type(f) in binary and isinstance(f, Binary):
        return f"{binary[type(f)]} {to_lbt(f.left, names)} {to_lbt(f.right, names)}"
    if isinstance(f, WeakUntil):  # a W b = b V (a | b)
        return to_lbt(Release(f.right, Or(f.left, f.right)), names)
    if isinstance(f, StrongRelease):  # a M b = b U (a & b)
        return to_lbt(Until(f.right, And(f.left, f.right)), names)
    raise TypeError(f"not an LTL formula node: {f!r}")


@dataclass(frozen=True)
class LbtAutomaton:
    """lbt's state-based generalized Büchi automaton, with gates as prefix token lists."""

    initial: tuple[int, ...]
    acceptance_sets: tuple[int, ...]
    membership: dict[int, frozenset[int]]
    transitions: dict[int, list[tuple[int, tuple[str, ...]]]]
    names: dict[str, str]  # our proposition -> lbt's pN
    seconds: float

    @property
    def state_count(self) -> int:
        return len(self.transitions)

    @property
    def edge_count(self) -> int:
        return sum(len(items) for items in self.transitions.values())

    def accepts_lasso(self, prefix: Sequence[Iterable[str]],
                      cycle: Sequence[Iterable[str]]) -> bool:
        """Lasso acceptance for the generalized automaton (every set infinitely often)."""
        letters = [frozenset(x) for x in prefix] + [frozenset(x) for x in cycle]
        true_ids = [frozenset(self.names[p] for p in letter if p in self.names)
                    for letter in letters]
        set_index = {s: i for i, s in enumerate(self.acceptance_sets)}

        def successors(state: int, position: int) -> list[int]:
            return [t for t, gate in self.transitions[state]
                    if _gate_holds(gate, true_ids[position])]

        if not self.acceptance_sets:
            return lasso_accepts(self.initial, successors, lambda s: True,
                                 len(prefix), len(cycle))
        return lasso_accepts(
            self.initial, successors, None, len(prefix), len(cycle),
            acceptance_sets=len(self.acceptance_sets),
            membership=lambda s: {set_index[x] for x in self.membership[s]},
        )


def _gate_holds(gate: tuple[str, ...], true_ids: frozenset[str]) -> bool:
    value, _rest = _eval_gate(gate, 0, true_ids)
    return value


def _eval_gate(tokens: tuple[str, ...], at: int, true_ids: frozenset[str]) -> tuple[bool, int]:
    token = tokens[at]
    if token == "t":
        return True, at + 1
    if token == "f":
        return False, at + 1
    if token == "!":
        value, nxt = _eval_gate(tokens, at + 1, true_ids)
        return not value, nxt
    if token in ("&", "|"):
        left, nxt = _eval_gate(tokens, at + 1, true_ids)
        right, nxt = _eval_gate(tokens, nxt, true_ids)
        return (left and right) if token == "&" else (left or right), nxt
    return token in true_ids, at + 1


def parse_lbt_output(text: str, names: dict[str, str], state_cap: int,
                     seconds: float = 0.0) -> LbtAutomaton:
    """Read lbt's output format; raise LbtFailure if malformed or over `state_cap`."""
    tokens = tuple(text.split())
    try:
        state_count, set_count = int(tokens[0]), int(tokens[1])
    except (IndexError, ValueError):
        raise LbtFailure(f"unreadable lbt output: {text[:80]!r}") from None
    if state_count > state_cap:
        raise LbtFailure(f"lbt produced {state_count} states (cap {state_cap})")
    at = 2
    initial: list[int] = []
    membership: dict[int, frozenset[int]] = {}
    transitions: dict[int, list[tuple[int, tuple[str, ...]]]] = {}
    all_sets: set[int] = set()
    try:
        for _ in range(state_count):
            state, is_initial = int(tokens[at]), tokens[at + 1] == "1"
            at += 2
            sets: set[int] = set()
            while tokens[at] != "-1":
                sets.add(int(tokens[at]))
                at += 1
            at += 1
            items = []
            while tokens[at] != "-1":
                target = int(tokens[at])
                start = at + 1
                _, at = _eval_gate(tokens, start, frozenset())
                items.append((target, tuple(tokens[start:at])))
            at += 1
            if is_initial:
                initial.append(state)
            membership[state] = frozenset(sets)
            transitions[state] = items
            all_sets |= sets
    except (IndexError, ValueError) as error:
        raise LbtFailure(f"truncated or malformed lbt output ({error})") from None
    if set_count and len(all_sets) < set_count:
        all_sets |= set(range(set_count))  # a set no state belongs to: accepts nothing
    return LbtAutomaton(tuple(initial), tuple(sorted(all_sets)) if set_count else (),
                        membership, transitions, names, seconds)


def run_lbt(formula: Formula, timeout: float = 10.0, state_cap: int = 5000,
            binary: str = LBT) -> LbtAutomaton:
    """Translate `formula` with lbt; raise LbtFailure on crash, timeout or blow-up."""
    names = {p: f"p{i}" for i, p in enumerate(sorted(formula.propositions()))}
    text = to_lbt(formula, names) + "\n"
    started = time.perf_counter()
    try:
        completed = subprocess.run([binary], input=text, capture_output=True, text=True,
                                   timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        raise LbtFailure(f"lbt timed out after {timeout} s") from None
    except OSError as error:  # not installed, not executable
        raise LbtFailure(f"cannot run lbt ({binary}): {error.strerror or error}") from None
    seconds = time.perf_counter() - started
    if completed.returncode != 0:
        kind = "crashed with signal" if completed.returncode < 0 else "exited with status"
        raise LbtFailure(f"lbt {kind} {abs(completed.returncode)}")
    return parse_lbt_output(completed.stdout, names, state_cap, seconds)
