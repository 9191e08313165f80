"""Event-loop helpers for the async generation path (the only asyncio in planners/)."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Any


async def run_in_thread(fn: Callable[..., Any], *args: Any) -> Any:
    """Run a CPU-heavy call (embedding) in a worker thread, off the event loop."""
    return await asyncio.to_thread(fn, *args)
