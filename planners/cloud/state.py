"""The mission cloud's working state and its mirror in the SQLite store (no asyncio, no bus).

`CloudTask` is one task instance as the cloud tracks it (type facts, proposition, group,
scheduled window, mission, `after` list, groups that escalated it); `MissionRun` is one
mission with its automata and monitor state. `to_record` / `task_from_record` map tasks to
`protocols.records.TaskRecord` (the extra fields travel in its JSON `data`),
`mission_record` / `mission_from_record` do the same for missions, so a restarted cloud
rebuilds exactly what it had. `plan_tasks(tasks, group)` is the ordered open work of one
group as `PlannedTask`s (finished predecessors are dropped from `after`).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from ltlswarm.planners.ltl import MissionAutomata, MissionState
from ltlswarm.protocols.messages import PlannedTask
from ltlswarm.protocols.records import MissionRecord, TaskRecord

OPEN_STATES = frozenset({"allocated", "scheduled", "executing"})
FINAL_STATES = frozenset({"completed", "failed", "cancelled"})
# edge TaskStatus state -> store task state
STATUS_TO_STORE: Mapping[str, str] = {
    "assigned": "scheduled",
    "generating": "scheduled",
    "scheduled": "scheduled",
    "running": "executing",
    "completed": "completed",
    "failed": "failed",
    "escalated": "allocated",
    "cancelled": "cancelled",
}


@dataclass
class CloudTask:
    """One task instance as the cloud tracks it."""

    task_id: str
    task_type: str
    category: str
    abbreviation: str
    proposition: str
    site: tuple[float, float]
    skills: frozenset[str]
    duration: float
    detected_at: float
    source_group: str = ""  # the group whose robot found it
    feature_id: str | None = None
    state: str = "found"  # a store TASK_STATES value
    held: bool = False  # waiting for the operator's verdict on its new type
    group: str | None = None
    mission: str | None = None
    after: tuple[str, ...] = ()
    after_end: tuple[str, ...] = ()  # of `after`, those that must have ended, not started
    start: float = 0.0
    end: float = 0.0
    tried: tuple[str, ...] = ()  # groups that escalated it
    cause: str = ""
    updated_at: float = 0.0
    events: tuple[tuple[str, float], ...] = ()  # its events of the global trace (kind, time)

    @property
    def open(self) -> bool:
        """Allocated to a group and not finished."""
        return self.state in OPEN_STATES

    @property
    def final(self) -> bool:
        """Completed, failed or cancelled."""
        return self.state in FINAL_STATES

    def to_record(self) -> TaskRecord:
        """The store's record of this task."""
        return TaskRecord(
            task_id=self.task_id,
            type=self.task_type,
            state=self.state,
            group=self.group,
            feature_id=self.feature_id,
            position=self.site,
            proposition=self.proposition,
            created_at=self.detected_at,
            updated_at=self.updated_at,
            cause=self.cause,
            data={
                "category": self.category,
                "abbreviation": self.abbreviation,
                "skills": sorted(self.skills),
                "duration": self.duration,
                "source_group": self.source_group,
                "held": self.held,
                "mission": self.mission,
                "after": list(self.after),
                "after_end": list(self.after_end),
                "start": self.start,
                "end": self.end,
                "tried": list(self.tried),
                "events": [list(e) for e in self.events],
            },
        )


def task_from_record(record: TaskRecord) -> CloudTask:
    """Inverse of `CloudTask.to_record`."""
    data = dict(record.data)
    return CloudTask(
        task_id=record.task_id,
        task_type=record.type,
        category=str(data.get("category", "other")),
        abbreviation=str(data.get("abbreviation", "t")),
        proposition=record.proposition or record.task_id,
        site=record.position or (0.0, 0.0),
        skills=frozenset(data.get("skills", ())),
        duration=float(data.get("duration", 60.0)),
        detected_at=record.created_at,
        source_group=str(data.get("source_group", "")),
        feature_id=record.feature_id,
        state=record.state,
        held=bool(data.get("held", False)),
        group=record.group,
        mission=data.get("mission"),
        after=tuple(data.get("after", ())),
        after_end=tuple(data.get("after_end", ())),
        start=float(data.get("start", 0.0)),
        end=float(data.get("end", 0.0)),
        tried=tuple(data.get("tried", ())),
        events=tuple((str(k), float(t)) for k, t in data.get("events", ())),
        cause=record.cause,
        updated_at=record.updated_at,
    )


@dataclass
class MissionRun:
    """One mission: formula, automata, monitor state and the letters seen."""

    mission_id: str
    formula: str
    automata: MissionAutomata
    state: MissionState
    task_ids: tuple[str, ...] = ()  # the batch's tasks (empty for operator missions)
    trace: list[str] = field(default_factory=list)  # propositions completed, in order
    kind: str = "batch"  # batch (made by the cloud) or operator (a MissionSpec)
    status: str = "pending"
    updated_at: float = 0.0

    @property
    def propositions(self) -> frozenset[str]:
        """Propositions the mission mentions."""
        return self.automata.propositions

    def verdict(self) -> tuple[str, float]:
        """(status, distance) of the current state."""
        if self.automata.is_violated(self.state):
            return "violated", float("inf")
        if self.automata.is_satisfied(self.state):
            return "satisfied", 0.0
        return "pending", self.automata.distance(self.state)

    def to_record(self) -> MissionRecord:
        """The store's record (the formula carries kind and task ids in a meta entry)."""
        status, distance = self.verdict()
        return MissionRecord(
            mission_id=self.mission_id,
            formula=self.formula,
            automaton_state=MissionRecord.encode_state(self.state),
            status=status,
            distance=distance,
            completed_tasks=tuple(self.trace),
            updated_at=self.updated_at,
        )

    def meta(self) -> dict[str, Any]:
        """What MissionRecord has no column for."""
        return {"kind": self.kind, "task_ids": list(self.task_ids)}


def mission_from_record(record: MissionRecord, meta: Mapping[str, Any]) -> MissionRun:
    """Rebuild a mission: automata from the formula, the stored reachable-state sets."""
    automata = MissionAutomata.from_formula(record.formula)
    state = record.state()
    if len(state) != len(automata.automata):  # formula translated differently: replay
        state = automata.run(list(record.completed_tasks))
    return MissionRun(
        mission_id=record.mission_id,
        formula=record.formula,
        automata=automata,
        state=state,
        task_ids=tuple(meta.get("task_ids", ())),
        trace=list(record.completed_tasks),
        kind=str(meta.get("kind", "batch")),
        status=record.status,
        updated_at=record.updated_at,
    )


def plan_tasks(tasks: Iterable[CloudTask], group: str) -> tuple[PlannedTask, ...]:
    """The open tasks of `group` in scheduled order, with their unfinished predecessors and
    how many open tasks wait for each (the edge finishes those first)."""
    every = {t.task_id: t for t in tasks}
    waiting = Counter(a for t in every.values() if t.open for a in set(t.after))
    mine = sorted(
        (t for t in every.values() if t.open and t.group == group),
        key=lambda t: (t.start, t.end, t.task_id),
    )
    return tuple(
        PlannedTask(
            task_id=t.task_id,
            proposition=t.proposition,
            earliest_start=max(0.0, t.start),
            expected_end=max(0.0, t.end, t.start),
            after=tuple(a for a in t.after if a in every and not every[a].final),
            after_end=tuple(a for a in t.after_end if a in every and not every[a].final),
            blocks=waiting[t.task_id],
            tried=tuple(t.tried),
        )
        for t in mine
    )
