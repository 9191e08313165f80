"""`ltlswarm swarm`: the first-run mission in one process, to watch who is alive.

Runs a scenario (default: configs/scenarios/first_run.toml — a small plant, a cloud, two
edges, eight robots) with the same actors as the demo (`actors.deploy`), all on one peer
session (by default listening on tcp/127.0.0.1:7447, so `ltlswarm watch` and
`zenoh ... subscribe` can connect and watch). Every two seconds a summary line shows each
group's alive members and state samples; adaptation events print as they happen.
`--kill ID@T[:T2]` stops an actor T wall seconds after start (its liveliness token
vanishes, as if its process died) and restarts it at T2; the run then checks that the loss
and the rejoin were reported. Ctrl-C or SIGTERM stops everything cleanly. Exit status: 0
when every actor ran to the end and every kill was reported, else 1.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import sys
import time
from dataclasses import dataclass
from typing import TextIO

from ltlswarm.actors.deploy.builder import SCENARIOS, MissionSetup
from ltlswarm.actors.deploy.run import MissionRun
from ltlswarm.actors.runtime.bus import ZenohBus
from ltlswarm.actors.runtime.bus_types import Bus, BusSample, ZenohSettings
from ltlswarm.actors.runtime.logs import configure_logging
from ltlswarm.actors.runtime.supervisor import Supervisor
from ltlswarm.protocols.codec import decode
from ltlswarm.protocols.keys import KeySpace
from ltlswarm.protocols.messages import AdaptationEvent
from ltlswarm.protocols.schema import Message, MessageError
from ltlswarm.protocols.telemetry import ActorFailure, GroupStatus
from ltlswarm.tools.arg_types import non_negative_seconds
from ltlswarm.tools.stop_signals import install_stop_signals
from ltlswarm.tools.zenoh_args import add_zenoh_arguments, settings_from_args

DEFAULT_SCENARIO = SCENARIOS / "first_run.toml"


@dataclass(frozen=True)
class Kill:
    """Stop `actor_id` at `at` seconds after start; restart it at `restart_at` (if given)."""

    actor_id: str
    at: float
    restart_at: float | None


def parse_kill(text: str) -> Kill:
    """Parse ID@T or ID@T:T2."""
    actor_id, sep, times = text.partition("@")
    start, _, restart = times.partition(":")
    try:
        if not sep or not actor_id:
            raise ValueError
        kill = Kill(actor_id, float(start), float(restart) if restart else None)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--kill {text!r}: expected ID@T or ID@T:T2") from None
    if kill.at < 0 or (kill.restart_at is not None and kill.restart_at <= kill.at):
        raise argparse.ArgumentTypeError(f"--kill {text!r}: need 0 <= T < T2")
    return kill


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", default=str(DEFAULT_SCENARIO), help="scenario (TOML)")
    parser.add_argument(
        "--duration",
        type=non_negative_seconds,
        default=0.0,
        help="seconds to run (default: until Ctrl-C)",
    )
    parser.add_argument(
        "--kill",
        type=parse_kill,
        action="append",
        default=[],
        metavar="ID@T[:T2]",
        help="stop actor ID at T s, restart it at T2 s",
    )
    parser.add_argument("--log-level", default="warning", help="JSON log level on stderr")
    add_zenoh_arguments(parser, default_mode="peer", default_listen=("tcp/127.0.0.1:7447",))


class SwarmObserver:
    """Watches group status and events on a bus and prints what a person wants to see."""

    def __init__(self, bus: Bus, keys: KeySpace, out: TextIO, started: float) -> None:
        self.out, self.started = out, started
        self.groups: dict[str, GroupStatus] = {}
        self.events: list[AdaptationEvent] = []
        self.failures: list[ActorFailure] = []
        bus.subscribe(keys.group_status(), self._on_status)
        bus.subscribe(keys.event(), self._on_event)

    def _elapsed(self) -> float:
        return time.monotonic() - self.started

    def _on_status(self, sample: BusSample) -> None:
        try:
            status = decode(sample.payload, GroupStatus)
        except MessageError:
            return
        self.groups[status.group_id] = status

    def _on_event(self, sample: BusSample) -> None:
        try:
            msg: Message = decode(sample.payload)
        except MessageError:
            return
        if isinstance(msg, AdaptationEvent):
            self.events.append(msg)
            self._print(f"event {msg.kind:<16} {msg.subject:<10} from {msg.source}: {msg.detail}")
        elif isinstance(msg, ActorFailure):
            self.failures.append(msg)
            self._print(f"actor {msg.actor_id} failed ({msg.error}); gave up: {msg.gave_up}")

    def summary(self) -> str:
        """One line: alive members and state samples of each group."""
        parts = []
        for group, status in sorted(self.groups.items()):
            samples = sum(m.samples for m in status.members)
            parts.append(
                f"{group} {status.alive_count}/{len(status.members)} alive ({samples} states)"
            )
        return " | ".join(parts) or "waiting for group status"

    def reported(self, kind: str, subject: str) -> bool:
        """True if an event of `kind` about `subject` was seen."""
        return any(e.kind == kind and e.subject == subject for e in self.events)

    def _print(self, line: str) -> None:
        print(f"[{self._elapsed():6.1f}s] {line}", file=self.out, flush=True)

    def print_summary(self) -> None:
        """Print the summary line."""
        self._print(self.summary())


async def main(settings: ZenohSettings, setup: MissionSetup, duration: float,
               kills: list[Kill], out: TextIO = sys.stdout) -> int:
    """Run the mission's actors; return the exit status."""
    for kill in kills:
        setup.roster.role_of(kill.actor_id)  # unknown ids fail before anything starts
    stop = asyncio.Event()
    remove_signals = install_stop_signals(stop)  # before opening: Ctrl-C never strands a session
    try:
        bus = await ZenohBus.open(settings)
    except Exception as error:
        remove_signals()
        print(f"swarm: cannot open the Zenoh session ({error}); is another run listening on "
              f"{', '.join(settings.listen)}? Pass --listen tcp/127.0.0.1:PORT.",
              file=sys.stderr)
        return 2
    started = time.monotonic()
    keys = setup.roster.keys
    observer = SwarmObserver(bus, keys, out, started)
    setup.restart_clock(time.time())
    run = MissionRun(setup, bus, None)
    try:
        run.start()
        print(f"swarm: {len(run.factories)} actors on {', '.join(settings.listen) or 'peer'}; "
              f"keys under {keys.prefix}/", file=out, flush=True)
        await _drive(run.supervisor, run.factories, observer, kills, duration, stop, started)
    finally:
        await run.stop()
        await bus.close()
        remove_signals()
    return _verdict(run.supervisor, observer, setup, kills, out)


async def _drive(
    supervisor: Supervisor,
    factories,
    observer: SwarmObserver,
    kills: list[Kill],
    duration: float,
    stop: asyncio.Event,
    started: float,
) -> None:
    schedule = sorted(
        [(k.at, "stop", k.actor_id) for k in kills]
        + [(k.restart_at, "start", k.actor_id) for k in kills if k.restart_at]
    )
    next_summary = 2.0
    while not stop.is_set():
        elapsed = time.monotonic() - started
        if duration and elapsed >= duration:
            return
        while schedule and schedule[0][0] <= elapsed:
            _, action, actor_id = schedule.pop(0)
            observer._print(f"{'killing' if action == 'stop' else 'restarting'} {actor_id}")
            if action == "stop":
                await supervisor.stop(actor_id)
            else:
                supervisor.start(actor_id, factories[actor_id])
        if elapsed >= next_summary:
            observer.print_summary()
            next_summary += 2.0
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(stop.wait(), 0.1)


def _verdict(supervisor: Supervisor, observer: SwarmObserver, setup: MissionSetup,
             kills: list[Kill], out: TextIO) -> int:
    problems = [f"{f.actor_id} failed: {f.error}" for f in supervisor.failures]
    for kill in kills:
        role = setup.roster.role_of(kill.actor_id)
        if role == "cloud":
            continue
        lost, back = (
            ("robot_failure", "robot_recovered")
            if role == "robot"
            else ("edge_failure", "edge_recovered")
        )
        if not observer.reported(lost, kill.actor_id):
            problems.append(f"the loss of {kill.actor_id} was not reported")
        if kill.restart_at is not None and not observer.reported(back, kill.actor_id):
            problems.append(f"the rejoin of {kill.actor_id} was not reported")
    print(f"swarm: final {observer.summary()}", file=out)
    for problem in problems:
        print(f"swarm: PROBLEM {problem}", file=out)
    print(f"swarm: {'ok' if not problems else 'FAILED'}", file=out, flush=True)
    return 0 if not problems else 1


def run(args: argparse.Namespace) -> int:
    configure_logging(args.log_level)
    try:
        setup = MissionSetup.load(args.scenario)
        for kill in args.kill:
            setup.roster.role_of(kill.actor_id)
    except (ValueError, OSError) as error:
        print(f"swarm: {error}", file=sys.stderr)
        return 2
    return asyncio.run(main(settings_from_args(args), setup, args.duration, args.kill))
