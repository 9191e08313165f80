"""The ground-station side of the MAVLink mission upload, as a coroutine.

`upload(send, inbox, items, ...)`: send MISSION_COUNT, answer each MISSION_REQUEST_INT
(or legacy MISSION_REQUEST) with the MISSION_ITEM_INT it asks for, finish on
MISSION_ACK. A silent vehicle gets the last message again; after `retries` silent
timeouts in a row the upload fails with a reason.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from ltlswarm.drivers.base import wait_for

NAV_WAYPOINT = mavlink.MAV_CMD_NAV_WAYPOINT
FRAME_RELATIVE_ALT_INT = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


@dataclass(frozen=True)
class Waypoint:
    """One mission item in geodetic terms."""

    lat: float
    lon: float
    rel_alt: float
    """Altitude above home, metres."""
    command: int = NAV_WAYPOINT
    accept_radius: float = 0.5
    hold_s: float = 0.0


class MissionUploadError(Exception):
    """The vehicle refused or never completed the upload."""


def _result_name(result: int) -> str:
    entry = mavlink.enums["MAV_MISSION_RESULT"].get(result)
    return entry.name if entry is not None else str(result)


async def upload(send: Callable[..., None], inbox: asyncio.Queue[Any], target: tuple[int, int],
                 items: list[Waypoint], *, timeout: float = 1.5, retries: int = 5) -> None:
    """Upload `items` (item 0 is home); raise MissionUploadError with a reason."""
    while not inbox.empty():
        inbox.get_nowait()
    system, component = target

    def send_item(seq: int) -> None:
        item = items[seq]
        send("mission_item_int", system, component, seq, FRAME_RELATIVE_ALT_INT, item.command,
             0, 1, item.hold_s, item.accept_radius, 0.0, float("nan"),
             round(item.lat * 1e7), round(item.lon * 1e7), item.rel_alt,
             mavlink.MAV_MISSION_TYPE_MISSION)

    def resend_last() -> None:
        if last_sent is None:
            send("mission_count", system, component, len(items), mavlink.MAV_MISSION_TYPE_MISSION)
        else:
            send_item(last_sent)

    last_sent: int | None = None
    silent = 0
    resend_last()
    while True:
        try:
            msg = await wait_for(inbox.get(), timeout)
        except TimeoutError:
            silent += 1
            if silent > retries:
                raise MissionUploadError(
                    f"no answer from the vehicle after {retries} retries "
                    f"({'count' if last_sent is None else f'item {last_sent}'} unanswered)"
                ) from None
            resend_last()
            continue
        silent = 0
        kind = msg.get_type()
        if getattr(msg, "mission_type", 0) != mavlink.MAV_MISSION_TYPE_MISSION:
            continue
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            if not 0 <= msg.seq < len(items):
                raise MissionUploadError(f"vehicle asked for item {msg.seq} of {len(items)}")
            last_sent = msg.seq
            send_item(msg.seq)
        elif kind == "MISSION_ACK":
            if msg.type == mavlink.MAV_MISSION_ACCEPTED and last_sent == len(items) - 1:
                return
            if msg.type != mavlink.MAV_MISSION_ACCEPTED:
                raise MissionUploadError(f"vehicle rejected the mission: {_result_name(msg.type)}")
