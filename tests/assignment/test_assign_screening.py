"""Screening's cycle finder against networkx on random `after` graphs."""

from __future__ import annotations

import random

import networkx as nx
import pytest

from ltlswarm.planners.assignment.instance import Subtask
from ltlswarm.planners.assignment.screening import find_cycles


def _subtask(sid: str, after: list[str]) -> Subtask:
    return Subtask(sid, "x", 1, 1.0, 1.0, (0.0, 0.0), tuple(after))


@pytest.mark.parametrize("seed", range(40))
def test_cycles_are_the_cyclic_components_networkx_finds(seed: int) -> None:
    """Every strongly connected set with a cycle (self-loops too), nothing else."""
    rng = random.Random(seed)
    names = [f"s{i}" for i in range(rng.randint(1, 9))]
    after = {n: [m for m in [*names, "ghost"] if rng.random() < 0.2] for n in names}
    found = find_cycles(tuple(_subtask(n, after[n]) for n in names))
    graph = nx.DiGraph()
    graph.add_nodes_from(names)
    graph.add_edges_from((before, n) for n in names for before in after[n] if before in names)
    expected = {frozenset(c) for c in nx.strongly_connected_components(graph)
                if len(c) > 1 or graph.has_edge(next(iter(c)), next(iter(c)))}
    assert {frozenset(c) for c in found} == expected
    assert len(found) == len(expected) and all(c == sorted(c) for c in found)
