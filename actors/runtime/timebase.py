"""Where actors read the time: the wall clock, or the virtual clock of a lockstep loop.

Every actor, the supervisor and the outbox read time through `wall_time()` (seconds since
the epoch: a deployment's processes share one `SimClock` through it) and `monotonic()`
(ages and periods). On an ordinary asyncio loop they are `time.time()` and
`time.monotonic()`. On a `VirtualTimeLoop` both are the loop's virtual time:

- the loop's clock stands still while anything is ready to run, while a worker thread
  started through the loop (`asyncio.to_thread`, `run_in_executor`: CP-SAT, the tree
  search, SQLite writes) has not finished, and while a socket has data;
- inside `holding_time()` (a job that waits on the network: an LLM's HTTP reply) the
  clock runs at the wall clock's pace, so the reply is waited for and its timeouts are
  real seconds;
- otherwise, when every task waits only for a timer, the clock jumps to the earliest one.

So a whole mission on the in-memory bus (`actors.runtime.memory`) is a discrete-event
simulation: it runs as fast as the CPUs allow, and the same seed gives the same sequence
of events whatever else loads the machine (a solver's wall-time limit is the one thing
left that depends on the machine: CP-SAT may stop at a different plan). Timers, sleeps and
`asyncio.wait_for` all follow the virtual clock; nothing waits in real time except for
threads. Tests run on it through the `virtual_time` marker (tests/conftest.py).
"""

from __future__ import annotations

import asyncio
import selectors
import time
from collections.abc import Callable, Coroutine, Iterator
from concurrent.futures import Executor
from contextlib import contextmanager
from typing import Any, TypeVar

T = TypeVar("T")
# Virtual time 0 is this Unix time, so wall_time() keeps the epoch scale (SimClock, logs).
VIRTUAL_EPOCH = 1_800_000_000.0


def _virtual_loop() -> VirtualTimeLoop | None:
    try:
        loop = asyncio.get_running_loop()
    except RuntimeError:
        return None
    return loop if isinstance(loop, VirtualTimeLoop) else None


def wall_time() -> float:
    """Seconds since the epoch: real, or the virtual loop's (from `VIRTUAL_EPOCH`)."""
    loop = _virtual_loop()
    return time.time() if loop is None else VIRTUAL_EPOCH + loop.time()


def monotonic() -> float:
    """A monotonic clock in seconds: real, or the virtual loop's."""
    loop = _virtual_loop()
    return time.monotonic() if loop is None else loop.time()


class _LockstepSelector:
    """Wraps the loop's selector: waits in real time only for threads and sockets, and
    otherwise moves the virtual clock to the next timer."""

    def __init__(self, loop: VirtualTimeLoop, real: selectors.BaseSelector) -> None:
        self._loop, self._real = loop, real

    def __getattr__(self, name: str) -> Any:
        return getattr(self._real, name)

    def select(self, timeout: float | None = None) -> list[tuple[Any, int]]:
        ready = self._real.select(0)
        if ready or timeout == 0:
            return ready
        if self._loop.threads_running:
            # a worker thread will wake the loop (its result comes through the self-pipe)
            return self._real.select(None)
        if self._loop.held:  # waiting on the network: time passes as it does outside
            started = time.monotonic()
            ready = self._real.select(timeout)
            self._loop.advance(time.monotonic() - started)
            return ready
        if timeout is None:
            return self._real.select(None)
        self._loop.advance(timeout)
        return []


class VirtualTimeLoop(asyncio.SelectorEventLoop):
    """An event loop on virtual time (see the module docstring)."""

    def __init__(self) -> None:
        real = selectors.DefaultSelector()
        super().__init__(real)
        self._now = 0.0
        self.threads_running = 0  # executor jobs submitted and not yet finished
        self.held = 0  # holding_time() blocks open
        self._selector = _LockstepSelector(self, real)

    def time(self) -> float:
        return self._now

    def advance(self, seconds: float) -> None:
        """Move the virtual clock forward (only the selector does, when all wait)."""
        if seconds > 0:
            self._now += seconds

    def run_in_executor(  # type: ignore[override]
        self, executor: Executor | None, func: Callable[..., T], *args: Any
    ) -> asyncio.Future[T]:
        future = super().run_in_executor(executor, func, *args)
        self.threads_running += 1

        def finished(_: asyncio.Future[T]) -> None:
            self.threads_running -= 1

        future.add_done_callback(finished)
        return future


@contextmanager
def holding_time() -> Iterator[None]:
    """On a lockstep loop, let time pass at the wall clock's pace meanwhile (see the
    module docstring); elsewhere nothing."""
    loop = _virtual_loop()
    if loop is None:
        yield
        return
    loop.held += 1
    try:
        yield
    finally:
        loop.held -= 1


def run_virtual(main: Coroutine[Any, Any, T]) -> T:
    """`asyncio.run(main)` on a fresh `VirtualTimeLoop`."""
    with asyncio.Runner(loop_factory=VirtualTimeLoop) as runner:
        return runner.run(main)
