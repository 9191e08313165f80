"""The asyncio side of subtask generation: helpers injected into `SchemeGenerator`.

The generator's pipeline (`planners/subtasks/generator.py`) imports no event loop; it is
given `offload` (run a blocking call, retrieval, off the loop) and `within` (bound the
LLM path by `llm_budget_s`). This module provides both on asyncio and
`scheme_generator(...)`, a `SchemeGenerator` wired with them:

    generator = scheme_generator(domain, retriever, reasoner, llm_budget_s=20.0)
    result = await generator.generate_async(task, group, context)   # loop never stalls
"""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable
from typing import Any, TypeVar

from ltlswarm.planners.subtasks.domain_model import Domain
from ltlswarm.planners.subtasks.generator import SchemeGenerator
from ltlswarm.planners.subtasks.llm_protocol import ChatModel, LlmBackendError
from ltlswarm.planners.subtasks.offline import OfflineReasoner
from ltlswarm.planners.subtasks.retrieval import Retriever

T = TypeVar("T")


async def run_in_thread(fn: Callable[..., Any], *args: Any) -> Any:
    """Run a CPU-heavy call (embedding) in a worker thread, off the event loop."""
    return await asyncio.to_thread(fn, *args)


async def within(awaitable: Awaitable[T], seconds: float | None, what: str) -> T:
    """Await `awaitable`, giving up after `seconds` with LlmBackendError (None: no limit)."""
    if seconds is None:
        return await awaitable
    try:
        return await asyncio.wait_for(awaitable, seconds)
    except TimeoutError as exc:
        raise LlmBackendError(f"{what} exceeded its budget of {seconds:g} s") from exc


def scheme_generator(domain: Domain, retriever: Retriever | None = None,
                     reasoner: ChatModel | OfflineReasoner | None = None,
                     **options: Any) -> SchemeGenerator:
    """A `SchemeGenerator` for an event loop: retrieval in a worker thread, the LLM path
    bounded by `llm_budget_s`. `options` are the generator's (top_k, max_repairs, ...)."""
    return SchemeGenerator(domain, retriever, reasoner, offload=run_in_thread, within=within,
                           **options)
