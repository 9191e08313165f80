"""The recorder actor: builds the run report from the deployment's traffic only.

`RecorderActor` subscribes to the keys of a deployment and feeds a
`actors.recorder.report.RunRecorder` from what goes over the wire, so the single-process
demo and the multi-process deployment build the same report the same way:

- `TaskInstance` (cloud/tasks): task found (type, feature id);
- `GroupPlan` (group/*/plan): task assigned to the group (re-allocation overwrites);
- `TaskStatus` (group/*/task_status): running -> started; completed; failed or cancelled ->
  failed, with the detail as the cause;
- `Dispatch` + `Progress`: subtask spans per robot (the skill comes from the dispatch);
- `AdaptationEvent`, `ActorFailure` (events/*): events by kind;
- `OperatorRequest` + `OperatorResponse`: interactions, by the operator when answered by
  the deadline, else by the default at the deadline;
- `MissionStatus` (cloud/mission_status): a batch (planning) mission's progress, its
  first `violated` a planning violation; a declared mission's formula;
- `TraceEvent` (cloud/trace): the global trace, on which the report judges every declared
  mission at the end (`report.judge_missions`);
- `ModuleTiming` (metrics/*): module invocations and durations;
- `RobotState` (robot/*/state): trajectories, one point per `position_interval_s` simulated.

It watches liveliness (`alive/**`); `finish(out_dir)` asks every actor it saw alive for
`ActorStatus` (StatusQuery on rpc/<id>) to add messages sent and rejected, then writes
report.json, the PNGs and report.html with `ltlswarm.actors.recorder.report.write_report`.
"""

from __future__ import annotations

import asyncio
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ltlswarm.actors.recorder.report import ReportData, RunRecorder, write_report
from ltlswarm.actors.runtime.actor import Actor, Envelope, RequestError
from ltlswarm.actors.runtime.bus_types import BusSample
from ltlswarm.actors.runtime.timebase import monotonic
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.codec import decode
from ltlswarm.protocols.keys import KeySpace, KeySpaceError
from ltlswarm.protocols.messages import (
    AdaptationEvent,
    Dispatch,
    DispatchCancel,
    GroupPlan,
    OperatorRequest,
    OperatorResponse,
    Progress,
    TaskInstance,
)
from ltlswarm.protocols.mission import MissionStatus, ModuleTiming, TaskStatus, TraceEvent
from ltlswarm.protocols.operator_flow import KIND_SPECS, OperatorFlowError, parse_kind
from ltlswarm.protocols.schema import Message, MessageError
from ltlswarm.protocols.telemetry import ActorFailure, ActorStatus, RobotState, StatusQuery


def delivery_totals(statuses: Any) -> dict[str, Any]:
    """Reliable-delivery counters of every actor (ActorStatus detail `delivery.*`), summed;
    latencies as the maximum; `by_actor` keeps the actors that queued or resent anything."""
    totals: dict[str, Any] = {}
    by_actor: dict[str, dict[str, float]] = {}
    for status in statuses:
        mine: dict[str, float] = {}
        for name, text in status.detail.items():
            if not name.startswith("delivery.") or text == "":
                continue
            field = name.removeprefix("delivery.")
            try:
                value = float(text)
            except ValueError:
                continue
            mine[field] = value
            if field.endswith("_s"):
                totals[field] = round(max(totals.get(field, 0.0), value), 3)
            else:
                totals[field] = int(totals.get(field, 0) + value)
        if mine.get("resent") or mine.get("duplicates_dropped") or mine.get("pending"):
            by_actor[status.actor_id] = mine
    totals["by_actor"] = by_actor
    return totals


class RecorderActor(Actor):
    """Listens to one deployment and keeps its `RunRecorder` (see the module docstring)."""

    role = "tool"

    def __init__(
        self,
        actor_id: str = "recorder",
        *,
        keys: KeySpace,
        clock: SimClock,
        robots: Mapping[str, tuple[str, str]] | None = None,
        position_interval_s: float = 1.0,
        inbox_size: int = 65536,
    ) -> None:
        super().__init__(actor_id, keys=keys, clock=clock, inbox_size=inbox_size)
        self.recorder = RunRecorder()
        self._robots = set(robots or {})
        for robot_id, (robot_type, group) in (robots or {}).items():
            self.recorder.robot(robot_id, robot_type, group)
        self.position_interval_s = position_interval_s
        self.seen_alive: dict[str, str] = {}  # actor id -> role, ever alive
        self.alive_now: set[str] = set()
        self.statuses: dict[str, ActorStatus] = {}
        self.unanswered: dict[str, str] = {}  # actor id -> why no status came
        self._group_of: dict[str, str] = {}
        self._skill_of: dict[str, str] = {}  # "<subtask>@<robot>" -> skill
        self._started: set[str] = set()
        self._last_position: dict[str, float] = {}
        self._requests: dict[str, OperatorRequest] = {}
        self._responses: dict[str, OperatorResponse] = {}
        self._violated: set[str] = set()
        self._last_state: dict[str, str] = {}
        self.found: set[str] = set()
        self.completed: set[str] = set()
        self.failed: set[str] = set()

    async def on_start(self) -> None:
        keys, prefix = self.keys, self.keys.prefix
        self.listen(keys.tasks(), TaskInstance)
        self.listen(f"{prefix}/group/*/plan", GroupPlan)
        self.listen(keys.task_status(), TaskStatus)
        self.listen(f"{prefix}/group/*/dispatch/*", Dispatch, DispatchCancel)
        self.listen(keys.robot_progress(), Progress)
        self.listen(keys.event(), AdaptationEvent, ActorFailure)
        self.listen(keys.operator_requests(), OperatorRequest)
        self.listen(keys.operator_responses(), OperatorResponse)
        self.listen(keys.mission_status(), MissionStatus)
        self.listen(keys.trace(), TraceEvent)
        self.listen(keys.metrics(), ModuleTiming)
        self._listen_states()
        self.watch_liveliness(keys.alive(), self._on_liveliness)

    def _listen_states(self) -> None:
        """RobotState at 4-10 Hz per robot: thinned per key BEFORE decoding (most are skipped)."""
        wall_gap = 0.5 * self.clock.wall_delay(self.position_interval_s)  # then by sim time
        last: dict[str, float] = {}

        def on_state(sample: BusSample) -> None:
            now = monotonic()
            if now - last.get(sample.key, -math.inf) < wall_gap:
                return
            last[sample.key] = now
            try:
                msg = decode(sample.payload, RobotState)
            except MessageError as error:
                self._reject(sample.key, error)
                return
            self._enqueue(Envelope(sample.key, msg), sample.key)

        self._declared.append(self.bus.subscribe(self.keys.robot_state(), on_state))
        self.subscribed.append(self.keys.robot_state())

    async def _on_liveliness(self, key: str, alive: bool) -> None:
        try:
            role, actor_id = self.keys.parse_alive(key)
        except KeySpaceError:
            return
        if alive:
            self.seen_alive[actor_id] = role
            self.alive_now.add(actor_id)
        else:
            self.alive_now.discard(actor_id)

    def alive_view(self) -> tuple[str, ...]:
        return tuple(sorted(self.alive_now))

    def counts(self) -> tuple[int, int, int]:
        """(tasks found, completed, failed) so far (for a progress bar)."""
        return len(self.found), len(self.completed), len(self.failed - self.completed)

    # ---------------------------------------------------------------- traffic
    async def on_receive(self, envelope: Envelope) -> Message | None:
        msg = envelope.message
        handler = getattr(self, f"_on_{msg.TAG}", None)
        if handler is not None:
            handler(msg)
        return None

    def _on_task_instance(self, msg: TaskInstance) -> None:
        self.found.add(msg.task_id)
        self.recorder.task_found(msg.task_id, msg.task_type, None, msg.detected_at,
                                 msg.attributes.get("feature_id"))

    def _on_group_plan(self, msg: GroupPlan) -> None:
        for task in msg.tasks:
            if self._group_of.get(task.task_id) != msg.group_id:
                self._group_of[task.task_id] = msg.group_id
                self.recorder.task_assigned(task.task_id, msg.group_id, msg.issued_at)

    def _on_task_status(self, msg: TaskStatus) -> None:
        self._last_state[msg.task_id] = msg.state
        if msg.state == "running":
            self.recorder.task_started(msg.task_id, msg.time)
        elif msg.state == "completed":
            self.completed.add(msg.task_id)
            self.recorder.task_completed(msg.task_id, msg.time)
        elif msg.state in ("failed", "cancelled"):
            self.failed.add(msg.task_id)
            cause = msg.detail or msg.state
            self.recorder.task_failed(
                msg.task_id, msg.time, cause if msg.state == "failed" else f"cancelled: {cause}")

    def _on_dispatch(self, msg: Dispatch) -> None:
        self._skill_of[f"{msg.subtask.subtask_id}@{msg.robot_id}"] = msg.subtask.skill

    def _on_progress(self, msg: Progress) -> None:
        span = f"{msg.subtask_id}@{msg.robot_id}"
        skill = self._skill_of.get(span, "unknown")
        if msg.state == "running" and span not in self._started:
            self._started.add(span)
            self.recorder.subtask_started(msg.subtask_id, msg.task_id, msg.robot_id, skill,
                                          msg.time)
        elif msg.state in ("succeeded", "failed", "cancelled"):
            if span not in self._started:
                self._started.add(span)
                self.recorder.subtask_started(msg.subtask_id, msg.task_id, msg.robot_id, skill,
                                              msg.time)
            self.recorder.subtask_finished(msg.subtask_id, msg.robot_id, msg.time,
                                           ok=msg.state == "succeeded", cause=msg.detail,
                                           cancelled=msg.state == "cancelled")

    def _on_adaptation_event(self, msg: AdaptationEvent) -> None:
        self.recorder.event(msg.kind, msg.time, msg.source, subject=msg.subject,
                            group=msg.group_id, detail=msg.detail)

    def _on_actor_failure(self, msg: ActorFailure) -> None:
        self.recorder.event("actor_failure", msg.time, msg.actor_id, subject=msg.actor_id,
                            detail=msg.error, gave_up=msg.gave_up)

    def _on_operator_request(self, msg: OperatorRequest) -> None:
        self._requests.setdefault(msg.request_id, msg)

    def _on_operator_response(self, msg: OperatorResponse) -> None:
        self._responses.setdefault(msg.request_id, msg)

    def _on_trace_event(self, msg: TraceEvent) -> None:
        self.recorder.trace_event(msg.task_id, msg.task_type, msg.kind, msg.time, msg.seq)

    def _on_mission_status(self, msg: MissionStatus) -> None:
        if msg.detail.startswith("rejected"):
            self.recorder.event("mission_rejected", msg.time, "cloud", subject=msg.mission_id,
                                detail=msg.detail)
            return
        if msg.declared:  # judged at the end on the recorded trace (report.judge_missions)
            self.recorder.declared_mission(msg.mission_id, msg.formula,
                                           withdrawn=msg.detail.startswith("withdrawn"))
            return
        distance = math.inf if msg.distance is None else msg.distance
        self.recorder.automaton(msg.mission_id, msg.time, distance, msg.status)
        if msg.status == "violated" and msg.mission_id not in self._violated:
            self._violated.add(msg.mission_id)
            task = next((w for w in msg.detail.split() if w in self.found), "")
            self.recorder.violation(msg.mission_id, msg.time, task, msg.detail)

    def _on_module_timing(self, msg: ModuleTiming) -> None:
        self.recorder.module_invocation(msg.module, msg.duration_s)

    def _on_robot_state(self, msg: RobotState) -> None:
        last = self._last_position.get(msg.robot_id)
        if last is not None and msg.time - last < self.position_interval_s:
            return
        self._last_position[msg.robot_id] = msg.time
        if msg.robot_id not in self._robots:
            self._robots.add(msg.robot_id)
            self.recorder.robot(msg.robot_id, msg.robot_type, msg.group_id)
        self.recorder.position(msg.robot_id, msg.time, msg.position.x, msg.position.y)

    # ---------------------------------------------------------------- the end
    def resolve_operator(self, now: float) -> None:
        """Turn requests and answers into interactions (answered in time, else the default)."""
        for request_id, request in self._requests.items():
            response = self._responses.get(request_id)
            deadline = request.deadline if request.deadline is not None else math.inf
            if response is not None and response.time <= deadline:
                choice = response.choice or response.decision
                self.recorder.operator_interaction(request.kind, response.time, "operator",
                                                   choice, response.time - request.time,
                                                   request.group_id)
            elif deadline <= now:
                try:
                    default = KIND_SPECS[parse_kind(request.kind)].default
                except OperatorFlowError:
                    default = "none"
                self.recorder.operator_interaction(request.kind, deadline, "default", default,
                                                   deadline - request.time, request.group_id)
        self._requests, self._responses = {}, {}

    async def collect_statuses(self, timeout: float = 2.0) -> None:
        """StatusQuery every actor seen alive; add messages sent and rejected per role."""
        asked = sorted(a for a in self.seen_alive if a != self.actor_id)

        async def ask(actor_id: str) -> None:
            try:
                self.statuses[actor_id] = await self.request(
                    self.keys.rpc(actor_id), StatusQuery(asker=self.actor_id),
                    timeout=timeout, expect=ActorStatus)
            except RequestError as error:
                self.unanswered[actor_id] = str(error)

        await asyncio.gather(*(ask(a) for a in asked))
        own = self.metrics
        self.recorder.message_sent(self.role, own.sent_total)
        for reason, n in own.rejected.items():
            self.recorder.message_rejected(reason, n)
        for status in self.statuses.values():
            self.recorder.message_sent(status.role, status.sent)
            for reason, n in status.rejected.items():
                self.recorder.message_rejected(reason, n)
        self.recorder.set_meta(delivery=delivery_totals(self.statuses.values()))

    async def drain(self, timeout_s: float = 10.0) -> int:
        """Wait until every message already received is recorded; returns what is left."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout_s
        while self._inbox.qsize() and loop.time() < deadline and self._bus is not None:
            await asyncio.sleep(0.02)
        return self._inbox.qsize()

    def data(self) -> ReportData:
        """A frozen copy of what was recorded so far."""
        return self.recorder.data()

    async def finish(
        self, out_dir: str | Path | None, *, world: Mapping[str, Any] | None = None,
        drain_timeout_s: float = 10.0, **meta: Any,
    ) -> ReportData:
        """Close the books: operator outcomes, actor statuses, meta; write the report files."""
        backlog = self._inbox.qsize()
        left = await self.drain(drain_timeout_s)
        self.log.info("recorder.finish", backlog=backlog, left=left)
        now = max(0.0, self.now())
        self.resolve_operator(now)
        for task_id in sorted(self.found - self.completed - self.failed):
            last = self._last_state.get(task_id, "not allocated")
            self.recorder.task_failed(task_id, now, f"open at the end of the mission ({last})")
        await self.collect_statuses()
        self.recorder.set_meta(
            **meta,
            actors_seen=len(self.seen_alive),
            actors_alive_at_end=len(self.alive_now),
            status_unanswered=sorted(self.unanswered),
            recorded_until_s=now,
            unrecorded_backlog=left,
        )
        if world is not None:
            self.recorder.world_snapshot(world)
        data = self.recorder.data()
        if out_dir is not None:
            await asyncio.to_thread(write_report, data, out_dir)
        return data
