"""The simulated vehicle speaks MAVLink like ArduPilot: checked with a raw pymavlink client."""

from __future__ import annotations

import asyncio
import os
import socket
import time
from typing import Any

os.environ.setdefault("MAVLINK20", "1")
import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from ltlswarm.drivers.geo import offset
from ltlswarm.drivers.sitl.server import SitlServer

pytestmark = pytest.mark.wall_clock  # real-time timeouts (tests/conftest.py)


class Client:
    """A blocking pymavlink ground station, used through asyncio.to_thread."""

    def __init__(self, port: int) -> None:
        self.conn = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=250,
                                               retries=1)
        self.conn.wait_heartbeat(timeout=5)
        self.target = (self.conn.target_system, 1)

    def expect(self, kind: str | list[str], timeout: float = 3.0, condition: Any = None) -> Any:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            msg = self.conn.recv_match(type=kind, blocking=True, timeout=0.2)
            if msg is not None and (condition is None or condition(msg)):
                return msg
        return None

    def command(self, command: int, *params: float) -> int | None:
        values = [*params, *([0.0] * (7 - len(params)))]
        self.conn.mav.command_long_send(*self.target, command, 0, *values)
        ack = self.expect("COMMAND_ACK", condition=lambda m: m.command == command)
        return None if ack is None else ack.result

    def close(self) -> None:
        self.conn.close()


async def client_for(server: SitlServer) -> Client:
    return await asyncio.to_thread(Client, server.port)


async def test_streams_the_ardupilot_telemetry_set(copter: SitlServer) -> None:
    """The six ArduPilot telemetry messages (HEARTBEAT ... LOCAL_POSITION_NED) all arrive."""
    client = await client_for(copter)
    wanted = {"HEARTBEAT", "SYS_STATUS", "ATTITUDE", "GPS_RAW_INT", "GLOBAL_POSITION_INT",
              "LOCAL_POSITION_NED"}

    def collect() -> set[str]:
        seen: set[str] = set()
        deadline = time.monotonic() + 3
        while time.monotonic() < deadline and seen != wanted:
            msg = client.conn.recv_match(blocking=True, timeout=0.2)
            if msg is not None and msg.get_type() in wanted:
                seen.add(msg.get_type())
        return seen

    assert await asyncio.to_thread(collect) == wanted
    heartbeat = await asyncio.to_thread(client.expect, "HEARTBEAT")
    assert heartbeat.type == mavlink.MAV_TYPE_QUADROTOR
    assert heartbeat.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    status = await asyncio.to_thread(client.expect, "SYS_STATUS")
    assert status.battery_remaining == 100 and status.voltage_battery > 14000
    client.close()


async def test_command_acks_accepted_denied_unsupported(copter: SitlServer) -> None:
    """Takeoff before arming is DENIED, after arming in GUIDED ACCEPTED, unknown UNSUPPORTED."""
    client = await client_for(copter)
    run = asyncio.to_thread
    assert await run(client.command, mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10) == \
        mavlink.MAV_RESULT_DENIED
    text = await run(client.expect, "STATUSTEXT")
    assert "GUIDED" in text.text
    assert await run(client.command, mavlink.MAV_CMD_DO_SET_MODE, 1, 4) == \
        mavlink.MAV_RESULT_ACCEPTED
    assert await run(client.command, mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10) == \
        mavlink.MAV_RESULT_DENIED
    assert await run(client.command, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == \
        mavlink.MAV_RESULT_ACCEPTED
    assert await run(client.command, mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10) == \
        mavlink.MAV_RESULT_ACCEPTED
    assert await run(client.command, mavlink.MAV_CMD_DO_FLIGHTTERMINATION, 1) == \
        mavlink.MAV_RESULT_UNSUPPORTED
    climbing = await run(client.expect, "GLOBAL_POSITION_INT", 5.0,
                         lambda m: m.relative_alt > 3000)
    assert climbing is not None
    heartbeat = await run(client.expect, "HEARTBEAT")
    assert heartbeat.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    assert heartbeat.custom_mode == 4
    client.close()


async def test_set_mode_message_uses_ardupilot_rover_numbers(rover: SitlServer) -> None:
    """SET_MODE with rover custom mode 15 enters GUIDED; an unknown number is denied."""
    client = await client_for(rover)
    run = asyncio.to_thread
    client.conn.mav.set_mode_send(client.target[0], 1, 15)
    ack = await run(client.expect, "COMMAND_ACK", 3.0, lambda m: m.command == 11)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    heartbeat = await run(client.expect, "HEARTBEAT", 3.0, lambda m: m.custom_mode == 15)
    assert heartbeat.type == mavlink.MAV_TYPE_GROUND_ROVER
    assert await run(client.command, mavlink.MAV_CMD_DO_SET_MODE, 1, 99) == \
        mavlink.MAV_RESULT_DENIED
    client.close()


async def test_params_list_read_set(copter: SitlServer) -> None:
    """PARAM_REQUEST_LIST sends the table; PARAM_SET changes a value; out-of-range is kept out."""
    client = await client_for(copter)
    run = asyncio.to_thread
    client.conn.mav.param_request_list_send(*client.target)

    def all_params() -> dict[str, float]:
        found: dict[str, float] = {}
        while True:
            msg = client.expect("PARAM_VALUE", 2.0)
            if msg is None:
                return found
            found[msg.param_id] = msg.param_value
            if len(found) == msg.param_count:
                return found

    params = await run(all_params)
    assert params["WPNAV_SPEED"] == 200.0 and params["SYSID_THISMAV"] == copter.sysid
    client.conn.mav.param_set_send(*client.target, b"WPNAV_SPEED", 150.0,
                                   mavlink.MAV_PARAM_TYPE_REAL32)
    reply = await run(client.expect, "PARAM_VALUE", 2.0, lambda m: m.param_id == "WPNAV_SPEED")
    assert reply.param_value == 150.0 and copter.vehicle.speed_setting == 1.5
    client.conn.mav.param_set_send(*client.target, b"WPNAV_SPEED", 5000.0,
                                   mavlink.MAV_PARAM_TYPE_REAL32)
    reply = await run(client.expect, "PARAM_VALUE", 2.0, lambda m: m.param_id == "WPNAV_SPEED")
    assert reply.param_value == 150.0  # above the 2 m/s limit: refused, value unchanged
    client.conn.mav.param_request_read_send(*client.target, b"DISARM_DELAY", -1)
    reply = await run(client.expect, "PARAM_VALUE", 2.0, lambda m: m.param_id == "DISARM_DELAY")
    assert reply.param_value == 10.0
    client.close()


async def test_autopilot_version_both_ways_and_message_interval(copter: SitlServer) -> None:
    """AUTOPILOT_VERSION answers both request styles; SET_MESSAGE_INTERVAL silences a stream."""
    client = await client_for(copter)
    run = asyncio.to_thread
    assert await run(client.command, mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1) == 0
    version = await run(client.expect, "AUTOPILOT_VERSION")
    assert version.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    assert await run(client.command, mavlink.MAV_CMD_REQUEST_MESSAGE,
                     mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == 0
    assert await run(client.expect, "AUTOPILOT_VERSION") is not None
    assert await run(client.command, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                     mavlink.MAVLINK_MSG_ID_ATTITUDE, -1) == 0
    await asyncio.sleep(0.5)
    await run(client.conn.recv_match, None, False)  # drain
    client.conn.port.setblocking(False)
    assert await run(client.expect, "ATTITUDE", 1.0) is None
    assert await run(client.expect, "GLOBAL_POSITION_INT", 1.0) is not None
    client.close()


async def test_mission_upload_then_download(copter: SitlServer) -> None:
    """Raw mission protocol: COUNT → REQUEST_INT/ITEM_INT ×N → ACK, then the list reads back."""
    client = await client_for(copter)
    run = asyncio.to_thread
    home = copter.vehicle.home
    points = [home] + [offset(home, 10 * i, 5 * i) for i in (1, 2, 3)]
    client.conn.mav.mission_count_send(*client.target, len(points), 0)

    def answer_requests() -> Any:
        while True:
            msg = client.expect(["MISSION_REQUEST_INT", "MISSION_ACK"], 3.0)
            if msg is None or msg.get_type() == "MISSION_ACK":
                return msg
            point = points[msg.seq]
            client.conn.mav.mission_item_int_send(
                *client.target, msg.seq, 6, 16, 0, 1, 0, 0.5, 0, 0,
                round(point.lat * 1e7), round(point.lon * 1e7), 12.0, 0)

    ack = await run(answer_requests)
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED
    client.conn.mav.mission_request_list_send(*client.target, 0)
    count = await run(client.expect, "MISSION_COUNT")
    assert count.count == 4
    client.conn.mav.mission_request_int_send(*client.target, 3, 0)
    item = await run(client.expect, "MISSION_ITEM_INT")
    assert item.seq == 3 and abs(item.x - round(points[3].lat * 1e7)) <= 1 and item.z == 12.0
    client.conn.mav.mission_request_int_send(*client.target, 9, 0)
    bad = await run(client.expect, "MISSION_ACK")
    assert bad.type == mavlink.MAV_MISSION_INVALID_SEQUENCE
    client.close()


async def test_mission_item_with_bad_coordinates_rejected(copter: SitlServer) -> None:
    """A waypoint at latitude 200° ends the upload with MAV_MISSION_INVALID."""
    client = await client_for(copter)
    run = asyncio.to_thread
    client.conn.mav.mission_count_send(*client.target, 2, 0)
    request = await run(client.expect, "MISSION_REQUEST_INT")
    assert request.seq == 0
    client.conn.mav.mission_item_int_send(*client.target, 0, 6, 16, 0, 1, 0, 0, 0, 0,
                                          2_000_000_000, 10, 5.0, 0)
    ack = await run(client.expect, "MISSION_ACK")
    assert ack.type == mavlink.MAV_MISSION_INVALID
    assert len(copter.vehicle.mission) == 1
    client.close()


async def test_two_ground_stations_at_once(copter: SitlServer) -> None:
    """Two connections both get telemetry; a command from one is seen by the other."""
    copter.vehicle.disarm_delay_s = 0  # stay armed on the ground (speedup 10)
    first, second = await client_for(copter), await client_for(copter)
    run = asyncio.to_thread
    assert await run(first.command, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    armed = await run(second.expect, "HEARTBEAT", 3.0,
                      lambda m: m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
    assert armed is not None
    first.close()
    assert await run(second.expect, "GLOBAL_POSITION_INT") is not None
    second.close()


async def test_random_bytes_do_not_crash_the_vehicle(copter: SitlServer) -> None:
    """Garbage, truncated frames and fake MAVLink magic bytes leave the simulator serving."""
    rng = __import__("random").Random(7)

    def blast() -> None:
        for _ in range(20):
            with socket.create_connection(("127.0.0.1", copter.port)) as sock:
                chunks = [bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 2000))),
                          b"\xfd" + bytes(rng.getrandbits(8) for _ in range(300)),
                          b"\xfe\x09" + bytes(20)]
                for chunk in chunks:
                    sock.sendall(chunk)

    await asyncio.to_thread(blast)
    client = await client_for(copter)
    assert await asyncio.to_thread(client.command, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    client.close()


async def test_random_datagrams_do_not_crash_the_udp_link(rover: SitlServer) -> None:
    """Random datagrams at the vehicle's UDP port: it keeps answering real MAVLink there."""
    port = await rover.add_udp("127.0.0.1:0", listen=True)
    rng = __import__("random").Random(9)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        for _ in range(200):
            sock.sendto(bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 600))),
                        ("127.0.0.1", port))
    await asyncio.sleep(0.2)

    def heartbeat_over_udp() -> Any:
        conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=249)
        conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        found = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=3)
        conn.close()
        return found

    heartbeat = await asyncio.to_thread(heartbeat_over_udp)
    assert heartbeat is not None and heartbeat.type == mavlink.MAV_TYPE_GROUND_ROVER


async def test_vehicle_without_gps_streams_local_position_only() -> None:
    """gps=False: LOCAL_POSITION_NED but never GLOBAL_POSITION_INT (not even when requested),
    GPS_RAW_INT says NO_GPS, and a global position target is refused with a STATUSTEXT."""
    server = SitlServer("copter", port=0, speedup=10.0, gps=False)
    await server.start()
    client = await client_for(server)
    run = asyncio.to_thread
    try:
        client.conn.mav.request_data_stream_send(*client.target, mavlink.MAV_DATA_STREAM_ALL,
                                                 4, 1)
        assert await run(client.command, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                         mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 100_000) != 0
        assert await run(client.command, mavlink.MAV_CMD_REQUEST_MESSAGE,
                         mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT) != 0

        def collect() -> dict[str, Any]:
            seen: dict[str, Any] = {}
            deadline = time.monotonic() + 2.0
            while time.monotonic() < deadline:
                msg = client.conn.recv_match(blocking=True, timeout=0.2)
                if msg is not None:
                    seen.setdefault(msg.get_type(), msg)
            return seen

        seen = await run(collect)
        assert "LOCAL_POSITION_NED" in seen and "GLOBAL_POSITION_INT" not in seen
        assert seen["GPS_RAW_INT"].fix_type == mavlink.GPS_FIX_TYPE_NO_GPS
        assert not seen["SYS_STATUS"].onboard_control_sensors_present \
            & mavlink.MAV_SYS_STATUS_SENSOR_GPS
        for command, params in ((mavlink.MAV_CMD_DO_SET_MODE, (1, 4)),
                                (mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (1,)),
                                (mavlink.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, 0, 0, 0, 5))):
            assert await run(client.command, command, *params) == mavlink.MAV_RESULT_ACCEPTED
        target = offset(server.vehicle.home, 10.0, 0.0)
        client.conn.mav.set_position_target_global_int_send(
            0, *client.target, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0b0000_1111_1111_1000,
            round(target.lat * 1e7), round(target.lon * 1e7), 5.0, 0, 0, 0, 0, 0, 0, 0, 0)
        text = await run(client.expect, "STATUSTEXT", 3.0, lambda m: "GPS" in m.text)
        assert text is not None and "no GPS" in text.text
        assert server.vehicle.target is not None and server.vehicle.target[0] == 0.0
    finally:
        client.close()
        await server.close()
