"""The one Zenoh option chain every ltlswarm tool takes (as in the zenoh-python examples).

    --mode {peer,client,router} --connect ENDPOINT... --listen ENDPOINT...
    --config FILE --cfg KEY:VALUE... [--multicast-scouting]

`add_zenoh_arguments(parser, ...)` declares them; `settings_from_args(args)` turns them into
`ltlswarm.actors.runtime.bus_types.ZenohSettings`, which the Zenoh adapter applies in one
order: file, mode, connect, listen, scouting, then every --cfg (so --cfg wins). Tools keep
their `main(settings, ...)` apart from argument parsing.
"""

from __future__ import annotations

import argparse

from ltlswarm.actors.runtime.bus_types import ZenohSettings

DEFAULT_ROUTER = "tcp/127.0.0.1:7447"


def add_zenoh_arguments(
    parser: argparse.ArgumentParser,
    *,
    default_mode: str = "peer",
    default_connect: tuple[str, ...] = (),
    default_listen: tuple[str, ...] = (),
) -> None:
    """Add the Zenoh option group to `parser`."""
    group = parser.add_argument_group("zenoh")
    group.add_argument(
        "--mode",
        choices=["peer", "client", "router"],
        default=default_mode,
        help=f"session mode (default: {default_mode})",
    )
    group.add_argument(
        "-e",
        "--connect",
        action="append",
        default=None,
        metavar="ENDPOINT",
        help=f"endpoint to connect to, repeatable (default: {list(default_connect) or 'none'})",
    )
    group.add_argument(
        "-l",
        "--listen",
        action="append",
        default=None,
        metavar="ENDPOINT",
        help=f"endpoint to listen on, repeatable (default: {list(default_listen) or 'none'})",
    )
    group.add_argument(
        "-c",
        "--config",
        default=None,
        metavar="FILE",
        help="zenoh JSON5 configuration file, applied first",
    )
    group.add_argument(
        "--cfg",
        type=_cfg_item,
        action="append",
        default=[],
        metavar="KEY:VALUE",
        help="zenoh config override as PATH:JSON5 (e.g. 'scouting/multicast/enabled:false')",
    )
    group.add_argument(
        "--multicast-scouting",
        action="store_true",
        help="enable multicast scouting (off by default)",
    )
    parser.set_defaults(
        _zenoh_default_connect=default_connect, _zenoh_default_listen=default_listen
    )


def _cfg_item(text: str) -> str:
    """argparse type of --cfg: refuses an item without KEY: at parse time (exit 2)."""
    try:
        parse_cfg([text])
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    return text


def parse_cfg(items: list[str]) -> tuple[tuple[str, str], ...]:
    """Split each KEY:VALUE at its first colon; raise ValueError naming a bad item."""
    pairs = []
    for item in items:
        path, sep, value = item.partition(":")
        if not sep or not path:
            raise ValueError(f"--cfg {item!r}: expected KEY:VALUE")
        pairs.append((path, value))
    return tuple(pairs)


def settings_from_args(args: argparse.Namespace) -> ZenohSettings:
    """The ZenohSettings the parsed options describe."""
    connect = tuple(args.connect) if args.connect else tuple(args._zenoh_default_connect)
    listen = tuple(args.listen) if args.listen else tuple(args._zenoh_default_listen)
    return ZenohSettings(
        mode=args.mode,
        connect=connect,
        listen=listen,
        config_file=args.config,
        cfg=parse_cfg(args.cfg),
        multicast_scouting=args.multicast_scouting,
    )
