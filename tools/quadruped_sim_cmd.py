"""`ltlswarm quadruped-sim`: run a simulated quadruped behind the TCP bridge protocol."""

from __future__ import annotations

import argparse
import asyncio
import math
import sys
from dataclasses import replace

from ltlswarm.actors.runtime.logs import configure_logging
from ltlswarm.drivers.quadruped.codec import DEFAULT_LIMITS
from ltlswarm.drivers.quadruped.server import DEFAULT_PORT, QuadrupedServer
from ltlswarm.tools.stop_signals import until_stop_signal


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--port", type=int, default=DEFAULT_PORT,
                        help=f"TCP port (default {DEFAULT_PORT})")
    parser.add_argument("--log-level", default="info",
                        help="debug, info, warning or error (JSON lines on stderr)")
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default loopback)")
    parser.add_argument("--speedup", "--time-scale", dest="speedup", type=float, default=1.0,
                        help="simulated seconds per wall second (default 1)")
    parser.add_argument("--x", type=float, default=0.0, help="start east, metres")
    parser.add_argument("--y", type=float, default=0.0, help="start north, metres")
    parser.add_argument("--yaw", type=float, default=0.0, help="start yaw, rad CCW from east")
    parser.add_argument("--max-speed", type=float, default=DEFAULT_LIMITS.vx,
                        help=f"forward speed limit, m/s (default {DEFAULT_LIMITS.vx:g}, table S2)")


async def serve(args: argparse.Namespace) -> None:
    server = QuadrupedServer(host=args.host, port=args.port, speedup=args.speedup,
                             x=args.x, y=args.y, yaw=args.yaw,
                             limits=replace(DEFAULT_LIMITS, vx=args.max_speed))
    await server.start()
    print(f"quadruped-sim listening on {args.host}:{server.port} (speedup {args.speedup})",
          flush=True)
    try:
        await until_stop_signal()
    finally:
        await server.close()


def run(args: argparse.Namespace) -> int:
    try:
        configure_logging(args.log_level)
        if not math.isfinite(args.max_speed) or args.max_speed <= 0:
            raise ValueError(f"--max-speed must be a positive number, got {args.max_speed!r}")
        asyncio.run(serve(args))
    except (ValueError, OSError) as exc:
        print(f"ltlswarm quadruped-sim: {exc}", file=sys.stderr)
        return 2
    return 0
