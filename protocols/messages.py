"""Planning-level messages: missions, tasks, plans, subtasks, dispatch, progress, events, operator.

The data flow of the paper's Methods, one level per type:
operator -> `MissionSpec` -> cloud; robots/edges -> `TaskInstance` -> cloud; cloud ->
`GroupPlan` -> edge; edge -> `SubtaskScheme` (layered DAG of `Subtask`) -> `Dispatch` ->
robot; robot -> `Progress` -> edge/cloud; anyone -> `AdaptationEvent`; edge <->
operator `OperatorRequest`/`OperatorResponse`. Times are simulated-clock seconds.

Telemetry (robot state, observations, heartbeats, group status) is in
`ltlswarm.protocols.telemetry`.
Everything is re-exported from `protocols`.
"""

from __future__ import annotations

from dataclasses import field
from typing import Annotated, Literal

from ltlswarm.protocols.schema import (
    Fraction,
    Id,
    Message,
    MessageError,
    Probability,
    Range,
    Record,
    Seconds,
    message,
    record,
)

RobotCount = Annotated[int, Range(1, 64)]

SubtaskKind = Literal["action", "exploration"]  # exploration: search for `resource` near by
ProgressState = Literal["pending", "running", "succeeded", "failed", "cancelled"]
AdaptationKind = Literal[
    "new_task_type",  # a task type never seen: cloud re-reasons and re-assigns
    "new_task_instance",  # another instance of a known type: cloud assigns, edge re-schedules
    "new_resource_type",  # a resource type never seen: edge regenerates the scheme
    "new_resource_instance",  # another instance of a known resource: edge re-schedules
    "robot_failure",  # a robot stopped (liveliness lost or reported failed)
    "robot_recovered",  # a lost robot is back
    "edge_failure",  # an edge actor stopped
    "edge_recovered",  # a lost edge is back
    "exploration_timeout",  # exploration did not find the resource in time
    "ltl_violation",  # a mission automaton has no accepting continuation left
    "ltl_violation_retracted",  # a report heard late but timed earlier cured a violation
    "ltl_unkeepable",  # a declared ordering can no longer be kept (its partner ended)
    "plan_order_broken",  # a task's completion breaks its batch's planned order: withdrawn
    "subtask_failed",  # a robot reported a subtask failed
    "operator_edit",  # the operator changed a detection, scheme or assignment
]
OperatorRequestKind = Literal[
    # the trigger points of the running system (protocols.operator_flow.RequestKind)
    "low_confidence_detection",
    "new_task_type",
    "scheme_confirmation",
    "infeasible_assignment",
    "exploration_failure",
    # further interaction modalities of the paper's interface
    "confirm_detection",
    "review_scheme",
    "review_assignment",
    "draw_exploration_area",
    "teleoperate",
    "acknowledge",
]
OperatorDecision = Literal["accept", "reject", "edit"]


@record
class Position(Record):
    """A point in the site frame (metres, east-north-up)."""

    x: float  # east, m
    y: float  # north, m
    z: float = 0.0  # up, m


@message("mission_spec")
class MissionSpec(Message):
    """An operator's mission or rule: an LTL formula over task types' events (`start_af`,
    a declared mission) or over task propositions (`af_3`); or the withdrawal of one."""

    mission_id: Id  # unique id (the name) of this mission
    formula: str  # LTL text, e.g. "G(found_tp -> (!start_af W start_tp))"
    description: str = ""  # the operator's words, for display
    operator_id: Id = "operator"  # who issued it
    priority: int = 0  # larger first when missions compete
    issued_at: Seconds = 0.0  # simulated time of issue
    withdraw: bool = False  # True: stop the active mission `mission_id` (formula unused)


@message("task_instance")
class TaskInstance(Message):
    """A task the swarm found or was given: one instance of a feature type at a site."""

    task_id: Id  # unique id of this instance
    task_type: str  # feature type, e.g. "gas_fire_high_temperature"
    category: Id  # the domain's category of its type (or exploration, other): any identifier
    site: str  # name of the site/area, e.g. "tank_farm_b"
    position: Position  # where it is
    proposition: Id  # the LTL proposition that becomes true when it is done
    detected_by: Id  # robot or operator that reported it
    detected_at: Seconds  # simulated time of detection
    confidence: Probability = 1.0  # detector confidence
    attributes: dict[str, str] = field(default_factory=dict)  # free key/values


@record
class PlannedTask(Record):
    """One task inside a group plan, with the window the cloud scheduled for it."""

    task_id: Id  # the task
    proposition: Id  # its LTL proposition
    earliest_start: Seconds  # not before this time
    expected_end: Seconds  # the cloud's estimate of completion
    after: tuple[Id, ...] = ()  # task ids that must have started first (declared missions)
    after_end: tuple[Id, ...] = ()  # those of `after` that must have ended, not just started
    blocks: int = 0  # open tasks (any group) whose `after` names this one: they wait for it
    tried: tuple[Id, ...] = ()  # groups that gave it up before (escalated or lost)


@message("group_plan")
class GroupPlan(Message):
    """The cloud's allocation of tasks to one robot group (edge)."""

    plan_id: Id  # unique id of this plan version
    group_id: Id  # the group that must carry it out
    mission_id: Id  # the mission it serves
    tasks: tuple[PlannedTask, ...]  # in scheduled order
    issued_at: Seconds  # simulated time of issue
    revision: int = 0  # increases each time the cloud re-plans this group

    def check(self) -> None:
        _unique(self.tasks, "task_id", "tasks")


@message("subtask")
class Subtask(Message):
    """One node of a layered subtask DAG: a skill some robots perform, maybe with a resource."""

    subtask_id: Id  # unique id (within the scheme)
    task_id: Id  # the task it belongs to
    skill: Id  # the domain's skill name
    resource: str | None = None  # resource it needs (the domain's name); None if none
    robot_count: RobotCount = 1  # how many robots must perform it together
    duration: Seconds = 0.0  # expected duration d_sigma
    success_probability: Probability = 1.0  # p_hat_sigma (exploration < 1)
    depends_on: tuple[Id, ...] = ()  # subtask ids that must finish first
    layer: int = 0  # layer index in the layered DAG
    location: Position | None = None  # where it happens, if known
    kind: SubtaskKind = "action"  # exploration: the robot searches for `resource`

    def check(self) -> None:
        if self.subtask_id in self.depends_on:
            raise MessageError("depends_on", f"{self.subtask_id} depends on itself")


@message("subtask_scheme")
class SubtaskScheme(Message):
    """A candidate decomposition of one task: a layered DAG of subtasks."""

    scheme_id: Id  # unique id of this candidate
    task_id: Id  # the task it decomposes
    group_id: Id  # the edge that generated it
    subtasks: tuple[Subtask, ...]  # the DAG nodes; edges are their depends_on lists
    source: str = ""  # who generated it: LLM model name or "plan-library"
    created_at: Seconds = 0.0  # simulated time

    def check(self) -> None:
        _unique(self.subtasks, "subtask_id", "subtasks")
        known = {subtask.subtask_id for subtask in self.subtasks}
        for index, subtask in enumerate(self.subtasks):
            for dependency in subtask.depends_on:
                if dependency not in known:
                    raise MessageError(
                        f"subtasks[{index}].depends_on", f"unknown subtask {dependency!r}"
                    )


@message("dispatch")
class Dispatch(Message):
    """An edge tells one robot to perform one subtask, starting at a time."""

    dispatch_id: Id  # unique id of this order
    robot_id: Id  # the robot that must act
    group_id: Id  # the edge that sends it
    subtask: Subtask  # what to do
    start_at: Seconds  # simulated time to start
    partners: tuple[Id, ...] = ()  # other robots performing the same subtask
    issued_at: Seconds = 0.0  # simulated time of issue


@message("dispatch_cancel")
class DispatchCancel(Message):
    """An edge takes back one order (its plan changed: a predecessor runs again, or the
    task was withdrawn): the robot stops it if it is still its current one."""

    dispatch_id: Id  # the order taken back
    robot_id: Id  # the robot that has it
    group_id: Id  # the edge that sent it
    reason: str = ""  # why, for the robot's cancelled Progress
    time: Seconds = 0.0  # simulated time of the decision


@message("progress")
class Progress(Message):
    """A robot's report on one subtask: its state and the fraction done."""

    robot_id: Id  # reporter
    subtask_id: Id  # which subtask
    task_id: Id  # its task
    state: ProgressState  # pending, running, succeeded, failed, cancelled
    fraction: Fraction  # 0..1 done
    time: Seconds  # simulated time of the report
    dispatch_id: str = ""  # the order it answers, if any
    detail: str = ""  # reason for failure, found resource, ...


@message("adaptation_event")
class AdaptationEvent(Message):
    """A trigger of online adaptation; it wakes the one module that must react."""

    event_id: Id  # unique id
    kind: AdaptationKind  # what happened
    source: Id  # actor that raised it
    subject: str  # id of what it is about: robot, task, resource or mission
    time: Seconds  # simulated time
    group_id: str = ""  # group concerned, if any
    detail: str = ""  # human-readable explanation


@message("operator_request")
class OperatorRequest(Message):
    """The system asks a human: confirm, review, draw or take over."""

    request_id: Id  # unique id
    group_id: Id  # the group (and operator console) it concerns
    kind: OperatorRequestKind  # what is asked
    prompt: str  # question shown to the operator
    subject: str  # id of the detection, scheme or assignment in question
    time: Seconds  # simulated time asked
    options: tuple[str, ...] = ()  # choices offered, if any
    deadline: Seconds | None = None  # proceed with the default after this time


@message("operator_response")
class OperatorResponse(Message):
    """A human's answer to one operator request."""

    request_id: Id  # the request answered
    operator_id: Id  # who answered
    decision: OperatorDecision  # accept, reject or edit
    time: Seconds  # simulated time answered
    choice: str | None = None  # option picked, if options were offered
    edits: dict[str, str] = field(default_factory=dict)  # field -> new value, for edits
    comment: str = ""  # free text (also what the operator tells the LLM)

    def check(self) -> None:
        if self.decision == "edit" and not self.edits and self.choice is None:
            raise MessageError("edits", "an edit decision needs edits or a choice")


def _unique(records: tuple[Record, ...], attribute: str, field: str) -> None:
    seen: set[str] = set()
    for index, item in enumerate(records):
        value = getattr(item, attribute)
        if value in seen:
            raise MessageError(f"{field}[{index}].{attribute}", f"duplicate {value!r}")
        seen.add(value)
