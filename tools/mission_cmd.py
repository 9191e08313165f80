"""`ltlswarm mission submit|withdraw|list`: the declared missions of a running demo or
deployment, over Zenoh.

    ltlswarm mission submit --name hvf_first \
        'G(found_hvf -> (!start_tank W (start_hvf | ended_hvf)))'
    ltlswarm mission submit missions.toml        # every [[missions]] entry (name, formula, text)
    ltlswarm mission withdraw hvf_first
    ltlswarm mission list

`submit` puts a `MissionSpec` on cloud/missions and waits for the cloud's answer (a
`MissionStatus` naming the mission): accepted, or refused with the reason (syntax error
with its column, an unknown proposition or type, a type no live group can do, the active
rules it cannot be kept with); a formula that does not parse is refused here already.
`list` asks the cloud (StatusQuery) for its active missions and their live verdicts.
Exit status: 0 accepted / listed, 1 refused, 2 no answer or bad arguments. By default it
connects as a client to tcp/127.0.0.1:7447, where `ltlswarm demo` and the deploy router
listen.
"""

from __future__ import annotations

import argparse
import asyncio
import hashlib
import sys
import tomllib
from dataclasses import replace
from pathlib import Path
from typing import TextIO

from ltlswarm.actors.runtime.bus import ZenohBus
from ltlswarm.actors.runtime.bus_types import BusSample, ZenohSettings
from ltlswarm.actors.runtime.logs import configure_logging
from ltlswarm.planners.ltl import LtlSyntaxError, parse
from ltlswarm.protocols import MessageError, decode, encode
from ltlswarm.protocols.keys import KeySpace, KeySpaceError
from ltlswarm.protocols.messages import MissionSpec
from ltlswarm.protocols.mission import MissionStatus
from ltlswarm.protocols.telemetry import ActorStatus, StatusQuery
from ltlswarm.tools.zenoh_args import DEFAULT_ROUTER, add_zenoh_arguments, settings_from_args

ANSWERS = ("accepted", "rejected", "withdrawn")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    actions = parser.add_subparsers(dest="action", required=True)
    submit = actions.add_parser("submit", help="submit a declared mission")
    submit.add_argument("what", help="a formula, or a file (.toml [[missions]], else the "
                        "formula as text)")
    submit.add_argument("--name", default="", help="the mission's name (default: m-<hash>)")
    submit.add_argument("--text", default="", help="what the mission says, in words")
    withdraw = actions.add_parser("withdraw", help="withdraw an active mission")
    withdraw.add_argument("what", help="the mission's name")
    listed = actions.add_parser("list", help="the active missions and their verdicts")
    for sub in (submit, withdraw, listed):
        sub.add_argument("--operator-id", default="console", help="who asks")
        sub.add_argument("--deployment", default="demo", help="key space (default demo)")
        sub.add_argument("--cloud", default="cloud", help="the cloud's actor id (list)")
        sub.add_argument("--timeout", type=float, default=10.0,
                         help="seconds to wait for the cloud's answer (default 10)")
        sub.add_argument("--log-level", default="warning", help="JSON log level on stderr")
        add_zenoh_arguments(sub, default_mode="client", default_connect=(DEFAULT_ROUTER,))


def missions_to_submit(what: str, name: str, text: str) -> list[MissionSpec]:
    """The MissionSpecs `what` stands for (raises ValueError with the reason)."""
    path = Path(what)
    if what and path.is_file():
        if path.suffix == ".toml":
            try:
                data = tomllib.loads(path.read_text(encoding="utf-8"))
            except tomllib.TOMLDecodeError as error:
                raise ValueError(f"{path}: {error}") from error
            entries = data.get("missions", [])
            if not isinstance(entries, list) or not entries:
                raise ValueError(f"{path}: no [[missions]] entries")
            return [_spec(str(e.get("formula", "")), str(e.get("name", "")),
                          str(e.get("text", ""))) for e in entries if isinstance(e, dict)]
        return [_spec(path.read_text(encoding="utf-8").strip(), name or path.stem, text)]
    return [_spec(what, name, text)]


def _spec(formula: str, name: str, text: str) -> MissionSpec:
    if not formula.strip():
        raise ValueError("no formula given")
    try:
        parse(formula)
    except LtlSyntaxError as error:
        raise ValueError(f"the formula does not parse: {error}") from error
    chosen = name or "m-" + hashlib.sha1(formula.encode()).hexdigest()[:8]
    return MissionSpec(mission_id=chosen, formula=formula, description=text)


async def exchange(settings: ZenohSettings, keys: KeySpace, specs: list[MissionSpec],
                   timeout: float, out: TextIO) -> int:
    """Put each spec and print the cloud's answer to it."""
    bus = await ZenohBus.open(settings)
    answers: asyncio.Queue[MissionStatus] = asyncio.Queue()

    def on_status(sample: BusSample) -> None:
        try:
            msg = decode(sample.payload, MissionStatus)
        except MessageError:
            return
        if msg.detail.startswith(ANSWERS):
            answers.put_nowait(msg)

    status = 0
    try:
        bus.subscribe(keys.mission_status(), on_status)
        await asyncio.sleep(0.3)  # the subscription reaches the router first
        for spec in specs:
            bus.put(keys.missions(), encode(spec))
            reply = await _answer_to(answers, spec.mission_id, timeout)
            if reply is None:
                print(f"{spec.mission_id}: no answer from the cloud in {timeout:g} s (is a "
                      f"demo or deployment running, deployment {keys.prefix}?)", file=out)
                return 2
            print(f"{spec.mission_id}: {reply.detail}", file=out)
            if reply.detail.startswith("rejected"):
                status = 1
    finally:
        await bus.close()
    return status


async def _answer_to(answers: asyncio.Queue[MissionStatus], name: str, timeout: float
                     ) -> MissionStatus | None:
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout
    while (left := deadline - loop.time()) > 0:
        try:
            msg = await asyncio.wait_for(answers.get(), left)
        except TimeoutError:
            return None
        if msg.mission_id == name:
            return msg
    return None


async def listing(settings: ZenohSettings, keys: KeySpace, cloud: str, timeout: float,
                  out: TextIO) -> int:
    """Ask the cloud for its active declared missions and print them."""
    bus = await ZenohBus.open(settings)
    try:
        replies = await bus.get(keys.rpc(cloud), encode(StatusQuery(asker="mission", time=0.0)),
                                timeout=timeout)
    finally:
        await bus.close()
    for reply in replies:
        try:
            status = decode(reply.payload, ActorStatus)
        except MessageError:
            continue
        missions = sorted((k.removeprefix("mission."), v) for k, v in status.detail.items()
                          if k.startswith("mission."))
        for name, line in missions:
            print(f"{name}: {line}", file=out)
        if not missions:
            print("no declared missions", file=out)
        return 0
    print(f"no answer from {cloud} in {timeout:g} s", file=out)
    return 2


def run(args: argparse.Namespace) -> int:
    configure_logging(args.log_level)
    try:
        keys = KeySpace(args.deployment)
    except KeySpaceError as error:
        print(f"mission: {error}", file=sys.stderr)
        return 2
    if not args.timeout > 0:
        print("mission: --timeout must be > 0", file=sys.stderr)
        return 2
    settings = settings_from_args(args)
    if args.action == "list":
        return asyncio.run(listing(settings, keys, args.cloud, args.timeout, sys.stdout))
    if args.action == "withdraw":
        specs = [MissionSpec(mission_id=args.what, formula="true", withdraw=True,
                             operator_id=args.operator_id)]
    else:
        try:
            specs = [replace(s, operator_id=args.operator_id)
                     for s in missions_to_submit(args.what, args.name, args.text)]
        except (ValueError, OSError, MessageError) as error:
            print(f"mission submit: {error}", file=sys.stderr)
            return 1
    return asyncio.run(exchange(settings, keys, specs, args.timeout, sys.stdout))
