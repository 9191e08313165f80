"""The vocabulary of the sans-IO cores (cloud, edge): what they ask for, and their processes.

A core (`planners.cloud.core.CloudCore`, `planners.edge.core.EdgeCore`) never does I/O. Its
shell (an actor) calls `core.handle(event, now)` with each input — a decoded message, a
tick, a liveliness change, a timer — and carries out the effects it returns, in order:

- `Publish(key, message)`: put once; `Send(key, message, to)`: the reliable channel to `to`;
- `Later(delay_s, event)`: hand `event` back to `handle` after `delay_s` simulated seconds;
- `Job(job_id, compute)`: run `compute.work(*compute.args)` off the event loop (a worker
  thread, or awaited when `compute.awaitable`), time it as module `compute.module`, and
  hand the result back with `core.job_done(job_id, result, error, now)`;
- `Log(level, event, fields)`: a structured log line; and, per core, a few more (the
  cloud's store writes).

Long decisions are written as processes: generator functions that `yield` what they wait
for — a `Compute` (its result comes back as the value of the yield) or an `Await(key)` (a
wake-up the core itself gives, e.g. an operator's answer) — and otherwise emit effects.
`Core.start(process)` runs one until it waits; the core resumes it when its job or its
wake-up arrives. A process that raises is logged and counted (`failures`), never fatal:
one bad input must not take an actor down. Nothing here reads a clock: times come in
`now`, and module timings of inline work go through an injected `stopwatch`.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable, Generator, Hashable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Literal

from ltlswarm.protocols.mission import ModuleTiming
from ltlswarm.protocols.schema import Message

LogLevel = Literal["debug", "info", "warning", "error"]


@dataclass(frozen=True)
class Publish:
    """Put `message` on `key` once."""

    key: str
    message: Message


@dataclass(frozen=True)
class Send:
    """Put `message` on `key` over the reliable channel to actor `to`."""

    key: str
    message: Message
    to: str


@dataclass(frozen=True)
class Later:
    """Give `event` back to the core after `delay_s` simulated seconds."""

    delay_s: float
    event: Any


@dataclass(frozen=True)
class Log:
    """One structured log line."""

    level: LogLevel
    event: str
    fields: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Compute:
    """Work for a worker thread (or an awaitable): `work(*args)` over immutable arguments."""

    module: str  # the table-S4 module it counts as (task_reasoning, subtask_assignment, ...)
    trigger: str  # what woke the module
    work: Callable[..., Any]
    args: tuple[Any, ...] = ()
    awaitable: bool = False  # work(*args) returns an awaitable (async I/O, e.g. an LLM)


@dataclass(frozen=True)
class Job:
    """Effect: run `compute`, then call `core.job_done(job_id, ...)`."""

    job_id: int
    compute: Compute


@dataclass(frozen=True)
class Await:
    """What a process waits for when the core itself will wake it (`Core.wake(key, value)`)."""

    key: Hashable


@dataclass(frozen=True)
class Received:
    """Input: a decoded, validated message that arrived on `key`."""

    key: str
    message: Message


@dataclass(frozen=True)
class Liveliness:
    """Input: a liveliness token appeared (`alive`) or vanished."""

    key: str
    alive: bool


Effect = Publish | Send | Later | Log | Job | Any
Process = Generator[Compute | Await, Any, Any]


class Core:
    """Base of the cores: the effect list, the process scheduler, module timings."""

    def __init__(self, actor_id: str, *, stopwatch: Callable[[], float] = time.perf_counter):
        self.actor_id = actor_id
        self.now = 0.0
        self.failures = 0  # inputs or processes whose handling raised
        self.module_counts: dict[str, int] = {}
        self._stopwatch = stopwatch
        self._effects: list[Effect] = []
        self._next_job = 0
        self._jobs: dict[int, tuple[Process, str]] = {}
        self._waits: dict[Hashable, list[tuple[Process, str]]] = {}

    def handle(self, event: Any, now: float) -> list[Effect]:
        """Take one input at simulated time `now`; return what to do, in order."""
        raise NotImplementedError

    # effects
    def emit(self, effect: Effect) -> None:
        """Queue one effect for the shell."""
        self._effects.append(effect)

    def publish(self, key: str, message: Message) -> None:
        """Queue a plain put."""
        self._effects.append(Publish(key, message))

    def send(self, key: str, message: Message, to: str) -> None:
        """Queue a reliable send to actor `to`."""
        self._effects.append(Send(key, message, to))

    def later(self, delay_s: float, event: Any) -> None:
        """Have `event` handed back after `delay_s` simulated seconds."""
        self._effects.append(Later(max(0.0, delay_s), event))

    def log(self, level: LogLevel, event: str, **fields: Any) -> None:
        """Queue a log line."""
        self._effects.append(Log(level, event, fields))

    def take_effects(self) -> list[Effect]:
        """The effects queued since the last call (the shell carries them out in order)."""
        out, self._effects = self._effects, []
        return out

    # module timings (table S4)
    def timing(self, module: str, trigger: str, seconds: float) -> None:
        """Count one invocation of `module` and publish its ModuleTiming."""
        self.module_counts[module] = self.module_counts.get(module, 0) + 1
        self.publish_timing(ModuleTiming(actor_id=self.actor_id, module=module,
                                         duration_s=max(0.0, seconds),
                                         time=max(0.0, self.now), trigger=trigger))

    def publish_timing(self, timing: ModuleTiming) -> None:
        """Where a module timing goes (the cores override it with their metrics key)."""

    def stopwatch(self) -> float:
        """The injected stopwatch's reading (for timing inline work by hand)."""
        return self._stopwatch()

    @contextmanager
    def timed(self, module: str, trigger: str) -> Iterator[None]:
        """`with core.timed("context_analysis", "observation"): ...` for inline work."""
        started = self._stopwatch()
        try:
            yield
        finally:
            self.timing(module, trigger, self._stopwatch() - started)

    # processes
    def start(self, process: Process, what: str) -> None:
        """Run `process` until it waits (or ends)."""
        self._advance(process, what, None, None)

    def job_done(self, job_id: int, result: Any, error: BaseException | None,
                 now: float) -> list[Effect]:
        """A job finished: resume its process; returns the effects that caused."""
        self.now = max(self.now, now)
        entry = self._jobs.pop(job_id, None)
        if entry is not None:
            self._advance(entry[0], entry[1], result, error)
        return self.take_effects()

    def wake(self, key: Hashable, value: Any = None) -> None:
        """Resume every process waiting on `key` with `value`."""
        for process, what in self._waits.pop(key, []):
            self._advance(process, what, value, None)

    def waiting(self, key: Hashable) -> bool:
        """True while some process waits on `key`."""
        return bool(self._waits.get(key))

    def guarded(self, what: str, work: Callable[[], None]) -> None:
        """Run `work()`; an exception is logged and counted instead of raised."""
        try:
            work()
        except Exception as error:
            self._failed(what, error)

    def _advance(self, process: Process, what: str, value: Any,
                 error: BaseException | None) -> None:
        try:
            wanted = process.throw(error) if error is not None else process.send(value)
        except StopIteration:
            return
        except Exception as exc:
            self._failed(what, exc)
            return
        if isinstance(wanted, Compute):
            self._next_job += 1
            self._jobs[self._next_job] = (process, what)
            self.emit(Job(self._next_job, wanted))
        elif isinstance(wanted, Await):
            self._waits.setdefault(wanted.key, []).append((process, what))
        else:
            self._failed(what, TypeError(f"a process yielded {wanted!r}"))

    def _failed(self, what: str, error: BaseException) -> None:
        self.failures += 1
        where = "".join(traceback.format_exception(error))  # the bug's location, not only its name
        self.log("error", "core.failed", work=what, error=repr(error)[:500],
                 traceback=where[-4000:])
