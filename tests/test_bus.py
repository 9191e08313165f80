"""The Zenoh adapter over two real sessions on loopback: pub/sub, get/queryable, liveliness."""

from __future__ import annotations

import argparse
import asyncio

import pytest

from ltlswarm.actors.runtime.bus import ZenohBus, zenoh_config
from ltlswarm.actors.runtime.bus_types import Bus, BusQuery, BusSample, loopback_peer
from ltlswarm.protocols import Ping, Pong, decode, encode
from ltlswarm.tools.zenoh_args import add_zenoh_arguments, parse_cfg, settings_from_args

from helpers.zenoh_ports import free_port

pytestmark = [pytest.mark.zenoh, pytest.mark.timeout(60)]


async def _pair() -> tuple[Bus, Bus]:
    port = free_port()
    first = await ZenohBus.open(loopback_peer(listen_port=port))
    second = await ZenohBus.open(loopback_peer(connect_ports=[port]))
    await asyncio.sleep(0.3)  # let the link come up
    return first, second


async def _until(predicate, timeout: float = 5.0) -> None:
    deadline = asyncio.get_running_loop().time() + timeout
    while not predicate():
        if asyncio.get_running_loop().time() > deadline:
            raise AssertionError("condition not met in time")
        await asyncio.sleep(0.02)


async def test_pub_sub_across_sessions_runs_handlers_on_the_loop() -> None:
    """A put on one session reaches the other's subscriber, on the event loop thread."""
    first, second = await _pair()
    loop_thread = asyncio.get_running_loop()
    received: list[BusSample] = []
    on_loop: list[bool] = []

    def handler(sample: BusSample) -> None:
        on_loop.append(asyncio.get_running_loop() is loop_thread)
        received.append(sample)

    try:
        second.subscribe("test/bus/**", handler)
        await asyncio.sleep(0.2)
        for nonce in range(5):
            first.put(f"test/bus/{nonce}", encode(Ping(nonce=nonce)))
        await _until(lambda: len(received) == 5)
        assert [decode(s.payload, Ping).nonce for s in received] == [0, 1, 2, 3, 4]
        assert all(s.encoding == "application/msgpack" for s in received)
        assert all(on_loop)
    finally:
        await first.close()
        await second.close()


async def test_get_and_queryable_across_sessions() -> None:
    """A get on one session is answered by the other's queryable, also when answered later."""
    first, second = await _pair()

    def answer(query: BusQuery) -> None:
        ping = decode(query.payload or b"", Ping)
        # answer asynchronously, as an actor does from its inbox
        asyncio.get_running_loop().call_later(
            0.05, query.reply, encode(Pong(nonce=ping.nonce, responder="second"))
        )

    try:
        second.queryable("test/rpc/second", answer)
        await asyncio.sleep(0.2)
        replies = await first.get("test/rpc/second", encode(Ping(nonce=42)), timeout=2.0)
        assert len(replies) == 1 and replies[0].ok
        assert decode(replies[0].payload) == Pong(nonce=42, responder="second")
        assert replies[0].key == "test/rpc/second"
        assert await first.get("test/rpc/nobody", encode(Ping(nonce=1)), timeout=0.5) == []
    finally:
        await first.close()
        await second.close()


async def test_error_replies_are_reported_as_not_ok() -> None:
    """reply_error reaches the asker as a reply with ok=False."""
    first, second = await _pair()
    try:
        second.queryable("test/err", lambda q: q.reply_error(b"nope"))
        await asyncio.sleep(0.2)
        replies = await first.get("test/err", timeout=2.0)
        assert [(r.ok, r.payload) for r in replies] == [(False, b"nope")]
    finally:
        await first.close()
        await second.close()


async def test_liveliness_appears_and_vanishes_with_the_session() -> None:
    """A token of one session is seen alive by the other, and gone when that session closes."""
    first, second = await _pair()
    changes: list[tuple[str, bool]] = []
    try:
        first.subscribe_liveliness("test/alive/**", lambda key, alive: changes.append((key, alive)))
        second.declare_token("test/alive/robot/r1")
        await _until(lambda: ("test/alive/robot/r1", True) in changes)
        assert await first.alive_tokens("test/alive/**") == ["test/alive/robot/r1"]
        await second.close()
        await _until(lambda: ("test/alive/robot/r1", False) in changes)
        assert await first.alive_tokens("test/alive/**", timeout=0.5) == []
    finally:
        await first.close()
        await second.close()


async def test_closed_bus_refuses_puts_and_drops_late_samples() -> None:
    """After close, put raises and nothing is delivered; close is idempotent."""
    first, second = await _pair()
    got: list[BusSample] = []
    second.subscribe("test/late", got.append)
    await second.close()
    first.put("test/late", encode(Ping(nonce=1)))
    await asyncio.sleep(0.2)
    assert got == []
    await second.close()
    await first.close()
    with pytest.raises(RuntimeError):
        first.put("test/late", b"")


def test_option_chain_builds_settings_in_order(capsys: pytest.CaptureFixture[str]) -> None:
    """--mode/--connect/--listen/--config/--cfg parse into settings; --cfg is applied last."""
    parser = argparse.ArgumentParser()
    add_zenoh_arguments(parser, default_mode="client", default_connect=("tcp/127.0.0.1:7447",))
    args = parser.parse_args(
        ["--cfg", "scouting/gossip/enabled:false", "--listen", "tcp/127.0.0.1:9000"]
    )
    settings = settings_from_args(args)
    assert settings.mode == "client"
    assert settings.connect == ("tcp/127.0.0.1:7447",)
    assert settings.listen == ("tcp/127.0.0.1:9000",)
    assert settings.cfg == (("scouting/gossip/enabled", "false"),)
    config = zenoh_config(settings)
    assert config.get_json("scouting/gossip/enabled") == "false"
    assert config.get_json("scouting/multicast/enabled") == "false"
    assert config.get_json("mode") == '"client"'
    with pytest.raises(ValueError, match="KEY:VALUE"):
        parse_cfg(["novalue"])
    with pytest.raises(SystemExit) as refused:  # argparse refuses it too: exit 2, reason
        parser.parse_args(["--cfg", "novalue"])
    assert refused.value.code == 2
    assert "KEY:VALUE" in capsys.readouterr().err


async def test_close_ends_gets_in_flight() -> None:
    """A get waiting on a slow queryable returns at once when its bus closes."""
    first, second = await _pair()
    second.queryable("test/slow", lambda q: None)  # never answers
    await asyncio.sleep(0.2)
    pending = asyncio.ensure_future(first.get("test/slow", timeout=30.0))
    await asyncio.sleep(0.2)
    await first.close()
    assert await asyncio.wait_for(pending, 3.0) == []
    await second.close()


async def test_a_taken_listen_port_is_a_clear_error() -> None:
    """Another process holds the port: BusOpenError naming the endpoint, not a traceback."""
    import socket

    from ltlswarm.actors.runtime.bus import BusOpenError

    holder = socket.socket()
    holder.bind(("127.0.0.1", 0))
    holder.listen(1)
    port = holder.getsockname()[1]
    try:
        with pytest.raises(BusOpenError, match=f"tcp/127.0.0.1:{port}"):
            await ZenohBus.open(loopback_peer(listen_port=port))
    finally:
        holder.close()
