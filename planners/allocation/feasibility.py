"""Can the remaining tasks still complete every mission, in some order? (memoised)

Timing never makes an allocation infeasible: any trace of letters can be scheduled (later
completions just wait). So feasibility is a question about letters only: from the current
reachable-state tuple, with `counts[p]` tasks of proposition p still to complete (each
exactly once, eq. S4), is there an order after which every mission is satisfied (S16)?

`CompletionOracle.can_finish` answers it by depth-first search over (states, counts) with a
memo, cut early by a relaxation: using every remaining letter at least once (any number of
times), can every mission still be satisfied (`reachable_with`, memoised per set of
remaining propositions)? The search uses it to prune children that can never become
complete nodes (so dives never dead-end), and the explainer uses it to prove
infeasibility. The question is NP-hard in general; after `node_limit` fresh states the
oracle answers "maybe" (True) and the tree search decides instead.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

from ltlswarm.planners.allocation.missions import MissionBank

Counts = tuple[int, ...]
RELAXED_LIMIT = 20_000
"""State tuples one relaxed reachability check may visit before it answers 'maybe'."""


class CompletionOracle:
    """Memoised answer to 'can these remaining letters still satisfy every mission?'."""

    def __init__(self, bank: MissionBank, propositions: Sequence[str], node_limit: int = 200_000):
        self.bank = bank
        self.propositions = tuple(propositions)
        self.node_limit = node_limit
        self.explored = 0
        self.exhausted = False
        """True once the node limit cut a question short (answers may be 'maybe')."""
        self._memo: dict[tuple[int, Counts], bool] = {}
        self._relaxed: dict[tuple[int, frozenset[str]], bool] = {}

    def _settled(self, states: int, counts: Counts) -> bool | None:
        """The answer when no search is needed (violated, memoised, done, relaxation)."""
        if self.bank.violated(states):
            return False
        key = (states, counts)
        known = self._memo.get(key)
        if known is not None:
            return known
        if not any(counts):
            answer = self.bank.satisfied(states)
            self._memo[key] = answer
            return answer
        present = frozenset(p for p, c in zip(self.propositions, counts, strict=True) if c)
        if not self.reachable_with(states, present):
            self._memo[key] = False
            return False
        return None

    def can_finish(self, states: int, counts: Counts) -> bool:
        """True if some order of the remaining letters satisfies every mission (or unsure).

        Iterative depth-first search (no recursion limit on long task lists)."""
        settled = self._settled(states, counts)
        if settled is not None:
            return settled
        stack = [((states, counts), self._indexed_children(states, counts))]
        while stack:
            key, children = stack[-1]
            for _, (next_states, next_counts) in children:
                settled = self._settled(next_states, next_counts)
                if settled is False:
                    continue
                if settled is None and self.explored < self.node_limit:
                    self.explored += 1
                    stack.append(((next_states, next_counts),
                                  self._indexed_children(next_states, next_counts)))
                    break
                if settled is None:  # node limit: answer 'maybe', remember nothing
                    self.exhausted = True
                    return True
                for entry_key, _ in stack:  # a satisfying order exists below every entry
                    self._memo[entry_key] = True
                return True
            else:
                self._memo[key] = False
                stack.pop()
        return False

    def reachable_with(self, states: int, letters: frozenset[str]) -> bool:
        """Relaxation of the counts: some sequence that uses every letter of `letters` at
        least once (and nothing else) satisfies every mission. False is a proof."""
        key = (states, letters)
        known = self._relaxed.get(key)
        if known is not None:
            return known
        order = sorted(letters)
        everything = (1 << len(order)) - 1
        seen = {(states, 0)}
        stack = [(states, 0)]
        answer = False
        while stack and not answer:
            current, used = stack.pop()
            if used == everything and self.bank.satisfied(current):
                answer = True
                break
            for bit, proposition in enumerate(order):
                following = self.bank.step(current, proposition)
                item = (following, used | 1 << bit)
                if item not in seen and not self.bank.violated(following):
                    if len(seen) >= RELAXED_LIMIT:
                        answer = True  # unsure: do not prune
                        break
                    seen.add(item)
                    stack.append(item)
        self._relaxed[key] = answer
        return answer

    def witness(self, states: int, counts: Counts) -> list[str] | None:
        """One satisfying order of the remaining propositions, or None if none exists."""
        order: list[str] = []
        while any(counts):
            for index, (next_states, next_counts) in self._indexed_children(states, counts):
                if self.can_finish(next_states, next_counts):
                    order.append(self.propositions[index])
                    states, counts = next_states, next_counts
                    break
            else:
                return None
        return order if self.bank.satisfied(states) else None

    def _indexed_children(
        self, states: int, counts: Counts
    ) -> Iterator[tuple[int, tuple[int, Counts]]]:
        """(proposition index, (next state, next counts)), closest to acceptance first;
        the counts tuples are built lazily, only for the children actually tried."""
        options = []
        for index, count in enumerate(counts):
            if count:
                next_states = self.bank.step(states, self.propositions[index])
                if not self.bank.violated(next_states):
                    options.append((self.bank.distance(next_states), index, next_states))
        options.sort()
        for _, index, next_states in options:
            yield index, (next_states, (*counts[:index], counts[index] - 1, *counts[index + 1:]))
