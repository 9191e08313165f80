"""One call to get a ready `SchemeGenerator` from settings (what an edge actor needs).

    generator = make_generator()   # shipped domain, embedding retrieval, LLM from env
    await asyncio.to_thread(generator.retriever.warm_up)   # in the actor's setup
    result = await generator.generate_async(task, group, context)
"""

from __future__ import annotations

from typing import Any

from ltlswarm.drivers.llm.aio import scheme_generator
from ltlswarm.drivers.llm.embedding import DEFAULT_MODEL, EmbeddingRetriever
from ltlswarm.drivers.llm.settings import LlmSettings, make_chat_model
from ltlswarm.planners.subtasks.domain import load_domain
from ltlswarm.planners.subtasks.domain_model import Domain
from ltlswarm.planners.subtasks.generator import SchemeGenerator
from ltlswarm.planners.subtasks.retrieval import KeywordRetriever


def make_generator(domain: Domain | None = None, settings: LlmSettings | None = None, *,
                   retriever: str = "embedding", embedding_model: str = DEFAULT_MODEL,
                   **options: Any) -> SchemeGenerator:
    """A generator: `retriever` "embedding" or "keyword"; LLM from `settings` (default: env).

    `options` go to `SchemeGenerator` (top_k, max_repairs, use_rag, single_stage,
    llm_budget_s). Without an endpoint the reasoner is the offline plan reader. The
    generator runs retrieval in a worker thread and bounds the LLM path on asyncio.
    """
    domain = domain or load_domain()
    if retriever == "embedding":
        chosen: EmbeddingRetriever | KeywordRetriever = EmbeddingRetriever(
            domain.plans, embedding_model)
    elif retriever == "keyword":
        chosen = KeywordRetriever(domain.plans)
    else:
        raise ValueError(f"retriever must be 'embedding' or 'keyword', got {retriever!r}")
    chat = make_chat_model(settings if settings is not None else LlmSettings.from_env())
    return scheme_generator(domain, chosen, chat, **options)
