"""The run report: a recorder the actors feed, report.json, PNG charts and one HTML page.

`RunRecorder` collects what happened (explicit mission times, no clock): tasks found /
completed / failed with cause, subtasks per robot, events by kind, module invocations with
durations (like the paper's table S4), operator interactions, LTL violations, messages
sent and rejected, robot positions and automaton progress. `recorder.data()` freezes it
into `ReportData`; `write_report(data, out_dir)` writes `report.json`, four PNGs
(`ltlswarm.actors.recorder.plots`) and `report.html` with the pictures embedded (one file to share).
"""

from __future__ import annotations

import json
import math
from collections import Counter
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from ltlswarm.actors.recorder.html import render_html
from ltlswarm.actors.recorder.verdicts import judge_missions

REPORT_SCHEMA = "ltlswarm.report/1"
PICTURES = ("tasks_gantt.png", "subtasks_gantt.png", "trajectories.png", "automata.png")


@dataclass
class TaskSpan:
    """One task's life: found, started, ended."""

    task_id: str
    type: str
    group: str | None
    found_at: float
    started_at: float | None = None
    ended_at: float | None = None
    status: str = "found"
    """found | executing | completed | failed."""
    cause: str = ""
    feature_id: str | None = None


@dataclass
class SubtaskSpan:
    """One subtask executed by one robot."""

    subtask_id: str
    task_id: str
    robot_id: str
    skill: str
    start: float
    end: float | None = None
    ok: bool | None = None
    cause: str = ""
    cancelled: bool = False  # taken back or superseded by its edge (not a failure)


@dataclass(frozen=True)
class ReportData:
    """Everything a report shows (frozen copy of a recorder)."""

    meta: Mapping[str, Any]
    robots: Mapping[str, Mapping[str, str]]
    tasks: tuple[TaskSpan, ...]
    subtasks: tuple[SubtaskSpan, ...]
    events: tuple[Mapping[str, Any], ...]
    module_durations: Mapping[str, tuple[float, ...]]
    operator: tuple[Mapping[str, Any], ...]
    violations: tuple[Mapping[str, Any], ...]
    messages_sent: Mapping[str, int]
    messages_rejected: Mapping[str, int]
    trajectories: Mapping[str, tuple[tuple[float, float, float], ...]]
    automata: Mapping[str, tuple[tuple[float, float, str], ...]]
    world: Mapping[str, Any] = field(default_factory=dict)
    declared: Mapping[str, str] = field(default_factory=dict)  # mission name -> formula
    withdrawn: Mapping[str, int] = field(default_factory=dict)  # name -> trace seq then
    trace: tuple[Mapping[str, Any], ...] = ()  # the cloud's global trace, in arrival order


class RunRecorder:
    """Collects a run's facts; every method takes the mission time explicitly."""

    def __init__(self, min_step_m: float = 2.0, min_interval_s: float = 5.0) -> None:
        self.meta: dict[str, Any] = {}
        self._robots: dict[str, dict[str, str]] = {}
        self._tasks: dict[str, TaskSpan] = {}
        self._subtasks: dict[str, SubtaskSpan] = {}
        self._events: list[dict[str, Any]] = []
        self._modules: dict[str, list[float]] = {}
        self._operator: list[dict[str, Any]] = []
        self._violations: list[dict[str, Any]] = []
        self._sent: Counter[str] = Counter()
        self._rejected: Counter[str] = Counter()
        self._paths: dict[str, list[tuple[float, float, float]]] = {}
        self._automata: dict[str, list[tuple[float, float, str]]] = {}
        self._world: dict[str, Any] = {}
        self._declared: dict[str, str] = {}
        self._withdrawn: dict[str, int] = {}
        self._trace: dict[int, dict[str, Any]] = {}
        self._min_step, self._min_interval = min_step_m, min_interval_s

    def set_meta(self, **fields: Any) -> None:
        """Scenario name, difficulty, seed, duration, speed-up, wall seconds, ..."""
        self.meta.update(fields)

    def robot(self, robot_id: str, robot_type: str, group: str) -> None:
        """Declare a robot (type and group colour the charts)."""
        self._robots[robot_id] = {"type": robot_type, "group": group}

    # ---------------------------------------------------------------- tasks
    def task_found(
        self,
        task_id: str,
        task_type: str,
        group: str | None,
        t: float,
        feature_id: str | None = None,
    ) -> None:
        """A task was discovered (first report wins; later calls only fill the group)."""
        span = self._tasks.get(task_id)
        if span is None:
            self._tasks[task_id] = TaskSpan(task_id, task_type, group, t, feature_id=feature_id)
        elif group and not span.group:
            span.group = group

    def task_assigned(self, task_id: str, group: str, t: float) -> None:
        """The cloud allocated the task to a group (re-allocation overwrites)."""
        self._task(task_id, t).group = group

    def task_started(self, task_id: str, t: float) -> None:
        """The first subtask of the task started."""
        span = self._task(task_id, t)
        if span.started_at is None:
            span.started_at = t
        if span.status == "found":
            span.status = "executing"

    def task_completed(self, task_id: str, t: float) -> None:
        """The task is done (its feature's required effects hold)."""
        span = self._task(task_id, t)
        span.status, span.ended_at, span.cause = "completed", t, ""
        if span.started_at is None:
            span.started_at = t

    def task_failed(self, task_id: str, t: float, cause: str) -> None:
        """The task was given up, with the reason."""
        span = self._task(task_id, t)
        if span.status != "completed":
            span.status, span.ended_at, span.cause = "failed", t, cause

    def _task(self, task_id: str, t: float) -> TaskSpan:
        if task_id not in self._tasks:
            self._tasks[task_id] = TaskSpan(task_id, "unknown", None, t)
        return self._tasks[task_id]

    # ---------------------------------------------------------------- subtasks
    def subtask_started(
        self, subtask_id: str, task_id: str, robot_id: str, skill: str, t: float
    ) -> None:
        """A robot began a subtask (also marks its task started)."""
        self._subtasks[f"{subtask_id}@{robot_id}"] = SubtaskSpan(
            subtask_id, task_id, robot_id, skill, t
        )
        self.task_started(task_id, t)

    def subtask_finished(
        self,
        subtask_id: str,
        robot_id: str,
        t: float,
        ok: bool = True,
        cause: str = "",
        cancelled: bool = False,
    ) -> None:
        """The robot finished, failed or (`cancelled`) stopped the subtask on an order."""
        span = self._subtasks.get(f"{subtask_id}@{robot_id}")
        if span is None:
            span = SubtaskSpan(subtask_id, "unknown", robot_id, "unknown", t)
            self._subtasks[f"{subtask_id}@{robot_id}"] = span
        span.end, span.ok, span.cause, span.cancelled = t, ok, cause, cancelled

    # ---------------------------------------------------------------- everything else
    def event(self, kind: str, t: float, source: str = "", **data: Any) -> None:
        """An adaptation trigger or any other notable event."""
        self._events.append({"time": t, "kind": kind, "source": source, **data})

    def module_invocation(self, module: str, duration_s: float) -> None:
        """One call of a planning module and its wall-clock duration."""
        self._modules.setdefault(module, []).append(float(duration_s))

    def operator_interaction(
        self, kind: str, t: float, by: str, choice: str, latency_s: float, group: str = ""
    ) -> None:
        """A resolved operator request (by "operator" or "default")."""
        self._operator.append(
            {
                "kind": kind,
                "time": t,
                "by": by,
                "choice": choice,
                "latency_s": latency_s,
                "group": group,
            }
        )

    def violation(self, mission_id: str, t: float, task_id: str = "", detail: str = "") -> None:
        """An LTL violation raised by the monitor."""
        self._violations.append(
            {"mission": mission_id, "time": t, "task": task_id, "detail": detail}
        )

    def declared_mission(self, name: str, formula: str, withdrawn: bool = False) -> None:
        """A declared mission over task types (its latest formula wins); `withdrawn`: it is
        judged on the trace up to now only."""
        if withdrawn:
            self._withdrawn[name] = 1 + max(self._trace, default=-1)
        else:
            self._withdrawn.pop(name, None)
        self._declared[name] = formula or self._declared.get(name, "")

    def trace_event(self, task_id: str, task_type: str, kind: str, t: float, seq: int) -> None:
        """One event of the cloud's global trace: repeats of a `seq` are dropped, unless
        timed earlier (the cloud moved the event: a later report said it happened before)."""
        known = self._trace.get(seq)
        if known is None or float(t) < known["time"]:
            self._trace[seq] = {"task": task_id, "type": task_type, "kind": kind,
                                "time": float(t), "seq": seq}

    def message_sent(self, kind: str, n: int = 1) -> None:
        """Messages published, by message kind."""
        self._sent[kind] += n

    def message_rejected(self, reason: str, n: int = 1) -> None:
        """Messages rejected on decode or validation, by reason."""
        self._rejected[reason] += n

    def position(self, robot_id: str, t: float, x: float, y: float) -> None:
        """A robot position (thinned: kept when it moved or some time passed)."""
        path = self._paths.setdefault(robot_id, [])
        if path:
            last_t, last_x, last_y = path[-1]
            if (
                math.hypot(x - last_x, y - last_y) < self._min_step
                and t - last_t < self._min_interval
            ):
                return
        path.append((float(t), float(x), float(y)))

    def automaton(self, mission_id: str, t: float, distance: float, status: str) -> None:
        """A mission's distance to acceptance after a monitor step."""
        self._automata.setdefault(mission_id, []).append((float(t), float(distance), status))

    def world_snapshot(self, snapshot: Mapping[str, Any]) -> None:
        """The world's ground truth at the end (plant map, features)."""
        self._world = dict(snapshot)

    def data(self) -> ReportData:
        """A frozen copy of everything recorded."""

        def copy(span: Any) -> Any:
            return type(span)(**asdict(span))

        return ReportData(
            dict(self.meta),
            {k: dict(v) for k, v in self._robots.items()},
            tuple(copy(s) for s in self._tasks.values()),
            tuple(copy(s) for s in self._subtasks.values()),
            tuple(dict(e) for e in self._events),
            {k: tuple(v) for k, v in self._modules.items()},
            tuple(dict(o) for o in self._operator),
            tuple(dict(v) for v in self._violations),
            dict(self._sent),
            dict(self._rejected),
            {k: tuple(v) for k, v in self._paths.items()},
            {k: tuple(v) for k, v in self._automata.items()},
            dict(self._world),
            dict(self._declared),
            dict(self._withdrawn),
            tuple(dict(self._trace[k]) for k in sorted(self._trace)),
        )


def summarize(data: ReportData) -> dict[str, Any]:
    """The report.json document."""
    tasks = data.tasks
    completed = [t for t in tasks if t.status == "completed"]
    failed = [t for t in tasks if t.status == "failed"]
    subtasks = data.subtasks
    latencies = [o["latency_s"] for o in data.operator]
    return {
        "schema": REPORT_SCHEMA,
        "meta": dict(data.meta),
        "tasks": {
            "found": len(tasks),
            "completed": len(completed),
            "failed": len(failed),
            "open": len(tasks) - len(completed) - len(failed),
            "success_rate": round(len(completed) / len(tasks), 4) if tasks else None,
            "failed_causes": dict(Counter(t.cause or "unknown" for t in failed)),
            "by_type": dict(Counter(t.type for t in tasks)),
            "list": [asdict(t) for t in tasks],
        },
        "subtasks": {
            "total": len(subtasks),
            "completed": sum(s.ok is True for s in subtasks),
            "failed": sum(s.ok is False and not s.cancelled for s in subtasks),
            "cancelled": sum(s.cancelled for s in subtasks),
            "by_skill": dict(Counter(s.skill for s in subtasks)),
            "list": [asdict(s) for s in subtasks],
        },
        "events": {
            "total": len(data.events),
            "by_kind": dict(Counter(e["kind"] for e in data.events)),
            "list": list(data.events),
        },
        "modules": {
            name: {
                "invocations": len(times),
                "mean_s": sum(times) / len(times),
                "total_s": sum(times),
            }
            for name, times in data.module_durations.items()
            if times
        },
        "operator": {
            "interactions": len(data.operator),
            "by_kind": dict(Counter(o["kind"] for o in data.operator)),
            "by": dict(Counter(o["by"] for o in data.operator)),
            "mean_latency_s": sum(latencies) / len(latencies) if latencies else None,
            "list": list(data.operator),
        },
        "ltl": judge_missions(data.declared, data.trace, data.violations, data.withdrawn),
        "messages": {
            "sent": sum(data.messages_sent.values()),
            "sent_by_kind": dict(data.messages_sent),
            "rejected": sum(data.messages_rejected.values()),
            "rejected_by_reason": dict(data.messages_rejected),
            # reliable delivery (actors.outbox), when recorded: queued, resent,
            # duplicates_dropped, pending at the end, max_latency_s, dropped_by_link, ...
            **({"delivery": dict(data.meta["delivery"])} if data.meta.get("delivery") else {}),
        },
        "automata": {m: [list(p) for p in points] for m, points in data.automata.items()},
        "world": {k: v for k, v in data.world.items() if k not in ("features", "applications")},
    }


def write_report(data: ReportData, out_dir: str | Path) -> dict[str, Path]:
    """Write report.json, the PNG charts and report.html into `out_dir`; returns the paths."""
    from ltlswarm.actors.recorder.plots import draw_all

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = summarize(data)
    pictures = draw_all(data, out)
    summary["files"] = sorted([p.name for p in pictures.values()] + ["report.html"])
    paths = {"json": out / "report.json", "html": out / "report.html", **pictures}
    paths["json"].write_text(json.dumps(_clean(summary), indent=2, allow_nan=False))
    paths["html"].write_text(render_html(summary, pictures), encoding="utf-8")
    return paths


def _clean(value: Any) -> Any:
    """JSON-safe copy: non-finite floats become null, tuples and sets lists, others str."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, Mapping):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple | set | frozenset):
        return [_clean(v) for v in value]
    return str(value)


def progress_line(now: float, duration: float, found: int, completed: int, width: int = 30) -> str:
    """One status line for a terminal progress bar: `[#####.....] 220/660 s  tasks 9/12`."""
    share = 0.0 if duration <= 0 else min(1.0, max(0.0, now / duration))
    filled = round(share * width)
    return (
        f"[{'#' * filled}{'.' * (width - filled)}] {now:5.0f}/{duration:.0f} s  "
        f"tasks {completed}/{found} done"
    )
