"""`ltlswarm actor --deploy CONFIG --id NAME`: one process of a deployment.

`deploy` starts one of these per process; you can also start one by hand (for example to
bring back a process whose actors were killed: they rejoin through their liveliness tokens,
and a cloud resumes from its store in the run directory). NAME is world, cloud, operator,
recorder, edge_<g> or robots-<g> (`actors.deploy.process`). The session is a client of the
router (the config's, unless --connect says otherwise). `--clock-start` is the wall time
(Unix seconds) at which simulated time was 0, so that all processes share one clock;
`--report`, `--duration`, `--speedup` and `--seed` override the config (deploy passes the
same values to every process). Runs until SIGINT/SIGTERM (the recorder: until the report is
written); exit status 1 if an actor crashed more often than its restart budget allows.
"""

from __future__ import annotations

import argparse
import asyncio
import sys
import time
from pathlib import Path

from ltlswarm.actors.deploy.config import ConfigError, load_deploy, with_overrides
from ltlswarm.actors.deploy.process import run_process
from ltlswarm.actors.runtime.bus_types import ZenohSettings
from ltlswarm.actors.runtime.logs import configure_logging
from ltlswarm.tools.stop_signals import install_stop_signals
from ltlswarm.tools.zenoh_args import add_zenoh_arguments, settings_from_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--deploy", required=True, help="deploy config (TOML, configs/deploy/)")
    parser.add_argument("--id", required=True, help="the process to run (world, cloud, ...)")
    parser.add_argument("--clock-start", type=float, default=None,
                        help="wall time (Unix s) of simulated time 0 (default: now)")
    parser.add_argument("--report", help="run directory (report.json ...); overrides the config")
    parser.add_argument("--duration", type=float, help="simulated seconds of the mission")
    parser.add_argument("--speedup", type=float, help="simulated seconds per wall second")
    parser.add_argument("--seed", type=int, help="world seed")
    parser.add_argument("--log-level", default="warning", help="JSON log level on stderr")
    add_zenoh_arguments(parser, default_mode="client", default_connect=())


async def main(settings: ZenohSettings, args: argparse.Namespace) -> int:
    """Run one process of a deployment until a stop signal (recorder: the mission's end)."""
    deploy = with_overrides(
        load_deploy(args.deploy),
        report=Path(args.report).resolve() if args.report else None,
        duration_s=args.duration, speedup=args.speedup, seed=args.seed)
    if not settings.connect:  # the config's router
        settings = ZenohSettings(mode=settings.mode, connect=(deploy.router,),
                                 listen=settings.listen, config_file=settings.config_file,
                                 cfg=settings.cfg)
    stop = asyncio.Event()
    install_stop_signals(stop)
    start = args.clock_start if args.clock_start is not None else time.time()
    return await run_process(args.id, deploy, start, settings, stop)


def run(args: argparse.Namespace) -> int:
    configure_logging(args.log_level)
    try:
        return asyncio.run(main(settings_from_args(args), args))
    except ConfigError as error:
        print(f"actor {args.id}: {error}", file=sys.stderr)
        return 2
