"""Local improvement of the incumbent: re-allocate or shift one step, replay, keep if better.

The tree search's dives complete partial plans greedily; on large instances the last
tasks of the latest-finishing group decide the makespan. This neighbourhood search takes
the incumbent's trace and tries, for the steps of the group that ends last (latest
first): allocating the step to another capable group, and moving it a few places earlier
or later in the trace (on any capable group). Each candidate is replayed from the
incumbent's own path node before the change through the allocator's `child` (so every
letter is checked against the missions and the completion oracle, exactly as in
expansion) and offered as a complete node; the first improvement is kept and the pass
restarts. It is an addition to the paper's four stages, used only once an incumbent
exists; it never changes what counts as feasible or optimal.

What it needs from the search is the `Improvable` protocol below (`search.Allocator`
provides it), so this module does not depend on the search that calls it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from typing import Protocol

from ltlswarm.planners.allocation.frontier import Node


class Improvable(Protocol):
    """The search as the neighbourhood search sees it: its incumbent and its moves."""

    @property
    def incumbent(self) -> Node | None:
        """The best complete node so far."""
        ...

    @property
    def incumbent_objective(self) -> float:
        """chi of the incumbent (inf when there is none)."""
        ...

    def capable(self, t: int) -> Sequence[int]:
        """Indices of the groups that can do task t."""
        ...

    def child(self, node: Node, t: int, g: int) -> Node | None:
        """The child appending task t to group g, or None if its letter is not allowed."""
        ...

    def better_than_incumbent(self, node: Node) -> bool:
        """Whether a complete node would replace the incumbent."""
        ...

    def offer_complete(self, node: Node) -> None:
        """Offer a complete node built outside expansion."""
        ...

SHIFT = 3
"""How many places a step may move earlier or later in the trace."""


def _path(node: Node) -> list[Node]:
    path = []
    current: Node | None = node
    while current is not None:
        path.append(current)
        current = current.parent
    path.reverse()
    return path  # path[k] is the node after k steps


def _replay(allocator: Improvable, start: Node, steps: list[tuple[int, int]]) -> Node | None:
    node = start
    for t, g in steps:
        child = allocator.child(node, t, g)
        if child is None:
            return None
        node = child
    return node


def _candidates(
    allocator: Improvable, steps: list[tuple[int, int]], critical: int
) -> Iterator[tuple[int, list[tuple[int, int]]]]:
    """(first changed position, new step list) for moves of the critical group's steps."""
    for i in range(len(steps) - 1, -1, -1):
        t, g = steps[i]
        if g != critical:
            continue
        for other in allocator.capable(t):
            if other != g:
                yield i, [*steps[:i], (t, other), *steps[i + 1 :]]
        for j in range(max(0, i - SHIFT), min(len(steps), i + SHIFT + 1)):
            if j == i:
                continue
            for other in allocator.capable(t):
                moved = steps[:i] + steps[i + 1 :]
                moved.insert(j, (t, other))
                yield min(i, j), moved


def improve_incumbent(allocator: Improvable, expired: Callable[[], bool]) -> int:
    """Hill-climb on the incumbent until no move helps or `expired()`; returns improvements."""
    improvements = 0
    while allocator.incumbent is not None and not expired():
        incumbent = allocator.incumbent
        best = allocator.incumbent_objective
        path = _path(incumbent)
        steps = incumbent.steps()
        ready = incumbent.timing.ready
        critical = max(range(len(ready)), key=lambda m: ready[m])
        improved = False
        for position, candidate in _candidates(allocator, steps, critical):
            if expired():
                return improvements
            node = _replay(allocator, path[position], candidate[position:])
            if node is None or not allocator.better_than_incumbent(node):
                continue
            allocator.offer_complete(node)
            improvements += 1
            improved = True
            break
        if not improved or math.isinf(best):
            return improvements
    return improvements
