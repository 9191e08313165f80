"""The async Driver interface every robot actor talks to, with its state and outcomes.

A driver owns one vehicle link. It hides protocol details, timeouts and retries; the
robot actor sees only `Outcome`s and a stream of `VehicleState`s, plus a failure signal
(`failed` event, `failure_reason`, `on_failure` callbacks) raised when the link is lost
or the vehicle reports itself failed. Every command after a failure returns at once
with `OutcomeStatus.LINK_LOST` (or `FAILED`), never hangs.

Frames: positions are metres in the shared world frame, local ENU (x east, y north,
z up) around the deployment's geodetic origin (see `ltlswarm.drivers.geo`). Durations given to
`perform` are simulated seconds; a driver with `time_scale` k waits 1/k wall seconds
per simulated second, matching a simulator run with the same speed-up.
"""

from __future__ import annotations

import asyncio
import contextlib
import enum
import math
import time
from abc import ABC, abstractmethod
from collections.abc import AsyncGenerator, AsyncIterator, Callable, Coroutine
from dataclasses import dataclass, field, replace
from typing import Any, cast


class Health(enum.StrEnum):
    """How the vehicle and its link are doing."""

    OK = "ok"
    DEGRADED = "degraded"  # e.g. low battery, sensors unhealthy
    LINK_LOST = "link_lost"
    FAILED = "failed"


class OutcomeStatus(enum.StrEnum):
    """What became of one driver command."""

    SUCCEEDED = "succeeded"
    REFUSED = "refused"  # the driver or vehicle declined (precondition, unknown skill, range)
    FAILED = "failed"  # tried and did not work (no ack after retries, vehicle error)
    TIMEOUT = "timeout"  # did not finish in time
    LINK_LOST = "link_lost"
    CANCELLED = "cancelled"  # superseded by stop() or another command


async def wait_for(awaitable: Any, timeout: float | None) -> Any:
    """`asyncio.wait_for` that never loses a cancellation of the caller.

    On Python 3.11, `asyncio.wait_for` returns the result when the awaited future completes
    in the same loop iteration as the caller's `cancel()`, and the cancel is gone: a command
    superseded at the moment its COMMAND_ACK (or bridge reply) arrived ran on and kept
    steering the vehicle. Here the pending cancellation is raised after all."""
    result = await asyncio.wait_for(awaitable, timeout)
    task = asyncio.current_task()
    if task is not None and task.cancelling():
        raise asyncio.CancelledError
    return result


@dataclass(frozen=True)
class Outcome:
    """The result of one driver command, as the robot actor sees it."""

    status: OutcomeStatus
    """What happened."""
    action: str
    """Which command this answers (goto, hold, stop, or a perform action name)."""
    reason: str = ""
    """Human-readable explanation (always set unless succeeded)."""
    elapsed: float = 0.0
    """Wall-clock seconds the command took."""

    @property
    def ok(self) -> bool:
        """True when the command succeeded."""
        return self.status is OutcomeStatus.SUCCEEDED

    @classmethod
    def success(cls, action: str, elapsed: float = 0.0) -> Outcome:
        return cls(OutcomeStatus.SUCCEEDED, action, "", elapsed)

    @classmethod
    def refused(cls, action: str, reason: str) -> Outcome:
        return cls(OutcomeStatus.REFUSED, action, reason)


@dataclass(frozen=True)
class Site:
    """A place to go in the world frame (ENU metres)."""

    x: float
    """East, metres."""
    y: float
    """North, metres."""
    z: float = 0.0
    """Up, metres above the origin (flight altitude for aircraft; ignored on the ground)."""
    name: str = ""
    """Optional label (task or resource id)."""

    def __post_init__(self) -> None:
        for axis in (self.x, self.y, self.z):
            if not math.isfinite(axis):
                raise ValueError(f"site coordinates must be finite, got {self}")

    def horizontal_distance(self, x: float, y: float) -> float:
        """Ground distance from (x, y) to this site."""
        return math.hypot(self.x - x, self.y - y)

    @classmethod
    def from_value(cls, value: Site | dict[str, Any] | tuple[float, ...] | list[float]) -> Site:
        """Accept a Site, a dict with x/y[/z/name] or a 2- or 3-sequence."""
        if isinstance(value, Site):
            return value
        if isinstance(value, dict):
            return cls(float(value["x"]), float(value["y"]), float(value.get("z", 0.0)),
                       str(value.get("name", "")))
        if isinstance(value, (tuple, list)) and len(value) in (2, 3):
            coords = [float(v) for v in value]
            return cls(coords[0], coords[1], coords[2] if len(coords) == 3 else 0.0)
        raise ValueError(f"cannot read a site from {value!r}")


@dataclass(frozen=True)
class VehicleState:
    """One telemetry snapshot."""

    robot_id: str
    x: float = 0.0
    """East, metres (world frame)."""
    y: float = 0.0
    """North, metres."""
    z: float = 0.0
    """Up, metres."""
    heading_deg: float = 0.0
    """Compass heading, degrees clockwise from north, in [0, 360)."""
    speed: float = 0.0
    """Ground speed, m/s."""
    battery: float | None = None
    """Remaining charge as a fraction in [0, 1]; None when unknown."""
    armed: bool = False
    mode: str = ""
    """Flight mode or gait (GUIDED, AUTO, HOLD, standing, ...)."""
    health: Health = Health.OK
    stamp: float = field(default_factory=time.monotonic)
    """Wall-clock (monotonic) time of the snapshot."""

    def distance_to(self, site: Site) -> float:
        """Ground distance to a site."""
        return site.horizontal_distance(self.x, self.y)


class Driver(ABC):
    """Async interface to one vehicle; see the module docstring for conventions."""

    platform: str = "abstract"
    """Platform kind: copter, rover, quadruped or kinematic."""

    def __init__(self, robot_id: str, time_scale: float = 1.0) -> None:
        if not time_scale > 0 or not math.isfinite(time_scale):
            raise ValueError(f"time_scale must be a positive number, got {time_scale!r}")
        self.robot_id = robot_id
        self.time_scale = float(time_scale)
        self._state = VehicleState(robot_id)
        self._subscribers: list[asyncio.Queue[VehicleState]] = []
        self._failure_callbacks: list[Callable[[Health, str], None]] = []
        self.failed = asyncio.Event()
        self.failure_reason: str | None = None
        self._active: asyncio.Future[Outcome] | None = None

    # -- the interface -------------------------------------------------------
    @abstractmethod
    async def connect(self) -> Outcome:
        """Open the link and bring the vehicle to a commandable state."""

    @abstractmethod
    async def goto(self, site: Site, *, speed: float | None = None,
                   tolerance: float = 1.0, timeout: float | None = None) -> Outcome:
        """Move to `site` and return when within `tolerance` metres (ground distance)."""

    @abstractmethod
    async def hold(self) -> Outcome:
        """Stop moving and keep the current position."""

    @abstractmethod
    async def perform(self, action: str, **args: Any) -> Outcome:
        """Run one platform action (takeoff, wait, actuate, operate, ...)."""

    @abstractmethod
    async def stop(self) -> Outcome:
        """Cancel what is running and halt the vehicle (safe state)."""

    @abstractmethod
    async def close(self) -> None:
        """Release the link. Idempotent."""

    @property
    def actions(self) -> frozenset[str]:
        """The `perform` action names this driver understands."""
        return frozenset()

    # -- state stream ----------------------------------------------------------
    @property
    def state(self) -> VehicleState:
        """The latest state snapshot."""
        return self._state

    async def states(self) -> AsyncIterator[VehicleState]:
        """Yield each new state (oldest dropped when the consumer lags)."""
        queue: asyncio.Queue[VehicleState] = asyncio.Queue(maxsize=32)
        self._subscribers.append(queue)
        try:
            while True:
                yield await queue.get()
        finally:
            self._subscribers.remove(queue)

    async def wait_for_state(self, predicate: Callable[[VehicleState], bool],
                             timeout: float) -> VehicleState | None:
        """The first state (current included) meeting `predicate`, or None on timeout/failure."""
        if predicate(self._state):
            return self._state
        stream = cast(AsyncGenerator[VehicleState, None], self.states())
        try:
            async with asyncio.timeout(timeout):
                async for state in stream:
                    if predicate(state):
                        return state
                    if self.failed.is_set():
                        return None
        except TimeoutError:
            return None
        finally:
            await stream.aclose()
        return None

    def on_failure(self, callback: Callable[[Health, str], None]) -> None:
        """Call `callback(health, reason)` once when the link is lost or the vehicle fails."""
        self._failure_callbacks.append(callback)

    def _publish(self, state: VehicleState) -> None:
        self._state = state
        for queue in self._subscribers:
            if queue.full():
                with contextlib.suppress(asyncio.QueueEmpty):
                    queue.get_nowait()
            queue.put_nowait(state)

    def _signal_failure(self, health: Health, reason: str) -> None:
        if self.failed.is_set():
            return
        self.failure_reason = reason
        self.failed.set()
        self._publish(replace(self._state, health=health, stamp=time.monotonic()))
        for callback in list(self._failure_callbacks):
            callback(health, reason)

    def _failure_outcome(self, action: str) -> Outcome | None:
        """The outcome to return at once when already failed, else None."""
        if not self.failed.is_set():
            return None
        status = (OutcomeStatus.LINK_LOST if self._state.health is Health.LINK_LOST
                  else OutcomeStatus.FAILED)
        return Outcome(status, action, self.failure_reason or "vehicle failed")

    async def _supervised(self, action: str, body: Coroutine[Any, Any, Outcome],
                          timeout: float | None = None) -> Outcome:
        """Run `body` as the one active command: superseding the previous one, ended
        by stop() (CANCELLED), a failure (LINK_LOST/FAILED) or `timeout` (TIMEOUT)."""
        early = self._failure_outcome(action)
        if early is not None:
            body.close()
            return early
        self._cancel_active()
        started = time.monotonic()
        task = asyncio.ensure_future(body)
        self._active = task
        failure = asyncio.ensure_future(self.failed.wait())
        try:
            done, _ = await asyncio.wait({task, failure}, timeout=timeout,
                                         return_when=asyncio.FIRST_COMPLETED)
        except asyncio.CancelledError:
            task.cancel()
            raise
        finally:
            failure.cancel()
        elapsed = time.monotonic() - started
        if task in done:
            if task.cancelled():
                return Outcome(OutcomeStatus.CANCELLED, action, "stopped or superseded", elapsed)
            error = task.exception()
            lost = self._failure_outcome(action)
            if lost is not None and (error is not None or not task.result().ok):
                return replace(lost, elapsed=elapsed)  # it failed because the link went
            if error is not None:
                return Outcome(OutcomeStatus.FAILED, action, f"driver error: {error!r}", elapsed)
            return replace(task.result(), elapsed=elapsed)
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError, Exception):
            await task
        lost = self._failure_outcome(action)
        if lost is not None:
            return replace(lost, elapsed=elapsed)
        return Outcome(OutcomeStatus.TIMEOUT, action,
                       f"did not finish within {timeout:.1f} s", elapsed)

    def _superseded(self) -> bool:
        """True inside a command body that is no longer the active command (stopped or
        replaced): it must not command the vehicle any more."""
        return asyncio.current_task() is not self._active

    def _cancel_active(self) -> None:
        if self._active is not None and not self._active.done():
            self._active.cancel()
        self._active = None

    async def sim_sleep(self, sim_seconds: float) -> None:
        """Sleep `sim_seconds` of simulated time (scaled by time_scale)."""
        await asyncio.sleep(max(0.0, sim_seconds) / self.time_scale)
