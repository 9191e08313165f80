"""UDP links for the simulated vehicle, as ArduPilot's `--serial1 udpclient:` offers.

- `udp_client(server, host, port)`: the vehicle sends to a ground station listening on
  HOST:PORT (the driver then uses `udpin:HOST:PORT`), and reads what comes back.
- `udp_server(server, host, port)`: the vehicle listens on HOST:PORT and answers the
  last peer that wrote to it (the driver uses `udpout:HOST:PORT`).

Each becomes one `GcsLink` (its own telemetry rates and mission state), fed datagram by
datagram; a UDP writer looks enough like an asyncio StreamWriter for `GcsLink`.
"""

from __future__ import annotations

import asyncio
from typing import Any, Protocol

import structlog

from ltlswarm.drivers.sitl.link import GcsLink, VehicleHost

log = structlog.get_logger(__name__)


class LinkServer(VehicleHost, Protocol):
    """A simulator that keeps the set of its live links (`SitlServer`)."""

    links: set[GcsLink]


class UdpWriter:
    """StreamWriter look-alike over a datagram transport."""

    def __init__(self, transport: asyncio.DatagramTransport, peer: tuple[str, int] | None
                 ) -> None:
        self.transport = transport
        self.peer = peer

    def write(self, data: bytes) -> None:
        if self.peer is not None and not self.transport.is_closing():
            self.transport.sendto(data, self.peer)

    def is_closing(self) -> bool:
        return self.transport.is_closing()

    def close(self) -> None:
        self.transport.close()

    def get_extra_info(self, name: str) -> Any:
        return self.peer if name == "peername" else self.transport.get_extra_info(name)


class _Protocol(asyncio.DatagramProtocol):
    def __init__(self, server: LinkServer, follow_sender: bool,
                 peer: tuple[str, int] | None) -> None:
        self.server = server
        self.follow_sender = follow_sender
        self.peer = peer
        self.link: Any = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        writer = UdpWriter(transport, self.peer)  # type: ignore[arg-type]
        self.link = GcsLink(self.server, None, writer)  # type: ignore[arg-type]
        self.server.links.add(self.link)

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        if self.follow_sender:
            self.link.writer.peer = addr
        self.link.feed(data)

    def error_received(self, exc: Exception) -> None:
        log.debug("udp_error", error=str(exc))  # e.g. nobody listening yet: keep sending

    def connection_lost(self, exc: Exception | None) -> None:
        self.server.links.discard(self.link)


async def udp_client(server: LinkServer, host: str, port: int) -> None:
    """Send to a ground station at host:port."""
    loop = asyncio.get_running_loop()
    await loop.create_datagram_endpoint(lambda: _Protocol(server, False, (host, port)),
                                        local_addr=("127.0.0.1", 0))


async def udp_server(server: LinkServer, host: str, port: int) -> int:
    """Listen on host:port; returns the bound port."""
    loop = asyncio.get_running_loop()
    transport, _ = await loop.create_datagram_endpoint(lambda: _Protocol(server, True, None),
                                                       local_addr=(host, port))
    return transport.get_extra_info("sockname")[1]
