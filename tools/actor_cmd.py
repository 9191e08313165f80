"""`ltlswarm actor --swarm FILE --id ID`: run one actor of a swarm config as its own process.

`deploy` starts one of these per actor; you can also start one by hand (for example to
bring back an actor whose process was killed: it rejoins through its liveliness token).
The session is a client of the router (tcp/127.0.0.1:7447 unless --connect says otherwise).
`--clock-start` is the wall time (Unix seconds) at which simulated time was 0, so that all
processes of a deployment share one clock. Runs until SIGINT/SIGTERM; exit status 1 if the
actor crashed more often than its restart budget allows.
"""

from __future__ import annotations

import argparse
import asyncio
import sys
import time

from actors.bus import Bus, ZenohSettings
from actors.logs import configure_logging
from actors.supervisor import Supervisor
from actors.swarm_config import SwarmConfig, build_actor, load_swarm_config
from protocols.clock import SimClock
from tools.stop_signals import install_stop_signals
from tools.swarm_cmd import DEFAULT_CONFIG
from tools.zenoh_args import DEFAULT_ROUTER, add_zenoh_arguments, settings_from_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--swarm", default=str(DEFAULT_CONFIG), help="swarm config (TOML)")
    parser.add_argument("--id", required=True, help="the actor id to run")
    parser.add_argument(
        "--clock-start",
        type=float,
        default=None,
        help="wall time (Unix s) of simulated time 0 (default: now)",
    )
    parser.add_argument("--log-level", default="warning", help="JSON log level on stderr")
    add_zenoh_arguments(parser, default_mode="client", default_connect=(DEFAULT_ROUTER,))


async def main(settings: ZenohSettings, config: SwarmConfig, actor_id: str, clock: SimClock) -> int:
    """Run one actor until a stop signal or until its supervisor gives up."""
    config.role_of(actor_id)
    stop = asyncio.Event()
    install_stop_signals(stop)
    try:
        bus = await Bus.open(settings)
    except Exception as error:  # zenoh raises its own ZError
        print(
            f"actor {actor_id}: cannot open the Zenoh session ({error}); is a router "
            f"listening on {', '.join(settings.connect)}?",
            file=sys.stderr,
        )
        return 2
    supervisor = Supervisor(bus, config.keys)
    try:
        task = supervisor.start(actor_id, lambda: build_actor(config, actor_id, clock))
        stopper = asyncio.ensure_future(stop.wait())
        await asyncio.wait({task, stopper}, return_when=asyncio.FIRST_COMPLETED)
        stopper.cancel()
        gave_up = task.done()
    finally:
        await supervisor.stop_all()
        await bus.close()
    return 1 if gave_up else 0


def run(args: argparse.Namespace) -> int:
    configure_logging(args.log_level)
    config = load_swarm_config(args.swarm)
    start = args.clock_start if args.clock_start is not None else time.time()
    clock = SimClock(wall_start=start, speedup=config.speedup)
    return asyncio.run(main(settings_from_args(args), config, args.id, clock))
