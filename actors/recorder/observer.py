"""The run's progress line and closing summary, watched from the traffic (not an actor).

`MissionObserver(bus, setup)` follows the keys that tell how the mission goes — task
instances, task statuses, adaptation events — and counts tasks found,
completed and failed (the progress bar), events by kind and LTL violations, and keeps each
task's detected type and last status. `finish_report(run, observer, out_dir)` has the
recorder actor write report.json, the PNGs and report.html, and returns the summary the
commands print and keep as run_summary.json: the counts as report.json has them at the
mission's end, each task's detected type beside the world's truth and final state.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ltlswarm.actors.recorder.report import progress_line
from ltlswarm.actors.runtime.bus_types import Bus, BusSample
from ltlswarm.protocols.codec import decode
from ltlswarm.protocols.messages import AdaptationEvent, TaskInstance
from ltlswarm.protocols.mission import TaskStatus
from ltlswarm.protocols.schema import MessageError


class MissionObserver:
    """Counts of the mission, from its traffic (see the module docstring)."""

    def __init__(self, bus: Bus, setup: Any) -> None:
        self.setup = setup
        self.found: set[str] = set()
        self.completed: set[str] = set()
        self.failed: dict[str, str] = {}
        self.events: dict[str, int] = {}
        self.violations = 0
        self.last_state: dict[str, str] = {}
        self.types: dict[str, str] = {}
        keys = setup.roster.keys
        self._declared = [bus.subscribe(key, self._on_sample)
                          for key in (keys.tasks(), keys.task_status(), keys.event())]

    def line(self, now: float) -> str:
        """The progress bar line."""
        duration = self.setup.duration_s
        return progress_line(min(now, duration), duration, len(self.found), len(self.completed))

    def _on_sample(self, sample: BusSample) -> None:
        if sample.kind != "put":
            return
        try:
            msg = decode(sample.payload)
        except MessageError:
            return
        if isinstance(msg, TaskInstance) and msg.task_id not in self.found:
            self.found.add(msg.task_id)
            self.types[msg.task_id] = msg.task_type
        elif isinstance(msg, TaskStatus):
            self.last_state[msg.task_id] = f"{msg.group_id}:{msg.state}:{msg.detail[:80]}"
            if msg.state == "completed":
                self.completed.add(msg.task_id)
                self.failed.pop(msg.task_id, None)
            elif msg.state in ("failed", "cancelled") and msg.task_id not in self.completed:
                self.failed[msg.task_id] = f"{msg.state}: {msg.detail}"
        elif isinstance(msg, AdaptationEvent):
            self.events[msg.kind] = self.events.get(msg.kind, 0) + 1
            if msg.kind == "ltl_violation":
                self.violations += 1

    def summary(self, snapshot: dict[str, Any]) -> dict[str, Any]:
        """The run's summary as the observer counted it (see `finish_report`)."""
        truth = {f["id"]: (f["type"], f["state"]) for f in snapshot.get("features", [])}
        found = len(self.found)
        completed = len(self.completed & self.found)
        return {
            "scenario": self.setup.scenario.name,
            "found": found,
            "completed": completed,
            "failed": found - completed,
            "success_rate": completed / found if found else 0.0,
            "violations": self.violations,
            "events": dict(sorted(self.events.items())),
            "world_tasks_total": snapshot.get("tasks_total"),
            "world_tasks_completed": snapshot.get("tasks_completed"),
            "failed_tasks": dict(sorted(self.failed.items())),
            "tasks": {
                task_id: {
                    "type": self.types.get(task_id),
                    "true_type": truth.get(task_id, ("?", "?"))[0],
                    "world_state": truth.get(task_id, ("?", "?"))[1],
                    "last_status": self.last_state.get(task_id, ""),
                }
                for task_id in sorted(self.found)
            },
        }

    def close(self) -> None:
        """Stop watching."""
        for declared in self._declared:
            declared.close()


async def finish_report(run: Any, observer: MissionObserver, out_dir: Path,
                        snapshot: dict[str, Any]) -> dict[str, Any]:
    """Have the recorder write the report into `out_dir`; return the run's summary."""
    setup = run.setup
    recorder = run.actor("recorder")
    if recorder is None:
        raise RuntimeError("the recorder is not running: no report can be written")
    data = await recorder.finish(
        out_dir, world=snapshot, scenario=setup.scenario.name,
        difficulty=setup.scenario.difficulty, seed=setup.world.seed,
        duration_s=setup.duration_s, speedup=setup.clock.speedup,
        faults=list(run.faults_done))
    summary = observer.summary(snapshot)
    summary["delivery"] = dict(data.meta.get("delivery", {}))
    return as_reported(summary, out_dir / "report.json")


def as_reported(summary: dict[str, Any], report_path: Path) -> dict[str, Any]:
    """The summary's counts as report.json has them, at the mission's end (the observer
    keeps counting while the report is written, so a busy machine would print more
    completions than the report and the world show); the observer's count stays as
    `counted_after_end`."""
    try:
        report = json.loads(report_path.read_text())
    except (OSError, ValueError):
        return summary
    tasks = report.get("tasks", {})
    summary["counted_after_end"] = {"found": summary["found"], "completed": summary["completed"]}
    for key in ("found", "completed", "failed", "success_rate"):
        if key in tasks:
            summary[key] = tasks[key]
    summary["violations"] = report.get("ltl", {}).get("violations", summary["violations"])
    summary["events"] = dict(sorted(report.get("events", {}).get("by_kind", {}).items()))
    return summary
