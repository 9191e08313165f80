"""Direct-simulation reductions (Etessami–Holzmann, Somenzi–Bloem), with guard masks.

State r *directly simulates* q when r is at least as accepting as q and every move of q
on a letter can be matched by a move of r on the same letter, to a state that again
simulates q's target, with at least q's acceptance marks. Two reductions keep the
language: merge states that simulate each other, and drop the letters of an edge
q -> t1 that another edge q -> t2 covers when t2 simulates t1 ("little brothers").
Works for both generalized transition tags (frozensets, compared by inclusion) and
state-based automata (tag None; colours compared by `at_least_as_accepting`).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable

from ltlswarm.planners.ltl.reduce import Transitions, merge_parallel, quotient


def _tag_leq(small: Hashable, large: Hashable) -> bool:
    if small is None or large is None:
        return small is None and large is None
    return small <= large  # type: ignore[operator]


def direct_simulation(transitions: Transitions,
                      at_least_as_accepting: Callable[[Hashable, Hashable], bool]
                      ) -> set[tuple[Hashable, Hashable]]:
    """All pairs (q, r) such that r directly simulates q."""
    states = list(transitions)
    relation = {(q, r) for q in states for r in states if at_least_as_accepting(q, r)}
    changed = True
    while changed:
        changed = False
        for q, r in list(relation):
            if q == r:
                continue
            for mask, target, tag in transitions[q]:
                cover = 0
                for other_mask, other_target, other_tag in transitions[r]:
                    if (target, other_target) in relation and _tag_leq(tag, other_tag):
                        cover |= other_mask
                if mask & ~cover:
                    relation.discard((q, r))
                    changed = True
                    break
    return relation


def reduce_by_simulation(transitions: Transitions, initial: Hashable,
                         at_least_as_accepting: Callable[[Hashable, Hashable], bool]
                         ) -> tuple[Transitions, Hashable]:
    """Merge simulation-equivalent states and prune little-brother edges."""
    relation = direct_simulation(transitions, at_least_as_accepting)
    representative: dict[Hashable, Hashable] = {}
    for q in transitions:
        if q in representative:
            continue
        representative[q] = q
        for r in transitions:
            if r not in representative and (q, r) in relation and (r, q) in relation:
                representative[r] = q
    merged = quotient(transitions, representative)
    pruned: Transitions = {}
    for source, items in merged.items():
        new_items = []
        for index, (mask, target, tag) in enumerate(items):
            for other_index, (other_mask, other_target, other_tag) in enumerate(items):
                if other_index == index or other_target == target:
                    continue
                if (target, other_target) in relation and _tag_leq(tag, other_tag):
                    mask &= ~other_mask
            if mask:
                new_items.append((mask, target, tag))
        pruned[source] = new_items
    return merge_parallel(pruned), representative[initial]
