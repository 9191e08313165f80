"""Hostile input: >=1000 random and malformed payloads on every key each actor subscribes to."""

from __future__ import annotations

import asyncio
import functools
import random
import time
from collections import Counter
from typing import Any

import msgpack
import pytest
from structlog.testing import capture_logs

from ltlswarm.actors.runtime.bus import ZenohBus
from ltlswarm.actors.runtime.bus_types import loopback_peer
from ltlswarm.actors.runtime.supervisor import Supervisor
from ltlswarm.actors.swarm_config import build_actor, parse_swarm_config
from ltlswarm.protocols import SCHEMA_VERSION, Dispatch, Progress, Subtask, decode, encode
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.samples import sample_messages

from helpers.zenoh_ports import free_port

PER_KEY = 1000
SWARM = parse_swarm_config(
    {
        "deployment": "fuzz",
        "cloud": {"id": "cloud"},
        "edges": [{"id": "edge-a", "group": "a"}],
        "robots": [
            {"id": "uav-1", "type": "uav", "group": "a"},
            {"id": "ugv-1", "type": "ugv", "group": "a"},
        ],
    }
)
KEYS = SWARM.keys


# message types accepted beside the main one on the same key (a robot's dispatch key also
# carries the edge's DispatchCancel), so never sent as "a valid message of another type"
ALSO_ACCEPTED = {"dispatch": ("dispatch_cancel",)}


def malformed_payloads(rng: random.Random, count: int, accepted_tag: str | None) -> list[bytes]:
    """About `count` payloads, none a valid message of `accepted_tag` (of any type if None)."""
    samples = sample_messages()
    accepted = {accepted_tag, *ALSO_ACCEPTED.get(accepted_tag or "", ())}
    others = [m for tag, m in samples.items() if tag not in accepted]
    target = samples.get(accepted_tag) if accepted_tag else None
    payloads: list[bytes] = []
    while len(payloads) < count:
        choice = rng.randrange(8)
        if choice == 0:  # random bytes
            payloads.append(rng.randbytes(rng.randrange(0, 300)))
        elif choice == 1:  # a valid message of another type
            payloads.append(encode(rng.choice(others)))
        elif choice == 2 and target is not None:  # truncated valid message
            whole = encode(target)
            payloads.append(whole[: rng.randrange(0, len(whole))])
        elif choice == 3:  # wrong version
            msg = target or rng.choice(others)
            payloads.append(
                msgpack.packb(
                    {"v": rng.choice([0, 2, 99, -1, "1"]), "type": msg.TAG, "body": msg.to_plain()}
                )
            )
        elif choice == 4:  # unknown type tag
            payloads.append(
                msgpack.packb({"v": SCHEMA_VERSION, "type": rng.randbytes(4).hex(), "body": {}})
            )
        elif choice == 5 and target is not None:  # a field of the wrong type
            body = target.to_plain()
            name = rng.choice(sorted(body))
            body[name] = rng.choice([b"\x00", [1, [2]], {"z": None}, "x" * 70_000, -1.5])
            payloads.append(
                msgpack.packb(
                    {"v": SCHEMA_VERSION, "type": target.TAG, "body": body}, use_bin_type=True
                )
            )
        elif choice == 6:  # valid msgpack of the wrong shape
            payloads.append(
                msgpack.packb(rng.choice([None, 1, "s", [1, 2], {"v": 1}, {"a": {"b": []}}]))
            )
        else:  # a byte flipped in a valid message (skipped if it stays valid)
            msg = target or rng.choice(others)
            data = bytearray(encode(msg))
            data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
            payloads.append(bytes(data))
    return [p for p in payloads if not _valid_as(p, accepted_tag)]


def _valid_as(payload: bytes, tag: str | None) -> bool:
    """True if the payload decodes as `tag` (any valid message when tag is None)."""
    try:
        msg = decode(payload)
    except ValueError:
        return False
    return tag is None or tag == msg.TAG


def _concrete(key_expr: str) -> str:
    return key_expr.replace("**", "x").replace("*", "fuzzed")


ACCEPTS = {  # key expression -> the tag its actor accepts there
    KEYS.robot_state(): "robot_state",
    KEYS.group_status(): "group_status",
    KEYS.heartbeat("edge", "*"): "heartbeat",
    KEYS.dispatch_to("uav-1"): "dispatch",
    KEYS.dispatch_to("ugv-1"): "dispatch",
}


@pytest.mark.timeout(120)
async def test_no_actor_dies_and_every_rejection_is_counted_and_logged_once() -> None:
    """Thousands of bad payloads: all actors survive, metrics and logs match one-to-one."""
    port = free_port()
    actors_bus = await ZenohBus.open(loopback_peer(listen_port=port))
    attacker = await ZenohBus.open(loopback_peer(connect_ports=[port]))
    supervisor = Supervisor(actors_bus, KEYS)
    clock = SimClock(wall_start=time.time())
    rng = random.Random(20261213)
    progress: list[Progress] = []
    attacker.subscribe(
        KEYS.robot_progress("uav-1"), lambda s: progress.append(decode(s.payload, Progress))
    )
    try:
        for actor_id in SWARM.actor_ids:
            supervisor.start(actor_id, functools.partial(build_actor, SWARM, actor_id, clock))
        await _until(
            lambda: (
                len(supervisor.actors) == 4
                and all(a.subscribed for a in supervisor.actors.values())
            ),
            10,
        )
        await asyncio.sleep(0.5)
        actors: dict[str, Any] = dict(supervisor.actors)  # cloud, edge and robot attributes
        subscribed = {k for a in actors.values() for k in a.subscribed}
        assert subscribed == set(ACCEPTS), subscribed
        expected: Counter[str] = Counter()
        with capture_logs() as logs:
            for key_expr, tag in ACCEPTS.items():
                payloads = malformed_payloads(rng, PER_KEY + 50, tag)
                assert len(payloads) >= PER_KEY
                for payload in payloads:
                    attacker.put_raw(_concrete(key_expr), payload, block=True)
                for actor_id, actor in actors.items():
                    if key_expr in actor.subscribed:
                        expected[actor_id] += len(payloads)
            # garbage requests on every actor's rpc queryable
            for actor_id in actors:
                for payload in malformed_payloads(rng, 150, None)[:100]:
                    replies = await attacker.get(KEYS.rpc(actor_id), payload, timeout=1.0)
                    assert len(replies) == 1 and decode(replies[0].payload).TAG == "error_reply"
                    expected[actor_id] += 1
            await _until(
                lambda: all(actors[a].metrics.rejected_total >= n for a, n in expected.items()), 60
            )
            await asyncio.sleep(0.3)
        logged = Counter(e["actor_id"] for e in logs if e["event"] == "actor.rejected")
        for actor_id, actor in actors.items():
            assert actor.metrics.rejected_total == expected[actor_id], actor_id
            assert logged[actor_id] == expected[actor_id], actor_id
        assert all(e.get("reason") for e in logs if e["event"] == "actor.rejected")
        for weird in ("alive/robot", "alive/robot/uav-9/extra", "alive/pirate/x", "alive/a/b/c"):
            attacker.declare_token(f"{KEYS.prefix}/{weird}")
        await asyncio.sleep(0.3)
        assert set(actors["cloud"].alive) == set(SWARM.actor_ids)
        assert supervisor.failures == []
        assert all(supervisor.running(a) and supervisor.actors[a] is actors[a] for a in actors)
        # still working: a valid dispatch is executed, states still flow to the edge
        order = Dispatch(
            dispatch_id="d-fuzz",
            robot_id="uav-1",
            group_id="a",
            subtask=Subtask(subtask_id="st-f", task_id="t", skill="hover", duration=0.2),
            start_at=0.0,
        )
        attacker.put(KEYS.dispatch("a", "uav-1"), encode(order))
        await _until(lambda: any(p.state == "succeeded" for p in progress), 10)
        samples_before = sum(actors["edge-a"].samples.values())
        await asyncio.sleep(0.5)
        assert sum(actors["edge-a"].samples.values()) > samples_before
    finally:
        await supervisor.stop_all()
        await attacker.close()
        await actors_bus.close()


async def _until(predicate, timeout: float) -> None:
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout
    while not predicate():
        assert loop.time() < deadline, "condition not met in time"
        await asyncio.sleep(0.05)
