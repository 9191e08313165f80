"""Unit tests of the simulated vehicle's autopilot rules and physics (no I/O)."""

from __future__ import annotations

import math

import pytest

from ltlswarm.drivers.geo import GeoPoint, displacement, offset
from ltlswarm.drivers.sitl.vehicle import (
    NAV_TAKEOFF,
    NAV_WAYPOINT,
    Battery,
    MissionItem,
    Refusal,
    SimVehicle,
    battery_for,
)

HOME = GeoPoint(-35.363261, 149.165230, 584.0)


def run(vehicle: SimVehicle, seconds: float, dt: float = 0.1) -> None:
    for _ in range(round(seconds / dt)):
        vehicle.step(dt)


def flying_copter(altitude: float = 10.0) -> SimVehicle:
    vehicle = SimVehicle("copter", HOME)
    vehicle.set_mode("GUIDED")
    vehicle.arm()
    vehicle.takeoff(altitude)
    run(vehicle, altitude / vehicle.climb_speed + 2)
    return vehicle


def test_geo_offset_roundtrip() -> None:
    """offset() and displacement() invert each other to the millimetre over kilometres."""
    for north, east in [(0, 0), (1000, -2500), (-3000, 40), (12.5, 0.3)]:
        north2, east2, up = displacement(HOME, offset(HOME, north, east, 7))
        assert math.isclose(north2, north, abs_tol=1e-3)
        assert math.isclose(east2, east, abs_tol=1e-3)
        assert math.isclose(up, 7)


def test_takeoff_refused_unless_armed_in_guided() -> None:
    """Takeoff needs GUIDED and armed, as on ArduPilot; reasons name the missing condition."""
    vehicle = SimVehicle("copter", HOME)
    with pytest.raises(Refusal, match="not GUIDED"):
        vehicle.takeoff(10)
    vehicle.set_mode("GUIDED")
    with pytest.raises(Refusal, match="not armed"):
        vehicle.takeoff(10)
    vehicle.arm()
    vehicle.takeoff(10)
    run(vehicle, 10)
    assert math.isclose(vehicle.altitude, 10, abs_tol=0.01)
    with pytest.raises(Refusal, match="already flying"):
        vehicle.takeoff(10)


def test_rover_has_no_takeoff_and_arming_refused_in_rtl() -> None:
    """A rover refuses takeoff; arming is refused in RTL."""
    rover = SimVehicle("rover", HOME)
    rover.set_mode("RTL")
    with pytest.raises(Refusal, match="not armable"):
        rover.arm()
    rover.set_mode("GUIDED")
    rover.arm()
    with pytest.raises(Refusal, match="rover"):
        rover.takeoff(5)


def test_speed_limit_holds() -> None:
    """The vehicle never moves faster than its max speed (2 m/s by default)."""
    vehicle = flying_copter()
    vehicle.set_position_target(100, 0, -10)
    start = vehicle.north
    run(vehicle, 10)
    assert math.isclose(vehicle.north - start, 20.0, rel_tol=1e-6)
    assert vehicle.ground_speed <= 2.0 + 1e-9


def test_guided_target_reached_exactly() -> None:
    """A guided position target is reached (kinematic model, no overshoot)."""
    vehicle = flying_copter()
    vehicle.set_position_target(-7, 12, -15)
    run(vehicle, 20)
    position = (round(vehicle.north, 6), round(vehicle.east, 6), round(vehicle.down, 6))
    assert position == (-7, 12, -15)


def test_targets_ignored_outside_guided_or_when_landed() -> None:
    """Position targets need GUIDED, armed, and for a copter to be airborne."""
    vehicle = SimVehicle("copter", HOME)
    with pytest.raises(Refusal, match="GUIDED"):
        vehicle.set_position_target(1, 1, -5)
    vehicle.set_mode("GUIDED")
    with pytest.raises(Refusal, match="not armed"):
        vehicle.set_position_target(1, 1, -5)
    vehicle.arm()
    with pytest.raises(Refusal, match="landed"):
        vehicle.set_position_target(1, 1, None)


def test_battery_drains_faster_when_flying() -> None:
    """Hovering drains the battery far faster than sitting disarmed."""
    idle = SimVehicle("copter", HOME)
    run(idle, 60)
    flying = flying_copter()
    used_before = flying.battery.used_mah
    run(flying, 60)
    assert flying.battery.used_mah - used_before > 10 * idle.battery.used_mah
    assert 0 < flying.battery.remaining < 1


def test_empty_battery_lands_copter() -> None:
    """At 0 % the copter switches to LAND and comes down."""
    vehicle = flying_copter()
    vehicle.battery.used_mah = vehicle.battery.capacity_mah
    run(vehicle, 15)
    assert vehicle.mode == "LAND"
    assert vehicle.landed


@pytest.mark.parametrize(("vehicle_type", "speed"), [("copter", 15.0), ("copter", 10.0),
                                                     ("rover", 4.0)])
def test_battery_for_lasts_the_asked_flight_and_not_much_longer(vehicle_type: str,
                                                                 speed: float) -> None:
    """A vehicle with `battery_for(speed, T, margin=1)` moving at `speed` runs flat at T
    (a copter a little later: its climb draws less): simulated until empty."""
    seconds = 300.0
    vehicle = SimVehicle(vehicle_type, HOME, max_speed=speed,
                         battery=Battery(capacity_mah=battery_for(vehicle_type, speed, seconds,
                                                                  margin=1.0)))
    vehicle.set_mode("GUIDED")
    vehicle.arm()
    if vehicle_type == "copter":
        vehicle.takeoff(10.0)
        run(vehicle, 10)  # the climb draws the hover current only
    vehicle.set_position_target(1e6, 0.0, -10.0 if vehicle_type == "copter" else None)
    flown = 10.0 if vehicle_type == "copter" else 0.0
    while vehicle.battery.remaining > 0 and flown < 2 * seconds:
        vehicle.step(0.1)
        flown += 0.1
    assert seconds - 1.0 <= flown <= seconds + 10.0


@pytest.mark.parametrize(("args", "message"), [
    (("copter", 10.0, 0.0), "seconds must be a positive"),
    (("copter", float("nan"), 60.0), "speed must be a positive"),
    (("boat", 10.0, 60.0), "vehicle_type must be"),
])
def test_battery_for_refuses_bad_input(args: tuple, message: str) -> None:
    """Non-positive or non-finite figures and unknown vehicle types are refused by name."""
    with pytest.raises(ValueError, match=message):
        battery_for(*args)


def test_mission_flown_in_order() -> None:
    """AUTO flies takeoff + three waypoints in order and reports each reached."""
    vehicle = SimVehicle("copter", HOME)
    points = [offset(HOME, 20, 0), offset(HOME, 20, 20), offset(HOME, 0, 20)]
    items = [vehicle.home_item(), MissionItem(NAV_TAKEOFF, alt=10)]
    items += [MissionItem(NAV_WAYPOINT, p.lat, p.lon, 10) for p in points]
    vehicle.set_mission(items)
    vehicle.set_mode("GUIDED")
    vehicle.arm()
    vehicle.start_mission()
    run(vehicle, 60)
    assert vehicle.reached == [1, 2, 3, 4]
    assert math.hypot(vehicle.north - 0, vehicle.east - 20) <= 0.5


def test_auto_needs_a_mission_and_disarm_needs_ground() -> None:
    """AUTO without a mission is refused; disarming in flight is refused unless forced."""
    vehicle = flying_copter()
    with pytest.raises(Refusal, match="mission"):
        vehicle.set_mode("AUTO")
    with pytest.raises(Refusal, match="flying"):
        vehicle.disarm()
    vehicle.disarm(force=True)
    assert not vehicle.armed


def test_auto_disarm_after_delay_on_ground() -> None:
    """Armed on the ground with nothing to do, the copter disarms after DISARM_DELAY."""
    vehicle = SimVehicle("copter", HOME)
    vehicle.set_mode("GUIDED")
    vehicle.arm()
    run(vehicle, 9)
    assert vehicle.armed
    run(vehicle, 2)
    assert not vehicle.armed
