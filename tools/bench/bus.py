"""`ltlswarm bench bus`: our actor runtime against plain zenoh-python, measured in one run.

For two set-ups — both ends in one process (two peer sessions on loopback) and the
responder in a second OS process — it measures:
- request/reply latency, p50 and p99: plain `session.get` against a plain queryable that
  echoes, beside `Actor.request(Ping)` against an actor's `rpc/<id>` queryable (codec,
  validation, inbox and reply included);
- sustained publish rate: plain `session.put` of the same bytes to a plain subscriber that
  counts, beside `Actor.publish(RobotState)` to an actor that `listen`s (encode, decode,
  validation, inbox, on_receive). Rate = messages delivered / (last delivery - first send).
Each figure is printed beside its baseline with the ratio ours/plain. This is the one module
besides actors/bus.py that calls zenoh directly: the baseline must be plain zenoh.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import socket
import subprocess
import sys
import time
from pathlib import Path

import msgpack
import zenoh

from ltlswarm.actors.runtime.actor import Actor, Envelope
from ltlswarm.actors.runtime.bus import MSGPACK, ZenohBus
from ltlswarm.actors.runtime.bus_types import loopback_peer
from ltlswarm.actors.runtime.logs import configure_logging
from ltlswarm.actors.runtime.supervisor import Supervisor
from ltlswarm.protocols import KeySpace, Ping, Pong, Position, RobotState, encode
from ltlswarm.protocols.schema import Message
from ltlswarm.tools.arg_types import count_at_least

KEYS = KeySpace("bench")
PLAIN_ECHO, PLAIN_SINK, PLAIN_COUNT = "bench/plain/echo", "bench/plain/sink", "bench/plain/count"
ACTOR_SINK = f"{KEYS.prefix}/bench/sink"
ECHO_ID = "bench-echo"
ROOT = Path(__file__).resolve().parent.parent.parent
STATE = RobotState(
    robot_id="robot-1",
    group_id="alpha",
    robot_type="kind-a",
    position=Position(x=1.0, y=2.0, z=3.0),
    time=1.0,
    seq=1,
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--rounds", type=count_at_least(1), default=2000, help="request/reply round trips"
    )
    parser.add_argument(
        "--messages", type=count_at_least(1), default=20000, help="messages per publish run"
    )
    parser.add_argument("--json", default=None, metavar="FILE", help="also write results here")
    parser.add_argument(
        "--serve", type=int, default=None, metavar="PORT", help=argparse.SUPPRESS
    )  # internal: be the remote responder


class Sink(Actor):
    """Counts RobotState messages and remembers when the last one arrived."""

    role = "tool"

    def __init__(self, actor_id: str) -> None:
        super().__init__(actor_id, keys=KEYS, inbox_size=65536)
        self.count = 0
        self.last = 0.0

    async def on_start(self) -> None:
        self.listen(ACTOR_SINK, RobotState)

    async def on_receive(self, envelope: Envelope) -> Message | None:
        self.count += 1
        self.last = time.monotonic()
        return None


class Requester(Actor):
    """The measuring side: sends requests and publishes, listens to nothing."""

    role = "tool"


class PlainResponder:
    """Plain zenoh echo queryable, counting subscriber and count queryable on one session."""

    def __init__(self, session: zenoh.Session, sink: Sink) -> None:
        self.count, self.last = 0, 0.0
        self.entities = [
            session.declare_queryable(PLAIN_ECHO, self._echo),
            session.declare_subscriber(PLAIN_SINK, self._on_sample),
            session.declare_queryable(PLAIN_COUNT, self._report),
        ]
        self.sink = sink

    def _echo(self, query: zenoh.Query) -> None:
        with query:
            query.reply(PLAIN_ECHO, query.payload or b"", encoding=MSGPACK)

    def _on_sample(self, _sample: zenoh.Sample) -> None:
        self.count += 1
        self.last = time.monotonic()

    def _report(self, query: zenoh.Query) -> None:
        counts = {"plain": [self.count, self.last], "actor": [self.sink.count, self.sink.last]}
        with query:
            reset = query.parameters.get("reset") == "1"
            query.reply(PLAIN_COUNT, msgpack.packb(counts), encoding=MSGPACK)
        if reset:
            self.count = self.sink.count = 0


async def _start_responder(bus: ZenohBus) -> tuple[Supervisor, PlainResponder]:
    supervisor = Supervisor(bus, KEYS)
    supervisor.start(ECHO_ID, lambda: Sink(ECHO_ID))
    while ECHO_ID not in supervisor.actors or not supervisor.actors[ECHO_ID].subscribed:
        await asyncio.sleep(0.01)
    sink = supervisor.actors[ECHO_ID]
    assert isinstance(sink, Sink)
    return supervisor, PlainResponder(bus.session, sink)


def _percentiles(samples: list[float]) -> tuple[float, float]:
    ordered = sorted(samples)
    pick = lambda q: ordered[min(len(ordered) - 1, int(q * len(ordered)))]  # noqa: E731
    return pick(0.50) * 1e6, pick(0.99) * 1e6


def _plain_latency(session: zenoh.Session, rounds: int) -> tuple[float, float]:
    payload = encode(Ping(nonce=1))
    times = []
    for index in range(rounds + 50):
        start = time.perf_counter()
        replies = list(session.get(PLAIN_ECHO, payload=payload, encoding=MSGPACK, timeout=2.0))
        elapsed = time.perf_counter() - start
        if not replies or replies[0].ok is None:
            raise RuntimeError("plain echo did not answer")
        if index >= 50:
            times.append(elapsed)
    return _percentiles(times)


async def _actor_latency(requester: Actor, rounds: int) -> tuple[float, float]:
    times = []
    for index in range(rounds + 50):
        start = time.perf_counter()
        await requester.request(KEYS.rpc(ECHO_ID), Ping(nonce=index), expect=Pong)
        if index >= 50:
            times.append(time.perf_counter() - start)
    return _percentiles(times)


async def _counts(session: zenoh.Session, reset: bool = False) -> dict[str, list[float]]:
    selector = PLAIN_COUNT + ("?reset=1" if reset else "")
    replies = await asyncio.to_thread(lambda: list(session.get(selector, timeout=2.0)))
    sample = replies[0].ok if replies else None
    if sample is None:
        raise RuntimeError("the responder did not report its counts")
    return msgpack.unpackb(sample.payload.to_bytes())


async def _publish_rate(
    session: zenoh.Session, publisher: Actor, messages: int, which: str
) -> dict[str, float]:
    await _counts(session, reset=True)
    payload = encode(STATE)
    start = time.monotonic()
    for index in range(messages):
        if which == "plain":
            session.put(PLAIN_SINK, payload, encoding=MSGPACK)
        else:
            publisher.publish(ACTOR_SINK, STATE)
        if index % 64 == 63:
            await asyncio.sleep(0)  # let the loop (and an in-process receiver) run
    sent_for = time.monotonic() - start
    previous, stable = -1.0, 0
    while stable < 5:  # wait until deliveries stop growing
        await asyncio.sleep(0.1)
        count = (await _counts(session))[which][0]
        stable = stable + 1 if count == previous else 0
        previous = count
    delivered, last = (await _counts(session))[which]
    return {
        "sent": messages,
        "delivered": delivered,
        "send_seconds": sent_for,
        "rate": delivered / max(1e-9, last - start),
    }


async def _measure(setup: str, bus: ZenohBus, requester: Actor, args: argparse.Namespace
                   ) -> dict:
    session = bus.session
    plain_p50, plain_p99 = await asyncio.to_thread(_plain_latency, session, args.rounds)
    ours_p50, ours_p99 = await _actor_latency(requester, args.rounds)
    plain_rate = await _publish_rate(session, requester, args.messages, "plain")
    ours_rate = await _publish_rate(session, requester, args.messages, "actor")
    return {
        "setup": setup,
        "request_p50_us": {"plain": plain_p50, "ours": ours_p50},
        "request_p99_us": {"plain": plain_p99, "ours": ours_p99},
        "publish_rate_msg_s": {"plain": plain_rate["rate"], "ours": ours_rate["rate"]},
        "publish_detail": {"plain": plain_rate, "ours": ours_rate},
    }


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


async def _run_bench(args: argparse.Namespace) -> list[dict]:
    port = _free_port()
    results = []
    async with await ZenohBus.open(loopback_peer(listen_port=port)) as bus:
        client_supervisor = Supervisor(bus, KEYS)
        client_supervisor.start("bench-client", lambda: Requester("bench-client", keys=KEYS))
        while "bench-client" not in client_supervisor.actors:
            await asyncio.sleep(0.01)
        requester = client_supervisor.actors["bench-client"]
        # one process: the responder on a second session of this process
        async with await ZenohBus.open(loopback_peer(connect_ports=[port])) as responder_bus:
            supervisor, _plain = await _start_responder(responder_bus)
            await asyncio.sleep(0.5)
            results.append(await _measure("one process", bus, requester, args))
            await supervisor.stop_all()
        await asyncio.sleep(0.3)
        # across processes: the responder in a child process
        child = subprocess.Popen(
            [sys.executable, "-m", "ltlswarm.tools.cli", "bench", "bus", "--serve", str(port)],
            cwd=ROOT,
            stdin=subprocess.PIPE,
        )
        try:
            while not await bus.get(KEYS.rpc(ECHO_ID), encode(Ping(nonce=0)), timeout=0.5):
                if child.poll() is not None:
                    raise RuntimeError("the responder process exited")
            await asyncio.sleep(0.3)
            results.append(await _measure("two processes", bus, requester, args))
        finally:
            child.stdin.close()  # type: ignore[union-attr]
            child.wait(10)
        await client_supervisor.stop_all()
    return results


async def _serve(port: int) -> None:
    """Child side: responder until stdin closes."""
    async with await ZenohBus.open(loopback_peer(connect_ports=[port])) as bus:
        supervisor, _plain = await _start_responder(bus)
        await asyncio.to_thread(sys.stdin.read)
        await supervisor.stop_all()


def _table(results: list[dict]) -> str:
    rows = [f"{'setup':<14} {'figure':<20} {'plain zenoh':>12} {'ltlswarm':>12} {'ratio':>7}"]
    for result in results:
        for name, label in (
            ("request_p50_us", "request p50 (us)"),
            ("request_p99_us", "request p99 (us)"),
            ("publish_rate_msg_s", "publish (msg/s)"),
        ):
            plain, ours = result[name]["plain"], result[name]["ours"]
            rows.append(
                f"{result['setup']:<14} {label:<20} {plain:>12.0f} {ours:>12.0f} "
                f"{ours / plain:>7.2f}"
            )
        detail = result["publish_detail"]
        rows.append(
            f"{'':<14} {'delivered/sent':<20} "
            f"{detail['plain']['delivered']:>6.0f}/{detail['plain']['sent']:<5.0f} "
            f"{detail['ours']['delivered']:>6.0f}/{detail['ours']['sent']:<5.0f}"
        )
    return "\n".join(rows)


def run(args: argparse.Namespace) -> int:
    configure_logging("warning")
    if args.serve is not None:
        asyncio.run(_serve(args.serve))
        return 0
    results = asyncio.run(_run_bench(args))
    print(
        f"bus benchmark: {args.rounds} round trips, {args.messages} messages per publish run,"
        f" RobotState payload {len(encode(STATE))} bytes"
    )
    print(_table(results))
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2))
    return 0
