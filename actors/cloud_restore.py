"""A (re)starting mission cloud reloads its repository: tasks, missions, template, plans.

`restore(cloud)` runs in `on_start`: tasks come back with their groups, windows, missions
and `after` lists; missions with their formulas, automaton states and traces; the approved
task types (the template's R-poset is re-derived, module task_comprehension, trigger
`restart`); the plan revision of each group, mission and request counters. A task held for
an operator verdict gets a fresh request; every group with open tasks gets its plan again
(revision + 1, same content), so an edge that missed a plan while the cloud was down has it.
"""

from __future__ import annotations

import asyncio
from typing import TYPE_CHECKING

import structlog

from ltlswarm.actors.cloud_state import mission_from_record, task_from_record
from ltlswarm.actors.missions_builder import PropositionNamer, type_precedence

if TYPE_CHECKING:
    from ltlswarm.actors.mission_cloud import MissionCloud

log = structlog.get_logger("ltlswarm.cloud")


async def restore(cloud: MissionCloud) -> None:
    """Reload everything the store holds into `cloud` (empty store: a fresh start)."""
    store = cloud.store
    assert store is not None

    def read():
        tasks = [task_from_record(r) for r in store.tasks()]
        missions = [mission_from_record(r, store.meta(f"mission:{r.mission_id}", {}) or {})
                    for r in store.missions()]
        known = store.meta("known_types", {}) or {}
        seq = int(store.meta("mission_seq", 0) or 0)
        revisions = {e.group: int(store.meta(f"plan_revision:{e.group}", 0) or 0)
                     for e in cloud.config.edges}
        return tasks, missions, known, seq, revisions

    tasks, missions, known, seq, revisions = await asyncio.to_thread(read)
    cloud.tasks = {t.task_id: t for t in tasks}
    cloud.missions = {m.mission_id: m for m in missions}
    cloud._namer = PropositionNamer(t.proposition for t in tasks)
    cloud._mission_seq = seq
    cloud.revisions = {g: r for g, r in revisions.items() if r}
    if known:
        cloud.precedence = await cloud.timed("task_comprehension", "restart", type_precedence,
                                             dict(known))
    cloud.known_types = dict(known)
    if not tasks and not missions:
        return
    log.info("cloud.resumed", tasks=len(tasks), missions=len(missions), types=sorted(known))
    held_types: dict[str, list] = {}
    for task in tasks:
        if task.held and task.abbreviation in cloud.known_types:
            task.held = False
        elif task.held:
            held_types.setdefault(task.abbreviation, []).append(task)
    for abbreviation, held in held_types.items():
        first = held[0]
        cloud.ask_operator(
            first.source_group or cloud.default_group(), first.task_id, abbreviation,
            f"New task type {first.task_type} ({first.proposition}) (asked again after a "
            f"cloud restart): add it to the missions?",
        )
    groups = {t.group for t in tasks if t.open and t.group}
    cloud.publish_plans(groups)
