"""Fault scheduling shared by the one-process demo and the deployment (`apply_faults`)."""

from __future__ import annotations

import asyncio
import time

from ltlswarm.actors.deploy.faults import BUSY_WAIT_S, NOBODY_BUSY, apply_faults, sleep_until


class WallClock:
    """Simulated time = wall seconds since the start, times `speedup`."""

    def __init__(self, speedup: float = 1.0) -> None:
        self.start, self.speedup = time.time(), speedup

    def wall_at(self, at: float) -> float:
        return self.start + at / self.speedup

    def now(self, wall: float) -> float:
        return (wall - self.start) * self.speedup


def _action(detail: str, applied: list[str]):
    async def act() -> str:
        applied.append(detail)
        return detail

    return act


async def _broken() -> str:
    raise RuntimeError("no such robot")


async def test_faults_apply_in_time_and_what_they_did_is_recorded() -> None:
    """Each fault runs at its time; a raising one is recorded as could-not-apply, an empty
    detail (another process applied it) is not recorded, and a set stop ends the schedule."""
    clock, stop, applied = WallClock(), asyncio.Event(), []
    recorded: list[tuple[str, float, str]] = []
    schedule = [
        (0.0, "first", _action("did one", applied)),
        (0.05, "broken", _broken),
        (0.1, "elsewhere", _action("", applied)),
        (0.15, "last", _action("did last", applied)),
        (30.0, "never", _action("too late", applied)),
    ]

    async def stop_soon() -> None:
        await asyncio.sleep(0.4)
        stop.set()

    started = time.monotonic()
    await asyncio.gather(
        apply_faults(schedule, clock, stop, lambda *row: recorded.append(row)), stop_soon())
    assert time.monotonic() - started < 5.0
    assert applied == ["did one", "", "did last"]
    assert recorded == [("first", 0.0, "did one"),
                        ("broken", 0.05, "could not apply: RuntimeError('no such robot')"),
                        ("last", 0.15, "did last")]


async def test_sleep_until_says_whether_it_was_stopped() -> None:
    """False once the time is reached (also for a past time); True when stopped first."""
    clock, stop = WallClock(), asyncio.Event()
    assert await sleep_until(clock, -5.0, stop) is False
    assert await sleep_until(clock, 0.05, stop) is False
    stop.set()
    assert await sleep_until(clock, 60.0, stop) is True


async def test_a_busy_robot_kill_looks_again_until_one_is_busy() -> None:
    """Nobody busy at the fault's time: it looks again (every 5 simulated s) and stops the
    first robot that became busy; nobody busy all along: it gives up after the window and
    says over which span it looked."""
    clock, stop = WallClock(speedup=2000.0), asyncio.Event()
    answers = [NOBODY_BUSY, NOBODY_BUSY, "stopped g1_uav1 during t.s1"]

    async def busy_later() -> str:
        return answers.pop(0)

    async def never_busy() -> str:
        return NOBODY_BUSY

    recorded: list[tuple[str, float, str]] = []
    schedule = [(10.0, "kill_busy_robot", busy_later), (20.0, "kill_busy_robot", never_busy)]
    await apply_faults(schedule, clock, stop, lambda *row: recorded.append(row))
    assert recorded[0] == ("kill_busy_robot", 10.0, "stopped g1_uav1 during t.s1")
    assert answers == []
    name, at, detail = recorded[1]
    assert (name, at) == ("kill_busy_robot", 20.0) and detail.startswith(NOBODY_BUSY + " from 20")
    assert float(detail.split(" to ")[1].split()[0]) >= 20.0 + BUSY_WAIT_S
