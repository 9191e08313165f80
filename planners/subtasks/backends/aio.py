"""Event-loop helpers for the async generation path (the only asyncio in planners/)."""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable
from typing import Any, TypeVar

from ltlswarm.planners.subtasks.llm_protocol import LlmBackendError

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
