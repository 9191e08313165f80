"""`ltlswarm watch 'KEYEXPR'`: print decoded messages, one JSON line each.

Each line is `{"key": ..., "type": <tag>, ...fields}`; a payload that is not a valid
message prints as `{"key": ..., "type": "invalid", "reason": ..., "field": ...}` and the
watch goes on. `--liveliness` prints token changes instead (`{"key": ..., "alive": true}`),
with the tokens already present first. By default it connects as a client to
tcp/127.0.0.1:7447, where both `ltlswarm swarm` and the deploy router listen.

    ltlswarm watch 'ltlswarm/demo/**'
    ltlswarm watch 'ltlswarm/demo/alive/**' --liveliness
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import sys
from typing import TextIO

from ltlswarm.actors.runtime.bus import ZenohBus
from ltlswarm.actors.runtime.bus_types import BusSample, ZenohSettings
from ltlswarm.actors.runtime.logs import configure_logging
from ltlswarm.protocols.codec import describe_payload
from ltlswarm.tools.arg_types import count_at_least, non_negative_seconds
from ltlswarm.tools.stop_signals import install_stop_signals
from ltlswarm.tools.zenoh_args import DEFAULT_ROUTER, add_zenoh_arguments, settings_from_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("key_expr", help="Zenoh key expression, e.g. 'ltlswarm/demo/**'")
    parser.add_argument(
        "--liveliness", action="store_true", help="watch liveliness tokens instead of samples"
    )
    parser.add_argument("--count", type=count_at_least(0), default=0, help="stop after N lines")
    parser.add_argument(
        "--duration", type=non_negative_seconds, default=0.0, help="stop after S seconds"
    )
    parser.add_argument("--log-level", default="warning", help="JSON log level on stderr")
    add_zenoh_arguments(parser, default_mode="client", default_connect=(DEFAULT_ROUTER,))


def sample_line(sample: BusSample) -> str:
    """The JSON line for one sample."""
    if sample.kind == "delete":
        return json.dumps({"key": sample.key, "type": "delete"})
    described = json.loads(describe_payload(sample.payload))
    return json.dumps({"key": sample.key, **described}, separators=(",", ":"))


async def main(
    settings: ZenohSettings,
    key_expr: str,
    liveliness: bool,
    count: int,
    duration: float,
    out: TextIO = sys.stdout,
) -> int:
    """Print lines until a stop signal, `count` lines or `duration` seconds."""
    stop = asyncio.Event()
    install_stop_signals(stop)
    printed = 0

    def emit(line: str) -> None:
        nonlocal printed
        if stop.is_set():
            return
        print(line, file=out, flush=True)
        printed += 1
        if count and printed >= count:
            stop.set()

    try:
        bus = await ZenohBus.open(settings)
    except Exception as error:  # zenoh raises its own ZError
        where = ", ".join(settings.connect or settings.listen)
        print(f"watch: cannot open the Zenoh session ({error}); is anything on {where}?",
              file=sys.stderr)
        return 2
    try:
        if liveliness:
            bus.subscribe_liveliness(
                key_expr, lambda key, alive: emit(json.dumps({"key": key, "alive": alive}))
            )
        else:
            bus.subscribe(key_expr, lambda sample: emit(sample_line(sample)))
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(stop.wait(), duration or None)
    finally:
        await bus.close()
    return 0


def run(args: argparse.Namespace) -> int:
    configure_logging(args.log_level)
    return asyncio.run(
        main(settings_from_args(args), args.key_expr, args.liveliness, args.count, args.duration)
    )
