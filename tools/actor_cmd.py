"""`ltlswarm actor --swarm FILE --id ID`: run one actor of a swarm config as its own process.

`deploy` starts one of these per actor; you can also start one by hand (for example to
bring back an actor whose process was killed: it rejoins through its liveliness token).
The session is a client of the router (tcp/127.0.0.1:7447 unless --connect says otherwise).
`--clock-start` is the wall time (Unix seconds) at which simulated time was 0, so that all
processes of a deployment share one clock. Runs until SIGINT/SIGTERM; exit status 1 if the
actor crashed more often than its restart budget allows.

`ltlswarm actor --mission configs/deploy/plant.toml --id NAME` runs one process of a mission
deployment instead (`ltlswarm.actors.mission_process`): NAME is world, cloud, operator, recorder,
edge_<g> or robots-<g>; `--report`, `--duration`, `--speedup` and `--seed` override the
config (deploy passes the same values to every process).
"""

from __future__ import annotations

import argparse
import asyncio
import sys
import time
from pathlib import Path

from ltlswarm.actors.bus import Bus, ZenohSettings
from ltlswarm.actors.logs import configure_logging
from ltlswarm.actors.supervisor import Supervisor
from ltlswarm.actors.swarm_config import ConfigError, SwarmConfig, build_actor, load_swarm_config
from ltlswarm.protocols.clock import SimClock
from ltlswarm.tools.stop_signals import install_stop_signals
from ltlswarm.tools.swarm_cmd import DEFAULT_CONFIG
from ltlswarm.tools.zenoh_args import DEFAULT_ROUTER, add_zenoh_arguments, settings_from_args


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
    mission = parser.add_argument_group("mission deployment")
    mission.add_argument("--mission", help="mission deploy config (TOML with a [mission] table)")
    mission.add_argument("--report", help="run directory (report.json ...); overrides the config")
    mission.add_argument("--duration", type=float, help="simulated seconds of the mission")
    mission.add_argument("--speedup", type=float, help="simulated seconds per wall second")
    mission.add_argument("--seed", type=int, help="world seed")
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


async def mission_main(settings: ZenohSettings, args: argparse.Namespace) -> int:
    """Run one process of a mission deployment until a stop signal (recorder: the end)."""
    from ltlswarm.actors.mission_process import load_mission_deploy, run_process, with_overrides

    deploy = with_overrides(
        load_mission_deploy(args.mission),
        report=Path(args.report).resolve() if args.report else None,
        duration_s=args.duration,
        speedup=args.speedup,
        seed=args.seed,
    )
    stop = asyncio.Event()
    install_stop_signals(stop)
    start = args.clock_start if args.clock_start is not None else time.time()
    return await run_process(args.id, deploy, start, settings, stop)


def run(args: argparse.Namespace) -> int:
    configure_logging(args.log_level)
    if args.mission:
        try:
            return asyncio.run(mission_main(settings_from_args(args), args))
        except ConfigError as error:
            print(f"actor {args.id}: {error}", file=sys.stderr)
            return 2
    try:
        config = load_swarm_config(args.swarm)
        config.role_of(args.id)
    except ConfigError as error:
        print(f"actor: {error}", file=sys.stderr)
        return 2
    start = args.clock_start if args.clock_start is not None else time.time()
    clock = SimClock(wall_start=start, speedup=config.speedup)
    return asyncio.run(main(settings_from_args(args), config, args.id, clock))
