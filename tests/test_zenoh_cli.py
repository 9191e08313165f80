"""Watching traffic: the real `zenoh` CLI (zenoh-cli) decodes our messages through our plug-in,
and `ltlswarm watch` prints the same JSON lines."""

from __future__ import annotations

import asyncio
import json
import signal
import sys
from importlib.metadata import entry_points
from pathlib import Path

import pytest

from ltlswarm.actors.runtime.bus import ZenohBus
from ltlswarm.actors.runtime.bus_types import Bus, loopback_peer
from ltlswarm.protocols import Ping, decode, encode, to_json
from ltlswarm.protocols.samples import sample_messages
from ltlswarm.protocols.zenoh_cli_codec import decode_msgpack

from helpers.zenoh_ports import free_port

ROOT = Path(__file__).resolve().parent.parent
ZENOH_CLI = Path(sys.executable).parent / "zenoh"
pytestmark = [pytest.mark.zenoh, pytest.mark.timeout(90)]


def test_plugin_is_registered_under_the_cli_group() -> None:
    """The msgpack decoder is an entry point of group zenoh_cli.codecs.decoders."""
    found = {e.name: e for e in entry_points(group="zenoh_cli.codecs.decoders")}
    assert found["msgpack"].load() is decode_msgpack


def test_decoder_function_matches_cli_signature() -> None:
    """decoder(key, payload_bytes) -> str: valid messages as JSON, garbage as an invalid record."""
    msg = sample_messages()["dispatch"]
    assert json.loads(decode_msgpack("ltlswarm/x", encode(msg))) == json.loads(to_json(msg))
    assert json.loads(decode_msgpack("k", b"\xc1\xc1"))["type"] == "invalid"


async def _read_lines_while_publishing(process, bus: Bus, key: str, wanted: int) -> list[dict]:
    """Publish a probe until the subscriber prints, then every sample message once."""
    lines: list[dict] = []
    probe = encode(Ping(nonce=-1))
    loop = asyncio.get_running_loop()
    deadline = loop.time() + 30
    first = None
    while first is None:
        assert loop.time() < deadline, "the subscriber never printed"
        bus.put(key + "/probe", probe)
        try:
            first = await asyncio.wait_for(process.stdout.readline(), 0.3)
        except TimeoutError:
            continue
    for tag, msg in sorted(sample_messages().items()):
        bus.put(f"{key}/{tag}", encode(msg))
    bus.put_raw(f"{key}/garbage", b"\x92\xc1")
    while len(lines) < wanted:
        raw = await asyncio.wait_for(process.stdout.readline(), 10)
        assert raw, "subscriber ended early"
        record = json.loads(raw)
        if record.get("type") == "ping" and record.get("nonce") == -1:
            continue  # a late probe
        lines.append(record)
    return lines


async def test_real_zenoh_cli_decodes_our_traffic() -> None:
    """`zenoh subscribe --decoder msgpack` prints each message type as our JSON, garbage too."""
    port = free_port()
    bus = await ZenohBus.open(loopback_peer(listen_port=port))
    process = await asyncio.create_subprocess_exec(
        str(ZENOH_CLI),
        "--connect",
        f"tcp/127.0.0.1:{port}",
        "--cfg",
        "scouting/multicast/enabled:false",
        "subscribe",
        "-k",
        "ltlswarm/**",
        "--decoder",
        "msgpack",
        stdout=asyncio.subprocess.PIPE,
        stderr=asyncio.subprocess.PIPE,
        cwd=ROOT,
    )
    samples = sample_messages()
    try:
        lines = await _read_lines_while_publishing(
            process, bus, "ltlswarm/clitest", len(samples) + 1
        )
    finally:
        process.send_signal(signal.SIGINT)
        await asyncio.wait_for(process.wait(), 10)
        await bus.close()
    expected = [json.loads(to_json(msg)) for _, msg in sorted(samples.items())]
    assert lines[:-1] == expected
    assert lines[-1]["type"] == "invalid" and lines[-1]["field"] == "payload"


async def test_ltlswarm_watch_prints_one_json_line_per_message() -> None:
    """`ltlswarm watch KEYEXPR` prints key + decoded message per line, and stops after --count."""
    port = free_port()
    bus = await ZenohBus.open(loopback_peer(listen_port=port))
    samples = sample_messages()
    process = await asyncio.create_subprocess_exec(
        sys.executable,
        "-m",
        "ltlswarm.tools.cli",
        "watch",
        "ltlswarm/watchtest/**",
        "--mode",
        "peer",
        "--connect",
        f"tcp/127.0.0.1:{port}",
        "--count",
        str(len(samples) + 50),
        stdout=asyncio.subprocess.PIPE,
        cwd=ROOT,
    )
    try:
        lines = await _read_lines_while_publishing(
            process, bus, "ltlswarm/watchtest", len(samples) + 1
        )
    finally:
        process.send_signal(signal.SIGINT)
        code = await asyncio.wait_for(process.wait(), 10)
        await bus.close()
    assert code == 0
    for (tag, msg), line in zip(sorted(samples.items()), lines, strict=False):
        assert line.pop("key") == f"ltlswarm/watchtest/{tag}"
        assert line == json.loads(to_json(msg))
        assert decode(encode(msg)) == msg
    assert lines[-1]["type"] == "invalid"


async def test_ltlswarm_watch_liveliness_lists_tokens() -> None:
    """`ltlswarm watch --liveliness` prints present tokens as {"key", "alive": true} lines."""
    port = free_port()
    bus = await ZenohBus.open(loopback_peer(listen_port=port))
    bus.declare_token("ltlswarm/livetest/alive/robot/uav-1")
    process = await asyncio.create_subprocess_exec(
        sys.executable,
        "-m",
        "ltlswarm.tools.cli",
        "watch",
        "ltlswarm/livetest/alive/**",
        "--liveliness",
        "--mode",
        "peer",
        "--connect",
        f"tcp/127.0.0.1:{port}",
        "--count",
        "1",
        stdout=asyncio.subprocess.PIPE,
        cwd=ROOT,
    )
    assert process.stdout is not None
    try:
        line = await asyncio.wait_for(process.stdout.readline(), 30)
        code = await asyncio.wait_for(process.wait(), 10)
    finally:
        if process.returncode is None:
            process.kill()
        await bus.close()
    assert json.loads(line) == {"key": "ltlswarm/livetest/alive/robot/uav-1", "alive": True}
    assert code == 0
