"""Fault injection of a mission run, from the scenario's `[faults]` table.

`fault_schedule(table, run)` -> [(sim time, name, async action)], sorted by time. Kinds:

- `kill_busy_robot_at_s = T` (+ optional `kill_busy_robot_types = ["<robot type>"]`): at T, stop
  the first robot (by id, of those types) that is executing a subtask (moving to it or
  working); its liveliness token vanishes mid-subtask. If none is busy at T, it looks again
  every `BUSY_POLL_S` simulated seconds for up to `BUSY_WAIT_S`;
- `kill_robot = [{ id = "<robot id>", at_s = T }]`: stop that robot at T;
- `malformed_observation_at_s = T`: put undecodable bytes and a schema-invalid
  observation on a robot's observation key (the edges must reject both and carry on);
- `link_down = [{ group = "g3", from_s = T1, to_s = T2, base_range_m = 60 }]`: the radio
  link between the group's edge and its robots is down over [T1, T2) (every message
  between them dropped, telemetry too), except for a robot within `base_range_m` of its
  base; with `peer = "cloud"` the cloud <-> edge link is down instead, and
  `contact_every_s` / `contact_s` plan backhaul contacts (windows the link works in, also
  in the actors' RendezvousPlan). Messages wait in the outboxes meanwhile.

Unknown keys raise `ValueError` naming them, before anything starts.
"""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable, Mapping, Sequence
from typing import Any

import msgpack

from ltlswarm.actors.runtime.timebase import wall_time
from ltlswarm.protocols.links import Outage
from ltlswarm.protocols.rendezvous import Contact

KNOWN = {
    "kill_busy_robot_at_s",
    "kill_busy_robot_types",
    "kill_robot",
    "malformed_observation_at_s",
    "link_down",
}
LINK_FIELDS = {"group", "peer", "from_s", "to_s", "base_range_m", "contact_every_s", "contact_s"}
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
    for index, spec in enumerate(table.get("link_down", [])):
        outage = link_outage(spec, run.setup.roster, f"link_down[{index}]")
        schedule.append((outage.start, outage.name, _bind_outage(run, outage)))
    schedule.sort(key=lambda item: item[0])
    return schedule


async def sleep_until(clock: Any, at: float, stop: asyncio.Event) -> bool:
    """Wait until simulated time `at` on `clock`; True when `stop` was set first."""
    try:
        await asyncio.wait_for(stop.wait(), max(0.0, clock.wall_at(at) - wall_time()))
        return True
    except TimeoutError:
        return False


async def apply_faults(
    schedule: Sequence[tuple[float, str, Action]],
    clock: Any,
    stop: asyncio.Event,
    record: Callable[[str, float, str], None],
) -> None:
    """Apply each fault of `schedule` at its simulated time until `stop` is set, and
    `record(name, at, detail)` what it did. A fault that raises is recorded as "could not
    apply: ..."; an empty detail (another process applied it) is not recorded; one that
    finds `NOBODY_BUSY` is tried again every `BUSY_POLL_S` for up to `BUSY_WAIT_S` (the
    faults after it wait meanwhile: give a busy-robot kill the latest time of a table)."""
    for at, name, action in schedule:
        if await sleep_until(clock, at, stop):
            return
        while True:
            try:
                detail = await action()
            except Exception as error:  # a fault that cannot be applied is reported
                detail = f"could not apply: {error!r}"
            now = clock.now(wall_time())
            if detail != NOBODY_BUSY or now >= at + BUSY_WAIT_S:
                break
            if await sleep_until(clock, now + BUSY_POLL_S, stop):
                return
        if detail == NOBODY_BUSY:
            detail = f"{NOBODY_BUSY} from {at:g} to {now:.0f} s"
        if detail:
            record(name, at, detail)


def link_outage(spec: Any, config: Any, where: str) -> Outage:
    """One `[[faults.link_down]]` entry as an Outage (ValueError naming what is wrong)."""
    if not isinstance(spec, Mapping):
        raise ValueError(f"[faults].{where}: must be a table")
    unknown = set(spec) - LINK_FIELDS
    if unknown:
        raise ValueError(f"[faults].{where}: unknown fields {sorted(unknown)}")
    group = spec.get("group")
    edges = {e.group: e.edge_id for e in config.edges}
    if group not in edges:
        raise ValueError(f"[faults].{where}.group: {group!r} is not one of {sorted(edges)}")
    start = _time(spec.get("from_s"), f"{where}.from_s")
    end = _time(spec.get("to_s"), f"{where}.to_s")
    if end <= start:
        raise ValueError(f"[faults].{where}: to_s must be after from_s")
    peer = spec.get("peer", "robots")
    if peer == "cloud":
        side_a, side_b = frozenset({config.cloud_id}), frozenset({edges[group]})
        bases: dict[str, tuple[float, float]] = {}
    elif peer == "robots":
        robots = [r for r in config.robots if r.group == group]
        side_a, side_b = frozenset({edges[group]}), frozenset(r.robot_id for r in robots)
        bases = {r.robot_id: (r.position[0], r.position[1]) for r in robots}
    else:
        raise ValueError(f"[faults].{where}.peer: {peer!r} is neither 'robots' nor 'cloud'")
    windows: tuple[tuple[float, float], ...] = ()
    if "contact_every_s" in spec:
        every = _time(spec["contact_every_s"], f"{where}.contact_every_s")
        length = _time(spec.get("contact_s", 5.0), f"{where}.contact_s")
        if every <= 0 or not 0 < length < every:
            raise ValueError(f"[faults].{where}: need 0 < contact_s < contact_every_s")
        count = int((end - start) // every)
        windows = tuple(
            (start + k * every, start + k * every + length) for k in range(1, count + 1)
        )
    return Outage(
        side_a,
        side_b,
        start,
        end,
        bases=bases,
        base_range_m=float(_time(spec.get("base_range_m", 0.0), f"{where}.base_range_m")),
        windows=windows,
        name=f"link_down {group}-{peer}",
    )


def _bind_outage(run: Any, outage: Outage) -> Action:
    async def take_down() -> str:
        if getattr(run, "links", None) is None:  # e.g. a deploy process: no simulated radio
            return f"not simulated in this run (no link model): {outage.name}"
        run.links.add(outage)
        who = frozenset(outage.side_a | outage.side_b)
        for lo, hi in outage.windows:
            run.plan.add(Contact(lo, who, duration=hi - lo, note=outage.name))
        return (
            f"{sorted(outage.side_a)} <-> {len(outage.side_b)} actors down until "
            f"{outage.end:g} s; {len(outage.windows)} planned contacts"
        )

    return take_down


def _time(value: Any, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or value < 0:
        raise ValueError(f"[faults].{field}: must be a time >= 0 in seconds, got {value!r}")
    return float(value)


def _bind_kill(run: Any, robot_id: str) -> Action:
    async def kill() -> str:
        await run.supervisor.stop(robot_id)
        return f"stopped {robot_id}"

    return kill


NOBODY_BUSY = "no robot was busy"
BUSY_POLL_S = 5.0  # simulated s between looks for a busy robot
BUSY_WAIT_S = 120.0  # simulated s after the fault's time before it gives up


async def kill_busy_robot(run: Any, types: tuple[str, ...] = ()) -> str:
    """Stop the first robot (of `types`, if given) that is executing a subtask."""
    for spec in run.setup.roster.robots:
        if types and spec.robot_type not in types:
            continue
        robot = run.actor(spec.robot_id)
        current = getattr(robot, "current", None)
        if current is not None and getattr(robot, "mode", "idle") in ("moving", "working"):
            await run.supervisor.stop(spec.robot_id)
            return f"stopped {spec.robot_id} during {current.subtask.subtask_id}"
    return NOBODY_BUSY


async def malformed_observation(run: Any) -> str:
    """Publish two bad observations as if from the first robot."""
    keys = run.setup.roster.keys
    robot_id = run.setup.roster.robots[0].robot_id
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
