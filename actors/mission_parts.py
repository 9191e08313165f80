"""The demo's non-planning actors and its watcher: cloud/operator/recorder factories, progress.

- `mission_extras(setup, out_dir)` -> (factories for cloud, operator and recorder, a
  `ReportSink`): the mission cloud (`ltlswarm.actors.mission_cloud.MissionCloud`, store in
  `out_dir/cloud.sqlite`), the operator actor (`ltlswarm.actors.operator`) with the scenario's
  policy, and the recorder actor (`ltlswarm.actors.recorder`) when those modules exist; without a
  recorder actor the `DemoObserver` feeds the report from the traffic itself.
- `DemoObserver(bus, setup)`: watches the deployment's traffic on the bus (not an actor):
  counts tasks found / completed for the progress line and, as the fallback recorder,
  feeds a `ltlswarm.tools.report.RunRecorder` from TaskInstance, TaskStatus, Dispatch, Progress,
  events, operator requests/responses, MissionStatus, ModuleTiming and robot positions.
- `ReportSink.finish(run, observer)`: writes the report (recorder actor's or fallback)
  and returns `{"summary": {...}}` for the command's last lines.
"""

from __future__ import annotations

import importlib
import json
import math
from pathlib import Path
from typing import Any

import structlog

from ltlswarm.protocols.codec import decode
from ltlswarm.protocols.messages import (
    AdaptationEvent,
    Dispatch,
    OperatorRequest,
    OperatorResponse,
    Progress,
    TaskInstance,
)
from ltlswarm.protocols.mission import MissionStatus, ModuleTiming, TaskStatus
from ltlswarm.protocols.schema import MessageError
from ltlswarm.protocols.telemetry import ActorFailure, RobotState
from ltlswarm.tools.report import RunRecorder, write_report

log = structlog.get_logger("ltlswarm.demo")


def _optional(module: str) -> Any:
    try:
        return importlib.import_module(module)
    except ImportError:
        return None


class DemoObserver:
    """Progress counts and the fallback traffic recorder (see module docstring)."""

    def __init__(self, bus: Any, setup: Any) -> None:
        self.setup = setup
        self.recorder = RunRecorder()
        self.found: set[str] = set()
        self.completed: set[str] = set()
        self.failed: dict[str, str] = {}
        self.events: dict[str, int] = {}
        self.violations = 0
        self.requests: dict[str, OperatorRequest] = {}
        self.last_state: dict[str, str] = {}
        self.types: dict[str, str] = {}
        self._dispatch: dict[str, Dispatch] = {}
        self._last_position: dict[str, float] = {}
        for robot in setup.swarm.robots:
            self.recorder.robot(robot.id, robot.type, robot.group)
        self._declared = bus.subscribe(setup.config.keys.everything, self._on_sample)

    def line(self, now: float) -> str:
        """The progress bar line."""
        from ltlswarm.tools.report import progress_line

        return progress_line(
            min(now, self.setup.duration_s),
            self.setup.duration_s,
            len(self.found),
            len(self.completed),
        )

    def _on_sample(self, sample: Any) -> None:
        if sample.kind != "put":
            return
        try:
            msg = decode(sample.payload)
        except MessageError as error:
            self.recorder.message_rejected(error.reason)
            return
        handler = getattr(self, f"_on_{msg.TAG}", None)
        if handler is not None:
            handler(msg)

    def _on_task_instance(self, msg: TaskInstance) -> None:
        if msg.task_id not in self.found:
            self.found.add(msg.task_id)
            self.types[msg.task_id] = msg.task_type
            self.recorder.task_found(
                msg.task_id,
                msg.task_type,
                None,
                msg.detected_at,
                feature_id=msg.attributes.get("feature_id", msg.task_id),
            )

    def _on_task_status(self, msg: TaskStatus) -> None:
        rec = self.recorder
        self.last_state[msg.task_id] = f"{msg.group_id}:{msg.state}:{msg.detail[:80]}"
        if msg.state == "assigned":
            rec.task_assigned(msg.task_id, msg.group_id, msg.time)
        elif msg.state == "running":
            rec.task_started(msg.task_id, msg.time)
        elif msg.state == "completed":
            self.completed.add(msg.task_id)
            self.failed.pop(msg.task_id, None)
            rec.task_completed(msg.task_id, msg.time)
        elif msg.state in ("failed", "cancelled") and msg.task_id not in self.completed:
            self.failed[msg.task_id] = f"{msg.state}: {msg.detail}"
            rec.task_failed(msg.task_id, msg.time, f"{msg.state}: {msg.detail}")

    def _on_dispatch(self, msg: Dispatch) -> None:
        self._dispatch[msg.dispatch_id] = msg

    def _on_progress(self, msg: Progress) -> None:
        dispatch = self._dispatch.get(msg.dispatch_id)
        if dispatch is None:
            return
        sub = dispatch.subtask
        if msg.state == "running":
            self.recorder.subtask_started(
                sub.subtask_id, sub.task_id, msg.robot_id, sub.skill, msg.time
            )
        elif msg.state in ("succeeded", "failed", "cancelled"):
            self.recorder.subtask_finished(
                sub.subtask_id,
                msg.robot_id,
                msg.time,
                ok=msg.state == "succeeded",
                cause=msg.detail,
                cancelled=msg.state == "cancelled",
            )

    def _on_adaptation_event(self, msg: AdaptationEvent) -> None:
        self.events[msg.kind] = self.events.get(msg.kind, 0) + 1
        self.recorder.event(
            msg.kind,
            msg.time,
            msg.source,
            subject=msg.subject,
            group=msg.group_id,
            detail=msg.detail,
        )
        if msg.kind == "ltl_violation":
            self.violations += 1
            self.recorder.violation(msg.subject, msg.time, detail=msg.detail)

    def _on_actor_failure(self, msg: ActorFailure) -> None:
        self.recorder.event("actor_failure", msg.time, msg.actor_id, detail=msg.error)

    def _on_module_timing(self, msg: ModuleTiming) -> None:
        self.recorder.module_invocation(msg.module, msg.duration_s)

    def _on_operator_request(self, msg: OperatorRequest) -> None:
        self.requests[msg.request_id] = msg

    def _on_operator_response(self, msg: OperatorResponse) -> None:
        request = self.requests.get(msg.request_id)
        if request is not None:
            self.recorder.operator_interaction(
                request.kind,
                msg.time,
                "operator",
                msg.choice or msg.decision,
                max(0.0, msg.time - request.time),
                request.group_id,
            )

    def _on_mission_status(self, msg: MissionStatus) -> None:
        distance = math.inf if msg.distance is None else msg.distance
        self.recorder.automaton(msg.mission_id, msg.time, distance, msg.status)

    def _on_robot_state(self, msg: RobotState) -> None:
        last = self._last_position.get(msg.robot_id, -math.inf)
        if msg.time - last >= 1.0:
            self._last_position[msg.robot_id] = msg.time
            self.recorder.position(msg.robot_id, msg.time, msg.position.x, msg.position.y)

    def close(self) -> None:
        """Stop watching."""
        self._declared.close()


class ReportSink:
    """Writes the report at the end of a run (see module docstring)."""

    def __init__(self, setup: Any, out_dir: Path, recorder_actor_id: str | None) -> None:
        self.setup, self.out_dir, self.recorder_actor_id = setup, out_dir, recorder_actor_id

    async def finish(self, run: Any, observer: DemoObserver) -> dict[str, Any]:
        """Write report.json + pictures + HTML; return the summary."""
        world = run.actor("world")
        snapshot = world.snapshot() if world is not None else self.setup.world.snapshot()
        recorder = observer.recorder
        actor = run.actor(self.recorder_actor_id) if self.recorder_actor_id else None
        meta = {
            "scenario": self.setup.scenario.name,
            "difficulty": self.setup.scenario.difficulty,
            "seed": self.setup.world.seed,
            "duration_s": self.setup.duration_s,
            "speedup": self.setup.clock.speedup,
            "faults": list(run.faults_done),
        }
        if actor is not None and hasattr(actor, "finish"):
            try:
                data = await actor.finish(self.out_dir, world=snapshot, **meta)
                summary = self._summary(observer, snapshot)
                summary["delivery"] = dict(data.meta.get("delivery", {}))
                return {"summary": _as_reported(summary, self.out_dir / "report.json")}
            except Exception:
                log.exception("demo.recorder_failed; using the fallback recorder")
        for actor_id in list(run.supervisor.actors):
            instance = run.actor(actor_id)
            if instance is None:
                continue
            for kind, n in instance.metrics.sent.items():
                recorder.message_sent(kind, n)
            for reason, n in instance.metrics.rejected.items():
                recorder.message_rejected(reason, n)
        for open_id in observer.found - observer.completed - set(observer.failed):
            recorder.task_failed(open_id, self.setup.duration_s, "open at the end of the mission")
        for resolution in _resolutions(run):
            recorder.operator_interaction(
                resolution.kind.value,
                resolution.resolved_at,
                "default",
                resolution.choice,
                resolution.latency_s,
            )
        recorder.set_meta(
            scenario=self.setup.scenario.name,
            difficulty=self.setup.scenario.difficulty,
            seed=self.setup.world.seed,
            duration_s=self.setup.duration_s,
            speedup=self.setup.clock.speedup,
            faults=list(run.faults_done),
        )
        recorder.world_snapshot(snapshot)
        write_report(recorder.data(), self.out_dir)
        summary = self._summary(observer, snapshot)
        return {"summary": _as_reported(summary, self.out_dir / "report.json")}

    def _summary(self, observer: DemoObserver, snapshot: dict[str, Any]) -> dict[str, Any]:
        truth = {f["id"]: (f["type"], f["state"]) for f in snapshot.get("features", [])}
        found = len(observer.found)
        completed = len(observer.completed & observer.found)
        return {
            "scenario": self.setup.scenario.name,
            "found": found,
            "completed": completed,
            "failed": found - completed,
            "success_rate": completed / found if found else 0.0,
            "violations": observer.violations,
            "events": dict(sorted(observer.events.items())),
            "world_tasks_total": snapshot.get("tasks_total"),
            "world_tasks_completed": snapshot.get("tasks_completed"),
            "failed_tasks": dict(sorted(observer.failed.items())),
            "tasks": {
                task_id: {
                    "type": observer.types.get(task_id),
                    "true_type": truth.get(task_id, ("?", "?"))[0],
                    "world_state": truth.get(task_id, ("?", "?"))[1],
                    "last_status": observer.last_state.get(task_id, ""),
                }
                for task_id in sorted(observer.found)
            },
        }


def _as_reported(summary: dict[str, Any], report_path: Path) -> dict[str, Any]:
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


def _resolutions(run: Any) -> list[Any]:
    """Operator requests that ended with the safe default, from every edge's desk."""
    out = []
    for actor_id in list(run.supervisor.actors):
        desk = getattr(run.actor(actor_id), "desk", None)
        if desk is not None:
            out += [r for r in desk.resolutions if r.by == "default"]
    return out


def mission_extras(setup: Any, out_dir: Path) -> tuple[dict[str, Any], ReportSink]:
    """Factories for cloud, operator and recorder (see module docstring)."""
    extras: dict[str, Any] = {}
    outboxes = out_dir / "outbox"  # the actors' durable outboxes: a new run starts empty
    if outboxes.is_dir():
        for leftover in outboxes.glob("*.sqlite*"):
            leftover.unlink(missing_ok=True)
    setup.options.setdefault("outbox_dir", str(outboxes))
    cloud_module = _optional("ltlswarm.actors.mission_cloud")
    if cloud_module is not None:
        store = out_dir / "cloud.sqlite"
        for leftover in (store, Path(f"{store}-wal"), Path(f"{store}-shm")):
            leftover.unlink(missing_ok=True)
        bases = {g: robots[0].start for g, robots in setup.swarm.groups.items()}

        def cloud() -> Any:
            settings = cloud_module.CloudSettings(
                store_path=store,
                domain=setup.domain,
                group_bases=bases,
                operator_timeouts=setup.scenario.operator.get("timeouts", {}),
                seed=setup.world.seed,
            )
            return cloud_module.MissionCloud(
                "cloud", config=setup.config, clock=setup.clock, settings=settings
            )

        extras["cloud"] = cloud
    recorder_id = None
    recorder_module = _optional("ltlswarm.actors.recorder")
    if recorder_module is not None and not setup.options.get("fallback_recorder"):
        recorder_id = "recorder"
        robots = {r.id: (r.type, r.group) for r in setup.swarm.robots}
        extras["recorder"] = lambda: recorder_module.RecorderActor(
            "recorder", keys=setup.config.keys, clock=setup.clock, robots=robots
        )
    operator_module = _optional("ltlswarm.actors.operator")
    policy = setup.options.get("operator_policy", "scripted")
    if operator_module is not None:
        from ltlswarm.actors.world import make_operator

        script = make_operator(setup.scenario)[1] if policy == "scripted" else None
        extras["operator"] = lambda: operator_module.OperatorActor(
            "operator",
            keys=setup.config.keys,
            clock=setup.clock,
            script=script,
            truth=setup.world.truth,
        )
    return extras, ReportSink(setup, out_dir, recorder_id)
