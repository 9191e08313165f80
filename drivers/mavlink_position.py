"""Where a MAVLink vehicle is: GLOBAL_POSITION_INT and LOCAL_POSITION_NED, checked and combined.

`PositionTracker` turns the two position messages (plus ATTITUDE for heading and
GPS_GLOBAL_ORIGIN for the local frame's geodetic anchor) into world-frame fixes (ENU
metres around the deployment `origin`, as `ltlswarm.drivers.base.Site`):

- **Global fix** (GLOBAL_POSITION_INT): lat/lon/alt converted through `origin`; `height`
  is `relative_alt` (above home). The first valid one sets `home` (and `origin` when
  none was configured).
- **Local fix** (LOCAL_POSITION_NED): north/east/down metres from the vehicle's EKF
  origin. With a geodetic anchor for that origin — `local_origin` as configured, else
  GPS_GLOBAL_ORIGIN when the vehicle sends it, else `home` (ArduPilot's EKF origin is
  where it got its first fix, normally home) — the point goes through the same
  geodetic conversion as a global fix, so both agree. Without any anchor (no GPS, none
  configured) the local frame *is* the world frame: x = east, y = north, z = −down.
  `height` is −down (above the EKF origin).
- **Which one wins:** the global fix while it is fresh (younger than `stale_after` wall
  seconds); otherwise the local fix; a stale global fix only when there is nothing else.
  Speed comes from whichever position message arrived last. Heading: the global fix's
  `hdg` while it is fresh and valid, else ATTITUDE yaw.
- **Bad values are ignored, never published:** non-finite or implausible fields
  (|x|, |y|, |z| > 100 km, speeds > 300 m/s), latitude/longitude out of range or
  exactly (0, 0) (ArduPilot's "no position"), `relative_alt` beyond ±100 km. Each
  `on_*` method returns None when the message was used, or the reason it was not; the
  driver logs the reason and `ignored` counts them per message type.

Pure: no I/O, no clock (the caller passes `now`, monotonic seconds).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from typing import Any

from ltlswarm.drivers.base import Site
from ltlswarm.drivers.geo import GeoPoint, displacement, offset

MAX_LOCAL_M = 100_000.0
MAX_SPEED_MS = 300.0
MAX_REL_ALT_MM = 100_000_000
NO_HEADING = 0xFFFF
MESSAGES = ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "ATTITUDE", "GPS_GLOBAL_ORIGIN")


@dataclass(frozen=True)
class Fix:
    """One position estimate in the world frame."""

    source: str
    """"global" (GLOBAL_POSITION_INT) or "local" (LOCAL_POSITION_NED)."""
    x: float
    """East, metres."""
    y: float
    """North, metres."""
    z: float
    """Up, metres above the origin."""
    height: float
    """Above home (global) or above the EKF origin (local), metres."""
    stamp: float
    """When it arrived (monotonic seconds)."""


def _non_finite(msg: Any, names: tuple[str, ...]) -> list[str]:
    return [name for name in names if not math.isfinite(float(getattr(msg, name)))]


class PositionTracker:
    """Combines the vehicle's position messages; see the module docstring."""

    def __init__(self, origin: GeoPoint | None = None, local_origin: GeoPoint | None = None,
                 stale_after: float = 2.0) -> None:
        if not stale_after > 0:
            raise ValueError(f"stale_after must be positive, got {stale_after!r}")
        self.origin = origin
        self.configured_local_origin = local_origin
        self.reported_local_origin: GeoPoint | None = None
        self.stale_after = stale_after
        self.home: GeoPoint | None = None
        self.global_fix: Fix | None = None
        self.local_fix: Fix | None = None
        self.global_heading: float | None = None
        self.attitude_heading: float | None = None
        self.speed = 0.0
        self.ignored: Counter[str] = Counter()

    # -- frames ----------------------------------------------------------------------
    @property
    def local_anchor(self) -> GeoPoint | None:
        """Geodetic position of the vehicle's local NED origin, when known."""
        return self.configured_local_origin or self.reported_local_origin or self.home

    def local_to_world(self, north: float, east: float, down: float) -> tuple[float, float, float]:
        """World (x, y, z) of a point given in the vehicle's local NED frame."""
        anchor = self.local_anchor
        if anchor is None or self.origin is None:
            return east, north, -down
        n, e, u = displacement(self.origin, offset(anchor, north, east, -down))
        return e, n, u

    def world_to_local(self, site: Site) -> tuple[float, float, float]:
        """(north, east, up) of a world site in the vehicle's local frame (up above its origin)."""
        anchor = self.local_anchor
        if anchor is None or self.origin is None:
            return site.y, site.x, site.z
        north, east, up = displacement(anchor, offset(self.origin, site.y, site.x, site.z))
        return north, east, up

    def site_geo(self, site: Site, cruise_altitude: float) -> tuple[float, float, float]:
        """(lat, lon, height above home) of a world site; z <= 0 flies at `cruise_altitude`."""
        assert self.origin is not None and self.home is not None
        point = offset(self.origin, site.y, site.x, site.z)
        height = (point.alt - self.home.alt) if site.z > 0 else cruise_altitude
        return point.lat, point.lon, height

    def site_height(self, site: Site, cruise_altitude: float, now: float) -> float:
        """Target height of a site in the frame `current(now).height` is measured in."""
        if self.has_global(now):
            return self.site_geo(site, cruise_altitude)[2]
        return self.world_to_local(site)[2] if site.z > 0 else cruise_altitude

    # -- which fix -------------------------------------------------------------------
    def has_global(self, now: float) -> bool:
        """A global fix younger than `stale_after`, and a home to relate altitudes to."""
        fix = self.global_fix
        return fix is not None and self.home is not None and now - fix.stamp <= self.stale_after

    def current(self, now: float) -> Fix | None:
        """The fix to publish: fresh global, else local, else stale global, else None."""
        if self.has_global(now):
            return self.global_fix
        return self.local_fix or self.global_fix

    def heading(self, now: float) -> float | None:
        if self.has_global(now) and self.global_heading is not None:
            return self.global_heading
        return self.attitude_heading if self.attitude_heading is not None else self.global_heading

    # -- messages --------------------------------------------------------------------
    def take(self, msg: Any, now: float) -> str | None:
        """Take one of MESSAGES; None if used, else the reason it was ignored."""
        kind = msg.get_type()
        if kind == "GLOBAL_POSITION_INT":
            return self.on_global(msg, now)
        if kind == "LOCAL_POSITION_NED":
            return self.on_local(msg, now)
        if kind == "ATTITUDE":
            return self.on_attitude(msg)
        return self.on_global_origin(msg)

    def _ignore(self, kind: str, reason: str) -> str:
        self.ignored[kind] += 1
        return f"{kind}: {reason}"

    def on_global(self, msg: Any, now: float) -> str | None:
        """Take a GLOBAL_POSITION_INT; None if used, else why not."""
        kind = "GLOBAL_POSITION_INT"
        lat, lon = msg.lat / 1e7, msg.lon / 1e7
        if msg.lat == 0 and msg.lon == 0:
            return self._ignore(kind, "no position (lat = lon = 0)")
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
            return self._ignore(kind, f"latitude/longitude out of range ({lat}, {lon})")
        if abs(msg.relative_alt) > MAX_REL_ALT_MM:
            return self._ignore(kind, f"implausible relative_alt ({msg.relative_alt} mm)")
        point = GeoPoint(lat, lon, msg.alt / 1000.0)
        height = msg.relative_alt / 1000.0
        if self.home is None:
            self.home = GeoPoint(lat, lon, point.alt - height)
            if self.origin is None:
                self.origin = self.home
        assert self.origin is not None
        north, east, up = displacement(self.origin, point)
        self.global_fix = Fix("global", east, north, up, height, now)
        if msg.hdg != NO_HEADING:
            self.global_heading = (msg.hdg / 100.0) % 360.0
        self.speed = math.hypot(msg.vx, msg.vy) / 100.0
        return None

    def on_local(self, msg: Any, now: float) -> str | None:
        """Take a LOCAL_POSITION_NED; None if used, else why not."""
        kind = "LOCAL_POSITION_NED"
        bad = _non_finite(msg, ("x", "y", "z", "vx", "vy", "vz"))
        if bad:
            return self._ignore(kind, f"non-finite {', '.join(bad)}")
        if max(abs(msg.x), abs(msg.y), abs(msg.z)) > MAX_LOCAL_M:
            return self._ignore(kind, f"implausible position ({msg.x}, {msg.y}, {msg.z}) m")
        if max(abs(msg.vx), abs(msg.vy), abs(msg.vz)) > MAX_SPEED_MS:
            return self._ignore(kind, f"implausible velocity ({msg.vx}, {msg.vy}, {msg.vz}) m/s")
        x, y, z = self.local_to_world(float(msg.x), float(msg.y), float(msg.z))
        self.local_fix = Fix("local", x, y, z, -float(msg.z), now)
        self.speed = math.hypot(msg.vx, msg.vy)
        return None

    def on_attitude(self, msg: Any) -> str | None:
        """Take an ATTITUDE (yaw becomes the fallback heading); None if used, else why not."""
        if not math.isfinite(msg.yaw):
            return self._ignore("ATTITUDE", "non-finite yaw")
        self.attitude_heading = math.degrees(msg.yaw) % 360.0
        return None

    def on_global_origin(self, msg: Any) -> str | None:
        """Take a GPS_GLOBAL_ORIGIN (the EKF origin's geodetic position)."""
        lat, lon = msg.latitude / 1e7, msg.longitude / 1e7
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0) or (lat == 0 and lon == 0):
            return self._ignore("GPS_GLOBAL_ORIGIN", f"invalid origin ({lat}, {lon})")
        self.reported_local_origin = GeoPoint(lat, lon, msg.altitude / 1000.0)
        return None
