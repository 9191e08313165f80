"""The in-memory bus and the lockstep loop: Zenoh's semantics without Zenoh, time unwaited."""

from __future__ import annotations

import asyncio
import time

import pytest

from ltlswarm.actors.runtime.actor import Actor
from ltlswarm.actors.runtime.memory import MemoryNetwork, matches
from ltlswarm.actors.runtime.supervisor import Supervisor
from ltlswarm.actors.runtime.timebase import VirtualTimeLoop, monotonic, wall_time
from ltlswarm.protocols.keys import KeySpace
from ltlswarm.protocols.telemetry import Ping, Pong

pytestmark = pytest.mark.virtual_time


@pytest.mark.parametrize(
    ("expr", "key", "expected"),
    [
        ("a/b", "a/b", True),
        ("a/*", "a/b", True),
        ("a/*", "a/b/c", False),
        ("a/**", "a", True),
        ("a/**", "a/b/c", True),
        ("a/**/d", "a/d", True),
        ("a/**/d", "a/b/c/d", True),
        ("a/*/d", "a/b/c/d", False),
        ("*/b", "a/c", False),
    ],
)
def test_key_expressions_match_like_zenoh(expr: str, key: str, expected: bool) -> None:
    """`*` is one chunk, `**` any number of chunks (zero included)."""
    assert matches(expr, key) is expected


async def test_the_clock_jumps_to_the_next_timer() -> None:
    """An hour of sleeps takes no wall time; virtual time and wall_time() move together."""
    assert isinstance(asyncio.get_running_loop(), VirtualTimeLoop)
    started_wall, started = time.monotonic(), monotonic()
    epoch = wall_time()
    await asyncio.sleep(3600.0)
    assert monotonic() - started == pytest.approx(3600.0)
    assert wall_time() - epoch == pytest.approx(3600.0)
    assert time.monotonic() - started_wall < 5.0


async def test_time_stands_still_while_a_worker_thread_runs() -> None:
    """A job in a worker thread takes no virtual time, and no timer fires meanwhile."""
    fired: list[float] = []

    async def timer() -> None:
        await asyncio.sleep(0.01)
        fired.append(monotonic())

    started = monotonic()
    ticking = asyncio.ensure_future(timer())
    await asyncio.to_thread(time.sleep, 0.2)
    assert monotonic() == started and not fired
    await ticking
    assert fired == [pytest.approx(started + 0.01)]


async def test_puts_reach_matching_subscribers_after_the_put_returns() -> None:
    """Delivery is asynchronous and ordered; a closed session's tokens vanish for the others."""
    network = MemoryNetwork()
    left, right = network.session(), network.session()
    seen: list[tuple[str, bytes]] = []
    right.subscribe("k/*", lambda s: seen.append((s.key, s.payload)))
    left.put("k/1", b"a")
    left.put("x/1", b"ignored")
    left.put("k/2", b"b")
    assert seen == []  # not yet: handlers run on the loop
    await asyncio.sleep(0)
    assert seen == [("k/1", b"a"), ("k/2", b"b")]
    changes: list[tuple[str, bool]] = []
    left.declare_token("alive/robot/r1")
    right.subscribe_liveliness("alive/**", lambda k, a: changes.append((k, a)))
    await asyncio.sleep(0)
    assert changes == [("alive/robot/r1", True)]
    assert await right.alive_tokens("alive/*/*") == ["alive/robot/r1"]
    await left.close()
    await asyncio.sleep(0)
    assert changes[-1] == ("alive/robot/r1", False)
    await right.close()


class _Echo(Actor):
    role = "tool"


async def test_actors_request_and_reply_on_the_memory_bus() -> None:
    """An actor's rpc queryable answers a Ping from another session; a get with nobody
    there ends at once with no reply."""
    network = MemoryNetwork()
    keys = KeySpace("mem")
    bus = network.session()
    supervisor = Supervisor(bus, keys)
    supervisor.start("echo", lambda: _Echo("echo", keys=keys))
    asker = _Echo("asker", keys=keys)
    other = network.session()
    running = asyncio.ensure_future(asker.run(other))
    await asyncio.sleep(0.1)
    reply = await asker.request(keys.rpc("echo"), Ping(nonce=5, sent_at=0.0), expect=Pong)
    assert reply.nonce == 5 and reply.responder == "echo"
    assert await other.get(keys.rpc("nobody"), b"") == []
    await asker.stop()
    await running
    await supervisor.stop_all()
    await bus.close()
    await other.close()


async def test_time_passes_at_the_wall_clocks_pace_while_held() -> None:
    """Inside holding_time (a job waiting on the network) a timer fires after its real
    delay, not at once, and virtual time has moved on by about that much."""
    from ltlswarm.actors.runtime.timebase import holding_time

    started_wall, started = time.monotonic(), monotonic()
    with holding_time():
        await asyncio.sleep(0.3)
    assert time.monotonic() - started_wall >= 0.25
    assert monotonic() - started == pytest.approx(0.3, abs=0.05)
