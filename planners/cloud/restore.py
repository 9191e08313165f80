"""A (re)starting cloud takes back what its repository holds: tasks, missions, types, plans.

The shell reads the store (`Restored`: the records as they are) and the core rebuilds:
tasks come back with their groups, windows, missions and `after` lists; batch missions
with their formulas, automaton states and traces; the global trace (each task keeps its
events) is fed again to the declared missions' monitor; the approved task types (their
order is re-derived, module task_comprehension, trigger `restart`); the plan revision
of each group and the mission counter. A task held for an operator verdict gets a fresh
request; every group with open tasks gets its plan again (revision + 1, same content), so
an edge that missed a plan while the cloud was down has it.
"""

from __future__ import annotations

from collections.abc import Generator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ltlswarm.planners.cloud import declared
from ltlswarm.planners.cloud.base import CloudBase
from ltlswarm.planners.cloud.missions import PropositionNamer
from ltlswarm.planners.cloud.state import (
    CloudTask,
    MissionRun,
    mission_from_record,
    task_from_record,
)
from ltlswarm.planners.ltl.parametric import ParametricMonitor, declare, type_order
from ltlswarm.protocols.records import MissionRecord, TaskRecord


@dataclass(frozen=True)
class Restored:
    """Event: the repository as the shell read it at start (empty: a fresh run)."""

    tasks: tuple[TaskRecord, ...] = ()
    missions: tuple[tuple[MissionRecord, Mapping[str, Any]], ...] = ()
    known_types: Mapping[str, str] = field(default_factory=dict)
    declared: tuple[Mapping[str, str], ...] = ()  # operators' declared missions
    mission_seq: int = 0
    revisions: Mapping[str, int] = field(default_factory=dict)


def _rebuild(restored: Restored) -> tuple[list[CloudTask], list[MissionRun]]:
    tasks = [task_from_record(r) for r in restored.tasks]
    missions = [mission_from_record(r, meta) for r, meta in restored.missions]
    return tasks, missions


def replay_trace(monitor: ParametricMonitor, tasks: Sequence[CloudTask]) -> ParametricMonitor:
    """A fresh monitor of the same missions, fed the restored tasks' events in time order."""
    fresh = ParametricMonitor(monitor.missions.values())
    events = sorted((time, order, task, kind) for order, task in enumerate(tasks)
                    for kind, time in task.events)
    for time, _, task, kind in events:
        fresh.record(task.task_id, task.abbreviation, kind, time)  # type: ignore[arg-type]
    return fresh


def restore(cloud: CloudBase, restored: Restored) -> Generator[Any, Any, None]:
    """Take back everything `restored` holds (see the module docstring)."""
    tasks: Sequence[CloudTask]
    tasks, missions = yield from cloud.compute("", "restart", _rebuild, restored)
    cloud.tasks = {t.task_id: t for t in tasks}
    cloud.missions = {m.mission_id: m for m in missions}
    cloud.namer = PropositionNamer(t.proposition for t in tasks)
    cloud.mission_seq = restored.mission_seq
    cloud.revisions = {g: r for g, r in restored.revisions.items() if r}
    known = dict(restored.known_types)
    for spec in restored.declared:  # operators' missions, as accepted before
        try:
            mission = declare(str(spec["name"]), str(spec["formula"]),
                              text=str(spec.get("text", "")),
                              source=str(spec.get("source", "operator")))
        except (ValueError, KeyError) as error:
            cloud.log("warning", "cloud.declared_mission_lost", spec=dict(spec), error=str(error))
            continue
        if mission.name not in cloud.monitor.missions:
            cloud.monitor.add(mission)
    cloud.monitor = replay_trace(cloud.monitor, tasks)
    if known:
        cloud.precedence = yield from cloud.compute(
            "task_comprehension", "restart", type_order,
            tuple(cloud.monitor.missions.values()), tuple(known))
    cloud.known_types = known
    for name in sorted(cloud.monitor.missions):
        declared.publish_verdict(cloud, name, "declared" if not tasks else "resumed")
    if not tasks and not missions:
        return
    cloud.log("info", "cloud.resumed", tasks=len(tasks), missions=len(missions),
              types=sorted(known))
    held_types: dict[str, list[CloudTask]] = {}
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
    cloud.publish_plans({t.group for t in tasks if t.open and t.group})
