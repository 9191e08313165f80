"""SIGINT/SIGTERM as an orderly stop for the long-running commands (one implementation).

Asyncio commands use `install_stop_signals` / `until_stop_signal`; the synchronous
supervisors of child processes (`deploy`) use `record_stop_signals`; their children call
`die_with_parent_if_asked` (from `ltlswarm.tools.cli`) as they start.
"""

from __future__ import annotations

import asyncio
import ctypes
import os
import signal
from collections.abc import Callable

PARENT_PID_ENV = "LTLSWARM_PARENT_PID"  # set by deploy for its children
_PR_SET_PDEATHSIG = 1


def die_with_parent_if_asked() -> None:
    """A child of `deploy` (PARENT_PID_ENV set) asks the kernel for SIGTERM when deploy
    dies, and stops at once if deploy is already gone. Done by the child as it starts:
    deploy has threads (numpy's, zenoh's), and a `preexec_fn` could deadlock its fork."""
    parent = os.environ.pop(PARENT_PID_ENV, None)
    if parent is None:
        return
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
    except OSError:
        return
    libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != int(parent):  # deploy died before we could ask
        os.kill(os.getpid(), signal.SIGTERM)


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
