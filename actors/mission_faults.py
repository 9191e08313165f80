"""Fault injection of a mission run, from the scenario's `[faults]` table.

`fault_schedule(table, run)` -> [(sim time, name, async action)], sorted by time. Kinds:

- `kill_busy_robot_at_s = T` (+ optional `kill_busy_robot_types = ["uav"]`): at T, stop
  the first robot (by id, of those types) that is executing a subtask (moving to it or
  working); its liveliness token vanishes mid-subtask;
- `kill_robot = [{ id = "g2_uav1", at_s = T }]`: stop that robot at T;
- `malformed_observation_at_s = T`: put undecodable bytes and a schema-invalid
  observation on a robot's observation key (the edges must reject both and carry on).

Unknown keys raise `ValueError` naming them, before anything starts.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable, Mapping
from typing import Any

import msgpack

KNOWN = {
    "kill_busy_robot_at_s",
    "kill_busy_robot_types",
    "kill_robot",
    "malformed_observation_at_s",
}
Action = Callable[[], Awaitable[str]]


def fault_schedule(table: Mapping[str, Any], run: Any) -> list[tuple[float, str, Action]]:
    """The faults of `table` as timed actions on `run` (a MissionRun)."""
    unknown = set(table) - KNOWN
    if unknown:
        raise ValueError(f"[faults]: unknown fields {sorted(unknown)}; known: {sorted(KNOWN)}")
    schedule: list[tuple[float, str, Action]] = []
    if "kill_busy_robot_at_s" in table:
        at = _time(table["kill_busy_robot_at_s"], "kill_busy_robot_at_s")
        types = table.get("kill_busy_robot_types", [])
        if not isinstance(types, list) or not all(isinstance(t, str) for t in types):
            raise ValueError("[faults].kill_busy_robot_types: must be a list of robot types")
        schedule.append((at, "kill_busy_robot", lambda: kill_busy_robot(run, tuple(types))))
    for index, spec in enumerate(table.get("kill_robot", [])):
        if not isinstance(spec, Mapping) or "id" not in spec:
            raise ValueError(f"[faults].kill_robot[{index}]: needs id and at_s")
        at = _time(spec.get("at_s"), f"kill_robot[{index}].at_s")
        robot_id = str(spec["id"])
        schedule.append((at, f"kill_robot {robot_id}", _bind_kill(run, robot_id)))
    if "malformed_observation_at_s" in table:
        at = _time(table["malformed_observation_at_s"], "malformed_observation_at_s")
        schedule.append((at, "malformed_observation", lambda: malformed_observation(run)))
    schedule.sort(key=lambda item: item[0])
    return schedule


def _time(value: Any, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or value < 0:
        raise ValueError(f"[faults].{field}: must be a time >= 0 in seconds, got {value!r}")
    return float(value)


def _bind_kill(run: Any, robot_id: str) -> Action:
    async def kill() -> str:
        await run.supervisor.stop(robot_id)
        return f"stopped {robot_id}"

    return kill


async def kill_busy_robot(run: Any, types: tuple[str, ...] = ()) -> str:
    """Stop the first robot (of `types`, if given) that is executing a subtask."""
    for spec in run.setup.config.robots:
        if types and spec.robot_type not in types:
            continue
        robot = run.actor(spec.robot_id)
        current = getattr(robot, "current", None)
        if current is not None and getattr(robot, "mode", "idle") in ("moving", "working"):
            await run.supervisor.stop(spec.robot_id)
            return f"stopped {spec.robot_id} during {current.subtask.subtask_id}"
    return "no robot was busy"


async def malformed_observation(run: Any) -> str:
    """Publish two bad observations as if from the first robot."""
    keys = run.setup.config.keys
    robot_id = run.setup.config.robots[0].robot_id
    key = keys.robot_observation(robot_id)
    run.bus.put(key, b"\xc1 not msgpack at all")
    body = {
        "observation_id": "bad",
        "robot_id": robot_id,
        "feature_type": "gas_fire",
        "kind": "nonsense",
        "position": {"x": "here"},
        "time": -1.0,
    }
    run.bus.put(key, msgpack.packb({"v": 1, "type": "observation", "body": body}))
    return f"two malformed payloads on {key}"
