"""Only the active command steers a vehicle: a superseded goto stops commanding it, even when
its cancellation coincided with a reply (Python 3.11's asyncio.wait_for loses that cancel)."""

from __future__ import annotations

import asyncio

import pytest

from ltlswarm.drivers.base import OutcomeStatus, Site, wait_for
from ltlswarm.drivers.quadruped.driver import QuadrupedDriver
from ltlswarm.drivers.quadruped.server import QuadrupedServer
from ltlswarm.drivers.sitl.server import SitlServer

from helpers.sitl import connected

pytestmark = pytest.mark.wall_clock  # real-time timeouts (tests/conftest.py)


async def test_wait_for_raises_a_cancel_that_came_with_the_result() -> None:
    """The awaited future completes in the same loop iteration as the caller's cancel():
    the caller is still cancelled (the result is not returned)."""
    future: asyncio.Future[int] = asyncio.get_running_loop().create_future()
    waiter = asyncio.ensure_future(wait_for(future, 5.0))
    await asyncio.sleep(0)  # the waiter now waits on the future
    future.set_result(1)
    waiter.cancel()
    with pytest.raises(asyncio.CancelledError):
        await waiter


async def test_wait_for_returns_results_and_times_out_as_usual() -> None:
    """Without a cancel it is asyncio.wait_for: the result, or TimeoutError."""
    future: asyncio.Future[int] = asyncio.get_running_loop().create_future()
    asyncio.get_running_loop().call_later(0.01, future.set_result, 7)
    assert await wait_for(future, 1.0) == 7
    with pytest.raises(TimeoutError):
        await wait_for(asyncio.get_running_loop().create_future(), 0.01)


async def test_mavlink_goto_body_that_is_not_the_active_command_sends_nothing(
        copter: SitlServer) -> None:
    """A goto body running outside (or after) its turn as the active command returns
    CANCELLED without sending a single position target."""
    driver = await connected(copter)
    assert (await driver.goto(Site(0.0, 0.0, 10.0))).ok
    sent: list[Site] = []
    send = driver._send_site_target

    def recording(site: Site, height: float) -> None:
        sent.append(site)
        send(site, height)

    driver._send_site_target = recording  # type: ignore[method-assign]
    stray = await asyncio.ensure_future(driver._goto(Site(300.0, 0.0, 10.0), None, 1.0))
    assert stray.status is OutcomeStatus.CANCELLED and sent == []
    assert (await driver.goto(Site(5.0, 0.0, 10.0))).ok and sent  # the active one does
    await driver.close()


async def test_quadruped_goto_body_that_is_not_the_active_command_sends_no_move(
        quadruped: QuadrupedServer) -> None:
    """Likewise over the bridge: no move request from a body that is not the active command."""
    driver = QuadrupedDriver("dog", port=quadruped.port, time_scale=quadruped.speedup)
    assert (await driver.connect()).ok
    stray = await asyncio.ensure_future(driver._goto(Site(30.0, 0.0), 2.0, 1.0))
    assert stray.status is OutcomeStatus.CANCELLED
    assert quadruped.robot.command == (0.0, 0.0, 0.0)
    await driver.close()
