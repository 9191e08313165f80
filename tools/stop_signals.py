"""SIGINT/SIGTERM as an orderly stop for the long-running commands (one implementation).

Asyncio commands use `install_stop_signals` / `until_stop_signal`; the synchronous
supervisors of child processes (`deploy`) use `record_stop_signals`.
"""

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


def record_stop_signals() -> tuple[list[int], Callable[[], None]]:
    """Record SIGINT/SIGTERM in the returned list instead of stopping at once (for loops that
    poll it and then stop their children); the function returned restores the old handlers."""
    received: list[int] = []

    def on_signal(signum: int, _frame: object) -> None:
        received.append(signum)

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}

    def restore() -> None:
        for signum, handler in previous.items():
            signal.signal(signum, handler)

    return received, restore
