"""The cloud actor: the shell of the mission cloud's core (`planners.cloud.core.CloudCore`).

It listens to the cloud's keys (tasks, task statuses, resources, missions, operator
responses, group statuses, edge heartbeats, every liveliness token), hands each input to
the core in order and carries out the effects; `Persist` effects are written to the SQLite
repository (`actors.cloud.store`) in one transaction each, in a worker thread (timed as
module data_management when they say so). At start it reads the repository and gives it to
the core (`Restored`), so a new cloud on the same file resumes the run. It publishes a
`Heartbeat` at the roster's status rate; `StatusQuery` on `rpc/<cloud>` answers with the
core's view (membership, tasks by state, missions, handler failures).
"""

from __future__ import annotations

import asyncio
import time
import uuid
from pathlib import Path
from typing import Any

from ltlswarm.actors.cloud.store import Store, StoreError
from ltlswarm.actors.runtime.core_actor import CoreActor
from ltlswarm.planners.cloud.base import CloudSettings, Persist
from ltlswarm.planners.cloud.core import CloudCore, Tick
from ltlswarm.planners.cloud.restore import Restored
from ltlswarm.planners.effects import Effect
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.messages import MissionSpec, OperatorResponse, TaskInstance
from ltlswarm.protocols.mission import ResourceReport, TaskStatus
from ltlswarm.protocols.rendezvous import RendezvousPlan
from ltlswarm.protocols.roster import Roster
from ltlswarm.protocols.telemetry import GroupStatus, Heartbeat


class CloudActor(CoreActor):
    """The mission cloud (see the module docstring)."""

    role = "cloud"

    def __init__(self, roster: Roster, settings: CloudSettings, *, store_path: str | Path,
                 clock: SimClock, contacts: RendezvousPlan | None = None,
                 tick_wall_s: float = 0.1) -> None:
        super().__init__(roster.cloud_id, keys=roster.keys, clock=clock)
        self.roster = roster
        self.store_path = Path(store_path)
        self.tick_wall_s = tick_wall_s
        self.store: Store | None = None
        self.core: CloudCore = CloudCore(roster, settings, incarnation=uuid.uuid4().hex[:10],
                                         contacts=contacts)

    async def on_start(self) -> None:
        keys = self.keys
        self.listen(keys.group_status(), GroupStatus)
        self.listen(keys.heartbeat("edge", "*"), Heartbeat)
        self.watch_members(keys.alive())
        # subscribe first: what arrives while the store opens waits in the inbox
        self.listen(keys.tasks(), TaskInstance)
        self.listen(keys.task_status(), TaskStatus)
        self.listen(keys.resources(), ResourceReport)
        self.listen(keys.missions(), MissionSpec)
        self.listen(keys.operator_responses(), OperatorResponse)
        self.store = await asyncio.to_thread(Store, self.store_path)
        await self.deliver(await asyncio.to_thread(read_repository, self.store, self.roster))
        self.periodically(self.tick_wall_s, Tick)
        self.start_heartbeat(1.0 / self.roster.status_hz)

    async def on_stop(self) -> None:
        if self.store is not None:
            await asyncio.to_thread(self.store.close)
            self.store = None

    async def apply_effect(self, effect: Effect) -> None:
        if not isinstance(effect, Persist):
            await super().apply_effect(effect)
            return
        store = self.store
        if store is None:
            return
        started = time.perf_counter()
        try:
            await asyncio.to_thread(write_repository, store, effect)
        except StoreError as error:  # one bad record must not take the cloud down
            self.core.failures += 1
            self.log.error("cloud.store_write_failed", error=repr(error))
            return
        if effect.trigger:
            self.core.timing("data_management", effect.trigger, time.perf_counter() - started)
            await self.apply(self.core.take_effects())


def read_repository(store: Store, roster: Roster) -> Restored:
    """What a starting cloud takes back from its store (empty for a new file)."""
    missions = tuple((r, dict(store.meta(f"mission:{r.mission_id}", {}) or {}))
                     for r in store.missions())
    return Restored(
        tasks=tuple(store.tasks()),
        missions=missions,
        known_types=dict(store.meta("known_types", {}) or {}),
        declared=tuple(dict(m) for m in store.meta("declared_missions", []) or []
                       if isinstance(m, dict)),
        mission_seq=int(store.meta("mission_seq", 0) or 0),
        revisions={e.group: int(store.meta(f"plan_revision:{e.group}", 0) or 0)
                   for e in roster.edges},
    )


def write_repository(store: Store, persist: Persist) -> None:
    """One `Persist` effect as one transaction."""
    with store.transaction():
        for record in persist.tasks:
            store.upsert_task(record)
        for mission, meta in persist.missions:
            store.save_mission(mission)
            store.put_meta(f"mission:{mission.mission_id}", meta)
        for name, value in persist.meta:
            store.put_meta(name, value)
        for at, kind, source, data in persist.events:
            store.append_event(at, kind, source, data)
        for resource in persist.resources:
            store.upsert_resource(resource)


def settings_for(roster: Roster, domain: Any, **options: Any) -> CloudSettings:
    """Cloud settings with the wall-clock bounds turned into simulated seconds at the
    roster's speed-up: an edge is stale after 3 status periods (at least 3 s) of wall time
    and silent after 1.5; a lost edge gets at least 10 s of wall time to come back (a
    stalled process is no dead edge)."""
    period = 1.0 / max(roster.status_hz, 1e-3)
    speedup = roster.speedup
    options.setdefault("heartbeat_stale_s", max(3.0, 3.0 * period) * speedup)
    options.setdefault("silent_after_s", 1.5 * period * speedup)
    options["edge_grace_s"] = max(options.get("edge_grace_s", 10.0), 10.0 * speedup)
    return CloudSettings(domain=domain, **options)
