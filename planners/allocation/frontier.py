"""Search-tree nodes, the Pareto bounding of stage III, and the selection heap of stage I.

A node is (partial local plans, reachable-state tuple) of the paper; the plans are stored
as a parent pointer plus the last (task, group) step, the schedule as a `TimingState`.

Bounding (eqs. S13-S15). The paper compares profiles zeta(v) = [T_m, C_m, psi_k] of any
two nodes; read literally the root (all zeros) would dominate every node, so we compare a
node only with nodes that have allocated the SAME task instances and reached the SAME
reachable-state tuple (then psi_k are equal too), and extend the profile by what the
schedule carries forward: v1 dominates v2 when for every group m
    T1_m + travel_m(site1_m, site2_m) <= T2_m  and  C1_m + travel_m(site1_m, site2_m) <= C2_m
and the latest completion and the R-poset synchronisation times of v1 are <= v2's. By the
triangle inequality every completion of v2 is then matched by one of v1 that is no later
and no costlier, so pruning v2 never loses the optimum. Equal profiles: the older node
stays, the newcomer is dropped as a duplicate.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Callable, Iterator, Sequence

from ltlswarm.planners.allocation.instance import Group
from ltlswarm.planners.allocation.timing import TimingState


class Node:
    """One node of the search tree."""

    __slots__ = ("alive", "counts", "depth", "distance", "expanded", "group", "key", "lower",
                 "lower_makespan", "mask", "parent", "states", "task", "timing", "work_left")

    def __init__(
        self,
        parent: Node | None,
        task: int,
        group: int,
        mask: int,
        states: int,
        counts: tuple[int, ...],
        timing: TimingState,
        distance: float,
    ) -> None:
        self.parent = parent
        self.task = task
        self.group = group
        self.depth: int = 0 if parent is None else parent.depth + 1
        self.mask = mask
        self.states = states
        """Interned reachable-state tuple (MissionBank id)."""
        self.counts = counts
        self.timing = timing
        self.distance = distance
        """Sum over missions of min psi (the eta2 term of chi)."""
        self.key = 0.0
        self.lower = 0.0
        """Admissible lower bound on the final objective (chi) of any completion."""
        self.lower_makespan = 0.0
        """Admissible lower bound on the final makespan of any completion."""
        self.alive = True
        self.expanded = False
        self.work_left = 0.0
        """Summed duration of the tasks not yet allocated (set by the allocator)."""

    def steps(self) -> list[tuple[int, int]]:
        """The trace from the root: (task index, group index) in completion order."""
        steps: list[tuple[int, int]] = []
        node: Node | None = self
        while node is not None and node.parent is not None:
            steps.append((node.task, node.group))
            node = node.parent
        steps.reverse()
        return steps


def dominates(a: TimingState, b: TimingState, groups: Sequence[Group]) -> bool:
    """a's schedule is at least as good as b's for every possible continuation."""
    if a.last_end > b.last_end + 1e-9:
        return False
    for m, group in enumerate(groups):
        wa, wb = a.where[m], b.where[m]
        gap = group.travel_time(wa, wb) if wa != wb else 0.0
        if a.ready[m] + gap > b.ready[m] + 1e-9 or a.cost[m] + gap > b.cost[m] + 1e-9:
            return False
    if any(x > y + 1e-9 for x, y in zip(a.sync_start, b.sync_start, strict=True)):
        return False
    return all(x <= y + 1e-9 for x, y in zip(a.sync_end, b.sync_end, strict=True))


class Frontier:
    """Non-dominated open nodes (S15), bucketed for dominance and heaped for selection."""

    def __init__(self, groups: Sequence[Group], max_open: int = 250_000) -> None:
        self.groups = groups
        self.max_open = max_open
        self.trimmed = False
        """True once nodes were dropped for memory: exhaustion then proves nothing."""
        self._buckets: dict[tuple[int, int], list[Node]] = {}
        self._heap: list[tuple[float, int, Node]] = []
        self._counter = itertools.count()
        self.dominated = 0

    def __len__(self) -> int:
        return len(self._heap)

    def offer(self, node: Node) -> bool:
        """Insert unless dominated; marks nodes it dominates dead. True if inserted."""
        bucket_key = (node.mask, node.states)
        bucket = self._buckets.setdefault(bucket_key, [])
        for other in bucket:
            if dominates(other.timing, node.timing, self.groups):
                self.dominated += 1
                return False
        survivors = []
        for other in bucket:
            if dominates(node.timing, other.timing, self.groups):
                other.alive = False
                self.dominated += 1
            else:
                survivors.append(other)
        survivors.append(node)
        self._buckets[bucket_key] = survivors
        heapq.heappush(self._heap, (node.key, next(self._counter), node))
        if len(self._heap) > self.max_open:
            self._trim()
        return True

    def _trim(self) -> None:
        """Keep the better half (by key) of the live open nodes; the rest are dropped."""
        live = sorted(entry for entry in self._heap if entry[2].alive and not entry[2].expanded)
        keep = live[: self.max_open // 2]
        for _, _, node in live[self.max_open // 2 :]:
            node.alive = False
        self._heap = keep  # a sorted list is a valid heap
        self._buckets = {}
        for _, _, node in keep:
            self._buckets.setdefault((node.mask, node.states), []).append(node)
        self.trimmed = True

    def pop(self, hopeless: Callable[[Node], bool]) -> Node | None:
        """The live unexpanded node of lowest key that is not `hopeless` (bounded)."""
        while self._heap:
            _, _, node = heapq.heappop(self._heap)
            if node.alive and not node.expanded and not hopeless(node):
                return node
        return None

    def best(self, count: int) -> list[Node]:
        """Up to `count` live open nodes of lowest key (for re-seeding), heap untouched."""
        live = [entry for entry in self._heap if entry[2].alive and not entry[2].expanded]
        return [node for _, _, node in heapq.nsmallest(count, live)]

    def nodes(self) -> Iterator[Node]:
        """Every live open node."""
        return (node for _, _, node in self._heap if node.alive and not node.expanded)
