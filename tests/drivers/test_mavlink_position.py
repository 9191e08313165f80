"""PositionTracker: GLOBAL_POSITION_INT and LOCAL_POSITION_NED decoded, checked and combined."""

from __future__ import annotations

import math
import random

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from ltlswarm.drivers.base import Site
from ltlswarm.drivers.geo import GeoPoint, displacement, offset
from ltlswarm.drivers.mavlink_position import PositionTracker

HOME = GeoPoint(-35.363261, 149.165230, 584.0)


def global_msg(point: GeoPoint, home: GeoPoint, v_north: float = 0.0, v_east: float = 0.0,
               hdg: int = 9000) -> object:
    return mavlink.MAVLink_global_position_int_message(
        0, round(point.lat * 1e7), round(point.lon * 1e7), round(point.alt * 1000),
        round((point.alt - home.alt) * 1000), round(v_north * 100), round(v_east * 100), 0, hdg)


def local_msg(north: float, east: float, down: float, vn: float = 0.0, ve: float = 0.0,
              vd: float = 0.0) -> object:
    return mavlink.MAVLink_local_position_ned_message(0, north, east, down, vn, ve, vd)


def test_global_and_local_fixes_agree_with_the_true_position() -> None:
    """Oracle: a vehicle at a random NED offset from home, seen through both messages, lands
    at the same world point as geo.displacement(origin, truth) computes (within 2 cm)."""
    rng = random.Random(5)
    for _ in range(200):
        home = GeoPoint(rng.uniform(-60, 60), rng.uniform(-179, 179), rng.uniform(0, 2000))
        origin = offset(home, rng.uniform(-300, 300), rng.uniform(-300, 300),
                        rng.uniform(-20, 20))
        tracker = PositionTracker(origin)
        assert tracker.on_global(global_msg(home, home), 0.0) is None  # learns home
        north, east, up = (rng.uniform(-500, 500), rng.uniform(-500, 500), rng.uniform(0, 60))
        truth = offset(home, north, east, up)
        t_north, t_east, t_up = displacement(origin, truth)
        assert tracker.on_global(global_msg(truth, home), 1.0) is None
        assert tracker.on_local(local_msg(north, east, -up), 1.0) is None
        for fix in (tracker.global_fix, tracker.local_fix):
            assert fix is not None
            assert math.dist((fix.x, fix.y, fix.z), (t_east, t_north, t_up)) < 0.02
            assert abs(fix.height - up) < 0.002


def test_world_to_local_inverts_local_to_world() -> None:
    """world_to_local(local_to_world(p)) == p, with and without a geodetic anchor."""
    rng = random.Random(8)
    anchored = PositionTracker(offset(HOME, 40, -25, 3), local_origin=HOME)
    bare = PositionTracker()
    for tracker in (anchored, bare):
        for _ in range(100):
            ned = (rng.uniform(-800, 800), rng.uniform(-800, 800), rng.uniform(-80, 0))
            x, y, z = tracker.local_to_world(*ned)
            north, east, up = tracker.world_to_local(Site(x, y, z))
            assert math.dist((north, east, -up), ned) < 1e-6
    assert bare.local_to_world(3.0, 4.0, -5.0) == (4.0, 3.0, 5.0)  # no anchor: local = world


def test_fresh_global_preferred_local_when_stale_speed_from_newest() -> None:
    """Global wins while fresh; after stale_after the local fix is published; speed follows
    whichever position message arrived last."""
    tracker = PositionTracker(HOME, stale_after=2.0)
    assert tracker.current(0.0) is None
    assert tracker.on_local(local_msg(1.0, 2.0, -3.0, vn=0.3, ve=0.4), 0.0) is None
    current = tracker.current(0.0)
    assert current is not None and current.source == "local" and tracker.speed == pytest.approx(0.5)
    assert tracker.on_global(global_msg(offset(HOME, 1.0, 2.0, 3.0), HOME, 3.0, 4.0), 0.5) is None
    current = tracker.current(1.0)
    assert current is not None and current.source == "global" and tracker.has_global(1.0)
    assert tracker.speed == pytest.approx(5.0)
    assert tracker.heading(1.0) == pytest.approx(90.0)
    assert tracker.on_local(local_msg(1.0, 2.0, -3.0, vn=0.6, ve=0.8), 1.2) is None
    assert tracker.speed == pytest.approx(1.0)
    current = tracker.current(3.0)
    assert current is not None and current.source == "local" and not tracker.has_global(3.0)
    assert tracker.on_attitude(mavlink.MAVLink_attitude_message(0, 0, 0, -math.pi / 2, 0, 0, 0)) \
        is None
    assert tracker.heading(3.0) == pytest.approx(270.0)  # stale global: attitude yaw


def test_gps_global_origin_anchors_the_local_frame() -> None:
    """A reported EKF origin (GPS_GLOBAL_ORIGIN) is used for local fixes instead of home."""
    ekf_origin = offset(HOME, 10.0, 0.0, 0.0)
    tracker = PositionTracker(HOME)
    message = mavlink.MAVLink_gps_global_origin_message(
        round(ekf_origin.lat * 1e7), round(ekf_origin.lon * 1e7), round(ekf_origin.alt * 1000))
    assert tracker.on_global_origin(message) is None
    assert tracker.on_local(local_msg(0.0, 0.0, 0.0), 0.0) is None
    assert tracker.local_fix is not None and tracker.local_fix.y == pytest.approx(10.0, abs=0.02)
    zero = mavlink.MAVLink_gps_global_origin_message(0, 0, 0)
    assert tracker.on_global_origin(zero) is not None


NAN = float("nan")
BAD_LOCAL = [
    (local_msg(NAN, 1.0, -2.0, vn=NAN), "non-finite x, vx"),
    (local_msg(1.0, float("inf"), -2.0), "non-finite y"),
    (local_msg(1.0, 2.0, NAN), "non-finite z"),
    (local_msg(1e9, 0.0, 0.0), "implausible position"),
    (local_msg(0.0, 0.0, 0.0, vn=5e3), "implausible velocity"),
]
BAD_GLOBAL = [
    (mavlink.MAVLink_global_position_int_message(0, 950_000_000, 10, 0, 0, 0, 0, 0, 0),
     "out of range"),
    (mavlink.MAVLink_global_position_int_message(0, 10, 1_900_000_000, 0, 0, 0, 0, 0, 0),
     "out of range"),
    (mavlink.MAVLink_global_position_int_message(0, 0, 0, 584_000, 0, 0, 0, 0, 0), "no position"),
    (mavlink.MAVLink_global_position_int_message(0, -353632610, 1491652300, 0, 2_000_000_000,
                                                 0, 0, 0, 0), "relative_alt"),
]


@pytest.mark.parametrize(("message", "reason"), BAD_LOCAL + BAD_GLOBAL)
def test_invalid_position_messages_are_ignored_with_a_reason(message: object, reason: str) -> None:
    """Garbage fields (NaN, inf, out of range, no fix) are refused with a reason; the
    previous fixes, home and speed stay as they were."""
    tracker = PositionTracker()
    assert tracker.on_local(local_msg(1.0, 2.0, -3.0), 0.0) is None
    before = (tracker.local_fix, tracker.global_fix, tracker.home, tracker.speed)
    kind = message.get_type()  # type: ignore[attr-defined]
    handler = tracker.on_local if kind == "LOCAL_POSITION_NED" else tracker.on_global
    result = handler(message, 1.0)
    assert result is not None and result.startswith(kind) and reason in result
    assert (tracker.local_fix, tracker.global_fix, tracker.home, tracker.speed) == before
    assert tracker.ignored[kind] == 1
    bad_yaw = mavlink.MAVLink_attitude_message(0, 0, 0, NAN, 0, 0, 0)
    assert tracker.on_attitude(bad_yaw) == "ATTITUDE: non-finite yaw"
    assert tracker.attitude_heading is None


def test_stale_after_must_be_positive() -> None:
    """A non-positive or NaN freshness window is an error naming it."""
    for value in (0.0, -1.0, NAN):
        with pytest.raises(ValueError, match="stale_after"):
            PositionTracker(stale_after=value)


def test_config_keys_for_local_position() -> None:
    """make_driver takes local_origin (any origin form) and position_timeout; a bad timeout
    is an error naming it."""
    from ltlswarm.drivers.config import make_driver
    from ltlswarm.drivers.mavlink_driver import MavlinkDriver

    driver = make_driver({"id": "indoor", "driver": "mavlink", "connection": "tcp:127.0.0.1:5760",
                          "local_origin": "-35.36,149.16,580", "position_timeout": 1.5})
    assert isinstance(driver, MavlinkDriver)
    assert driver.positions.configured_local_origin == GeoPoint(-35.36, 149.16, 580.0)
    assert driver.positions.stale_after == 1.5 and driver.home is None
    for bad in (0, -2.0, float("nan")):
        with pytest.raises(ValueError, match="position_timeout"):
            make_driver({"driver": "mavlink", "connection": "tcp:127.0.0.1:5760",
                         "position_timeout": bad})
