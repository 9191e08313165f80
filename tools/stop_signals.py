"""SIGINT/SIGTERM as an orderly stop for the long-running commands (one implementation)."""

from __future__ import annotations

import asyncio
import signal
from collections.abc import Callable


def install_stop_signals(stop: asyncio.Event) -> Callable[[], None]:
    """SIGINT and SIGTERM set `stop` (orderly shutdown); returns the function that undoes it."""
    loop = asyncio.get_running_loop()
    signals = (signal.SIGINT, signal.SIGTERM)
    for signum in signals:
        loop.add_signal_handler(signum, stop.set)

    def remove() -> None:
        for signum in signals:
            loop.remove_signal_handler(signum)

    return remove


async def until_stop_signal() -> None:
    """Return once SIGINT or SIGTERM arrives (the handlers are removed again)."""
    stop = asyncio.Event()
    remove = install_stop_signals(stop)
    try:
        await stop.wait()
    finally:
        remove()
