"""`ltlswarm router`: an embedded Zenoh router (a zenoh-python session in router mode).

Listens on tcp/127.0.0.1:7447 unless told otherwise (the usual --mode/--connect/--listen/
--config/--cfg chain applies), prints one `router: listening on ...` line when ready, and
runs until SIGINT/SIGTERM, then closes the session. A real `zenohd` on the same endpoint
serves the same purpose; nothing else in ltlswarm depends on which one runs.
"""

from __future__ import annotations

import argparse
import asyncio
import sys

from ltlswarm.actors.runtime.bus import ZenohBus
from ltlswarm.actors.runtime.bus_types import ZenohSettings
from ltlswarm.actors.runtime.logs import configure_logging
from ltlswarm.tools.stop_signals import install_stop_signals
from ltlswarm.tools.zenoh_args import DEFAULT_ROUTER, add_zenoh_arguments, settings_from_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--log-level", default="warning", help="JSON log level on stderr")
    add_zenoh_arguments(parser, default_mode="router", default_listen=(DEFAULT_ROUTER,))


async def main(settings: ZenohSettings) -> int:
    """Run the router until a stop signal."""
    stop = asyncio.Event()
    install_stop_signals(stop)
    try:
        bus = await ZenohBus.open(settings)
    except Exception as error:
        print(
            f"router: cannot start ({error}); is {', '.join(settings.listen)} in use?",
            file=sys.stderr,
        )
        return 2
    try:
        print(f"router: listening on {', '.join(settings.listen)} (zid {bus.zid})", flush=True)
        await stop.wait()
    finally:
        await bus.close()
    print("router: stopped", flush=True)
    return 0


def run(args: argparse.Namespace) -> int:
    configure_logging(args.log_level)
    return asyncio.run(main(settings_from_args(args)))
