"""Hostile input: >=1000 random and malformed payloads on every key each actor subscribes to.

The first-run mission's world, cloud, one edge and its four robots, built by the one
builder, on the in-memory bus in virtual time; an attacker session floods every key."""

from __future__ import annotations

import asyncio
import random
from collections import Counter
from typing import Any

import msgpack
import pytest
from structlog.testing import capture_logs

from ltlswarm.actors.deploy.builder import SCENARIOS, MissionSetup
from ltlswarm.actors.deploy.parts import factories
from ltlswarm.actors.runtime.memory import MemoryNetwork, matches
from ltlswarm.actors.runtime.supervisor import Supervisor
from ltlswarm.protocols import SCHEMA_VERSION, Dispatch, Progress, Subtask, decode, encode
from ltlswarm.protocols.samples import sample_messages

PER_KEY = 1000
SETUP = MissionSetup.load(SCENARIOS / "first_run.toml", deployment="fuzz")
KEYS = SETUP.roster.keys
ACTORS = ("world", "cloud", "edge_alpha", "alpha_uav1", "alpha_ugv1", "alpha_dog1",
          "alpha_tugv1")
pytestmark = pytest.mark.virtual_time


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


ACCEPTS = {  # key expression -> the tag its actors accept there
    KEYS.robot_state(): "robot_state",
    KEYS.robot_observation(): "observation",
    KEYS.robot_progress(): "progress",
    KEYS.group_status(): "group_status",
    KEYS.group_plan("alpha"): "group_plan",
    KEYS.heartbeat("edge", "*"): "heartbeat",
    KEYS.tasks(): "task_instance",
    KEYS.task_status(): "task_status",
    KEYS.resources(): "resource_report",
    KEYS.missions(): "mission_spec",
    KEYS.operator_responses(): "operator_response",
    KEYS.operator_responses("alpha"): "operator_response",
    **{KEYS.dispatch_to(r): "dispatch" for r in ACTORS if r.startswith("alpha_")},
}


@pytest.fixture
def logs_shared():
    """The actors' loggers are bound while a capture is set up, so they share its
    processors list whatever an earlier test in this worker configured (a logger bound to
    a list a later `structlog.configure` replaced would escape the capture)."""
    with capture_logs():
        yield


@pytest.mark.timeout(120)
async def test_no_actor_dies_and_every_rejection_is_counted_and_logged_once(
    logs_shared, tmp_path
) -> None:
    """Thousands of bad payloads: all actors survive, metrics and logs match one-to-one."""
    network = MemoryNetwork()
    actors_bus, attacker = network.session(), network.session()
    supervisor = Supervisor(actors_bus, KEYS)
    rng = random.Random(20261213)
    progress: list[Progress] = []
    attacker.subscribe(
        KEYS.robot_progress("alpha_uav1"), lambda s: progress.append(decode(s.payload, Progress))
    )
    made = factories(SETUP, tmp_path, SETUP.delivery(None))
    try:
        for actor_id in ACTORS:
            supervisor.start(actor_id, made[actor_id])
        await _until(
            lambda: (
                len(supervisor.actors) == len(ACTORS)
                and all(a.subscribed or a.served for a in supervisor.actors.values())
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
                payloads = malformed_payloads(rng, PER_KEY + 100, tag)
                assert len(payloads) >= PER_KEY
                for payload in payloads:
                    attacker.put_raw(_concrete(key_expr), payload, block=True)
                for actor_id, actor in actors.items():  # each actor counts what reaches it
                    if any(matches(mine, _concrete(key_expr)) for mine in actor.subscribed):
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
        assert set(actors["cloud"].alive_view()) >= set(ACTORS) - {"world"}
        assert supervisor.failures == []
        assert all(supervisor.running(a) and supervisor.actors[a] is actors[a] for a in actors)
        # still working: a valid dispatch is executed, states still flow to the edge
        order = Dispatch(
            dispatch_id="d-fuzz",
            robot_id="alpha_uav1",
            group_id="alpha",
            subtask=Subtask(subtask_id="st-f", task_id="t", skill="inspection", duration=0.2),
            start_at=0.0,
        )
        attacker.put(KEYS.dispatch("alpha", "alpha_uav1"), encode(order))
        # executed to the world's verdict (there is no task "t": failed, with its cause)
        await _until(lambda: any(p.state in ("succeeded", "failed") for p in progress), 30)
        assert [p.state for p in progress][:2] == ["pending", "running"]
        edge = actors["edge_alpha"].core
        samples_before = sum(edge.samples.values())
        await asyncio.sleep(0.5)
        assert sum(edge.samples.values()) > samples_before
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
