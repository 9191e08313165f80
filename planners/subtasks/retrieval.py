"""Retrieval of plan-library entries for a task description (the RAG step), pure part.

`Retriever` is what `SchemeGenerator` needs: a `name` and `search(query, k)` returning
ranked `RetrievalHit`s. `KeywordRetriever` is a dependency-free word-overlap baseline
(and the generator's fallback); `rank_by_best_text` is the scoring rule every retriever
shares: an entry's score is the best score of any of its texts (the plan and its titles),
ties broken by library order.

The sentence-transformers retriever (`EmbeddingRetriever`: model loading, the on-disk
embedding cache, its locks) is I/O and lives in `ltlswarm.drivers.llm.embedding`; it
raises `EmbeddingModelError`, defined here so the generator can fall back without
knowing where the model comes from. Encoding is CPU-heavy: async callers run `search`
off their event loop (the generators `ltlswarm.drivers.llm` builds do).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from typing import Protocol

from ltlswarm.planners.subtasks.domain_model import PlanEntry
from ltlswarm.planners.subtasks.models import RetrievalHit


class EmbeddingModelError(RuntimeError):
    """The embedding model cannot be loaded from local files (nothing is downloaded)."""


class Retriever(Protocol):
    """Anything that ranks plan-library entries for a query."""

    name: str

    def search(self, query: str, k: int = 3) -> list[RetrievalHit]:
        """The k best entries, best first, with scores."""
        ...


def index_texts(plans: Sequence[PlanEntry]) -> list[tuple[int, str]]:
    """(entry index, text) for every text a retriever indexes, in library order."""
    return [(i, text) for i, plan in enumerate(plans) for text in plan.index_texts()]


def rank_by_best_text(plans: Sequence[PlanEntry], entries: Iterable[int],
                      scores: Iterable[float], k: int) -> list[RetrievalHit]:
    """The k best entries, scoring each by its best text (`entries[i]` owns `scores[i]`)."""
    best: dict[int, float] = {}
    for index, score in zip(entries, scores, strict=True):
        best[index] = max(best.get(index, -1.0), float(score))
    return _top(plans, best, k)


class KeywordRetriever:
    """Word-overlap retrieval (no model): a baseline and a fallback without torch."""

    name = "keyword"

    def __init__(self, plans: Sequence[PlanEntry]) -> None:
        self.plans = tuple(plans)
        self._words = [[_words(t) for t in p.index_texts()] for p in self.plans]

    def search(self, query: str, k: int = 3) -> list[RetrievalHit]:
        """The k best plans by the share of query words found in an entry text."""
        asked = _words(query)
        best = {}
        for index, texts in enumerate(self._words):
            best[index] = max((len(asked & words) / max(1, len(asked)) for words in texts),
                              default=0.0)
        return _top(self.plans, best, k)


def _words(text: str) -> set[str]:
    return {w.rstrip("s") for w in re.findall(r"[a-z0-9]+", text.lower()) if len(w) > 2}


def _top(plans: Sequence[PlanEntry], scores: dict[int, float], k: int) -> list[RetrievalHit]:
    ranked = sorted(scores.items(), key=lambda item: (-item[1], item[0]))[:max(0, k)]
    return [RetrievalHit(plans[i].id, plans[i].task_type, score, plans[i].text)
            for i, score in ranked]
