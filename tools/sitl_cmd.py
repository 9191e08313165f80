"""`ltlswarm sitl`: run a simulated ArduPilot-like MAVLink copter or rover.

Listens on TCP 127.0.0.1:(5760 + 10·instance) like ArduPilot's SITL; point MAVProxy
(`mavproxy.py --master tcp:127.0.0.1:5760`) or the MAVLink driver at it.
"""

from __future__ import annotations

import argparse
import asyncio
import sys

from ltlswarm.actors.runtime.logs import configure_logging
from ltlswarm.drivers.geo import parse_geo
from ltlswarm.drivers.sitl.server import DEFAULT_HOME, SitlServer, instance_port
from ltlswarm.tools.stop_signals import until_stop_signal


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--type", choices=("copter", "rover"), default="copter",
                        help="copter for helicopters and multirotors, rover for wheeled/tracked")
    parser.add_argument("--instance", "-I", type=int, default=0,
                        help="instance N listens on TCP 5760 + 10*N (default 0)")
    parser.add_argument("--home", default=None,
                        help="home as LAT,LON[,ALT[,HEADING]] as ArduPilot takes it; the heading "
                             "is ignored; write --home=-35.36,... when it starts with a minus "
                             "(default ArduPilot's CMAC)")
    parser.add_argument("--speed", type=float, default=2.0,
                        help="maximum ground speed in m/s (table S2: 2.0)")
    parser.add_argument("--speedup", "--time-scale", dest="speedup", type=float, default=1.0,
                        help="simulated seconds per wall second (default 1)")
    parser.add_argument("--battery-mah", type=float, default=10_000.0,
                        help="battery capacity in mAh (default 10000: a copter flies ~10 "
                             "simulated minutes at 15 m/s)")
    parser.add_argument("--log-level", default="info",
                        help="debug, info, warning or error (JSON lines on stderr)")
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default loopback)")
    parser.add_argument("--port", type=int, default=None, help="override the TCP port")
    parser.add_argument("--sysid", type=int, default=None,
                        help="MAVLink system id (default instance+1)")
    parser.add_argument("--udp-out", action="append", default=[], metavar="HOST:PORT",
                        help="also send to a ground station at HOST:PORT (it uses udpin:)")
    parser.add_argument("--udp-in", action="append", default=[], metavar="HOST:PORT",
                        help="also listen for a ground station on UDP HOST:PORT (udpout:)")


async def serve(args: argparse.Namespace) -> None:
    home = parse_geo(args.home) if args.home else DEFAULT_HOME
    server = SitlServer(args.type, args.instance, home=home, speed=args.speed,
                        speedup=args.speedup, host=args.host, port=args.port, sysid=args.sysid,
                        battery_mah=args.battery_mah)
    await server.start()
    for endpoint in args.udp_out:
        await server.add_udp(endpoint, listen=False)
    for endpoint in args.udp_in:
        await server.add_udp(endpoint, listen=True)
    print(f"sitl {args.type} instance {args.instance} sysid {server.sysid} listening on "
          f"tcp:{args.host}:{server.port} (speedup {args.speedup})", flush=True)
    try:
        await until_stop_signal()
    finally:
        await server.close()


def run(args: argparse.Namespace) -> int:
    try:
        configure_logging(args.log_level)
        if args.port is None:
            instance_port(args.instance)
        if args.home:
            parse_geo(args.home)
        if not args.speed > 0 or not args.speedup > 0 or not args.battery_mah > 0:
            raise ValueError("--speed, --speedup and --battery-mah must be positive")
        asyncio.run(serve(args))
    except (ValueError, OSError) as exc:
        print(f"ltlswarm sitl: {exc}", file=sys.stderr)
        return 2
    return 0
