"""Flat-earth conversions between geodetic coordinates and a local metric frame.

The world frame of ltlswarm is local ENU (x east, y north, z up, metres) around a
geodetic origin. MAVLink speaks latitude/longitude (GLOBAL_INT, degrees × 1e7) and
local NED; these helpers convert. The equirectangular approximation is accurate to
centimetres over the few kilometres a site spans.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

EARTH_RADIUS_M = 6_378_137.0


@dataclass(frozen=True)
class GeoPoint:
    """A geodetic position."""

    lat: float
    """Latitude in degrees."""
    lon: float
    """Longitude in degrees."""
    alt: float = 0.0
    """Altitude above mean sea level in metres."""


def offset(origin: GeoPoint, north: float, east: float, up: float = 0.0) -> GeoPoint:
    """The point `north`/`east`/`up` metres away from `origin`."""
    lat = origin.lat + math.degrees(north / EARTH_RADIUS_M)
    lon = origin.lon + math.degrees(east / (EARTH_RADIUS_M * math.cos(math.radians(origin.lat))))
    return GeoPoint(lat, lon, origin.alt + up)


def displacement(origin: GeoPoint, point: GeoPoint) -> tuple[float, float, float]:
    """(north, east, up) metres from `origin` to `point`."""
    north = math.radians(point.lat - origin.lat) * EARTH_RADIUS_M
    east = (math.radians(point.lon - origin.lon) * EARTH_RADIUS_M
            * math.cos(math.radians(origin.lat)))
    return north, east, point.alt - origin.alt


def parse_geo(text: str) -> GeoPoint:
    """Parse "LAT,LON[,ALT[,HEADING]]" (heading ignored); ValueError naming the problem."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) < 2 or len(parts) > 4:
        raise ValueError(f"expected LAT,LON[,ALT[,HEADING]], got {text!r}")
    try:
        values = [float(p) for p in parts]
    except ValueError as exc:
        raise ValueError(f"non-numeric coordinate in {text!r}") from exc
    lat, lon = values[0], values[1]
    if not -90.0 <= lat <= 90.0 or not -180.0 <= lon <= 180.0:
        raise ValueError(f"latitude/longitude out of range in {text!r}")
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"non-finite coordinate in {text!r}")
    return GeoPoint(lat, lon, values[2] if len(values) > 2 else 0.0)
