"""Encode the simulated vehicle's state as the MAVLink telemetry ArduPilot streams.

Each sender takes a pymavlink `MAVLink` object (bound to one connection) and the
vehicle, and sends one message. `STREAMS` maps REQUEST_DATA_STREAM ids to message names;
`DEFAULT_INTERVALS` are the rates (wall seconds) a new connection gets. A vehicle
without GPS (`has_gps=False`) never sends `GLOBAL_ONLY` messages and reports GPS_RAW_INT
with fix type NO_GPS, as ArduPilot does without a GPS.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from ltlswarm.drivers.sitl.modes import MAV_TYPE, MODES
from ltlswarm.drivers.sitl.vehicle import SimVehicle

Sender = Callable[[Any, SimVehicle], None]

DEFAULT_INTERVALS: dict[str, float] = {
    "HEARTBEAT": 1.0,
    "SYS_STATUS": 0.5,
    "GPS_RAW_INT": 0.5,
    "GLOBAL_POSITION_INT": 0.25,
    "LOCAL_POSITION_NED": 0.25,
    "ATTITUDE": 0.25,
    "VFR_HUD": 0.5,
    "MISSION_CURRENT": 1.0,
}

STREAMS: dict[int, tuple[str, ...]] = {
    mavlink.MAV_DATA_STREAM_EXTENDED_STATUS: ("SYS_STATUS", "GPS_RAW_INT", "MISSION_CURRENT"),
    mavlink.MAV_DATA_STREAM_POSITION: ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"),
    mavlink.MAV_DATA_STREAM_EXTRA1: ("ATTITUDE",),
    mavlink.MAV_DATA_STREAM_EXTRA2: ("VFR_HUD",),
}
STREAMS[mavlink.MAV_DATA_STREAM_ALL] = tuple(
    name for names in STREAMS.values() for name in names)

GLOBAL_ONLY = frozenset({"GLOBAL_POSITION_INT", "HOME_POSITION"})

SENSORS = (mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
           | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG | mavlink.MAV_SYS_STATUS_SENSOR_GPS
           | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
           | mavlink.MAV_SYS_STATUS_SENSOR_BATTERY)


def boot_ms(vehicle: SimVehicle) -> int:
    return int(vehicle.time_s * 1000) & 0xFFFFFFFF


def send_heartbeat(mav: Any, vehicle: SimVehicle) -> None:
    base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
    if vehicle.mode in ("GUIDED", "AUTO", "RTL"):
        base |= mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
    if vehicle.armed:
        base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    if vehicle.battery.remaining <= 0.0:
        status = mavlink.MAV_STATE_CRITICAL
    else:
        status = mavlink.MAV_STATE_ACTIVE if vehicle.armed else mavlink.MAV_STATE_STANDBY
    mav.heartbeat_send(MAV_TYPE[vehicle.vehicle_type], mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                       base, MODES[vehicle.vehicle_type][vehicle.mode], status)


def send_sys_status(mav: Any, vehicle: SimVehicle) -> None:
    present = SENSORS if vehicle.has_gps else SENSORS & ~mavlink.MAV_SYS_STATUS_SENSOR_GPS
    healthy = present
    if vehicle.battery.remaining < 0.1:
        healthy &= ~mavlink.MAV_SYS_STATUS_SENSOR_BATTERY
    current_ca = int(100 * (15.0 if vehicle.armed and vehicle.is_copter else 1.0))
    mav.sys_status_send(present, present, healthy, 200, int(vehicle.battery.voltage * 1000),
                        current_ca, round(vehicle.battery.remaining * 100), 0, 0, 0, 0, 0, 0)


def send_attitude(mav: Any, vehicle: SimVehicle) -> None:
    yaw = math.radians(vehicle.heading_deg)
    yaw = yaw - 2 * math.pi if yaw > math.pi else yaw
    mav.attitude_send(boot_ms(vehicle), 0.0, 0.0, yaw, 0.0, 0.0, 0.0)


def send_gps_raw_int(mav: Any, vehicle: SimVehicle) -> None:
    if not vehicle.has_gps:
        mav.gps_raw_int_send(int(vehicle.time_s * 1e6), mavlink.GPS_FIX_TYPE_NO_GPS, 0, 0, 0,
                             0xFFFF, 0xFFFF, 0, 0xFFFF, 0)
        return
    point = vehicle.position
    mav.gps_raw_int_send(int(vehicle.time_s * 1e6), mavlink.GPS_FIX_TYPE_3D_FIX,
                         round(point.lat * 1e7), round(point.lon * 1e7), round(point.alt * 1000),
                         121, 200, round(vehicle.ground_speed * 100),
                         round(vehicle.heading_deg * 100) % 36000, 10)


def send_global_position_int(mav: Any, vehicle: SimVehicle) -> None:
    point = vehicle.position
    vn, ve, vd = vehicle.velocity
    mav.global_position_int_send(boot_ms(vehicle), round(point.lat * 1e7), round(point.lon * 1e7),
                                 round(point.alt * 1000), round(vehicle.altitude * 1000),
                                 round(vn * 100), round(ve * 100), round(vd * 100),
                                 round(vehicle.heading_deg * 100) % 36000)


def send_local_position_ned(mav: Any, vehicle: SimVehicle) -> None:
    vn, ve, vd = vehicle.velocity
    mav.local_position_ned_send(boot_ms(vehicle), vehicle.north, vehicle.east, vehicle.down,
                                vn, ve, vd)


def send_vfr_hud(mav: Any, vehicle: SimVehicle) -> None:
    speed = vehicle.ground_speed
    mav.vfr_hud_send(speed, speed, round(vehicle.heading_deg) % 360,
                     50 if vehicle.armed else 0, vehicle.position.alt, -vehicle.velocity[2])


def send_mission_current(mav: Any, vehicle: SimVehicle) -> None:
    mav.mission_current_send(min(vehicle.mission_current, 0xFFFF))


def send_home_position(mav: Any, vehicle: SimVehicle) -> None:
    home = vehicle.home
    mav.home_position_send(round(home.lat * 1e7), round(home.lon * 1e7), round(home.alt * 1000),
                           0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0)


def send_autopilot_version(mav: Any, vehicle: SimVehicle, uid: int) -> None:
    capabilities = (mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
                    | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                    | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
                    | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2)
    version = (4 << 24) | (5 << 16) | (0 << 8) | 255  # 4.5.0 official
    mav.autopilot_version_send(capabilities, version, 0, 0, 0, b"\0" * 8, b"\0" * 8,
                               b"\0" * 8, 0x1209, 0x5740, uid)


SENDERS: dict[str, Sender] = {
    "HEARTBEAT": send_heartbeat,
    "SYS_STATUS": send_sys_status,
    "ATTITUDE": send_attitude,
    "GPS_RAW_INT": send_gps_raw_int,
    "GLOBAL_POSITION_INT": send_global_position_int,
    "LOCAL_POSITION_NED": send_local_position_ned,
    "VFR_HUD": send_vfr_hud,
    "MISSION_CURRENT": send_mission_current,
    "HOME_POSITION": send_home_position,
}

MESSAGE_IDS: dict[int, str] = {
    getattr(mavlink, f"MAVLINK_MSG_ID_{name}"): name for name in SENDERS
}
MESSAGE_IDS[mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION] = "AUTOPILOT_VERSION"
