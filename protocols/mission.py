"""Messages of the running mission: task lifecycle, resources, mission status, module timings,
and the simulated world's sensing and effect requests.

Flow: an edge puts `TaskStatus` on `group/<g>/task_status` whenever one of its tasks changes
state (the cloud's monitor advances mission automata on `completed`; other edges read it for
cross-group precedence); edges put `ResourceReport` on `group/<g>/resources` (the cloud stores
them, other groups reuse them); the cloud puts `MissionStatus` on `cloud/mission_status` after
each monitor step; every actor puts `ModuleTiming` on `metrics/<actor>` for each module
invocation (the report's table S4). In simulation, robots ask the world actor (its
`rpc/<world id>` queryable) what they sense (`SenseRequest` -> `SenseReply`) and what their
skill did (`ApplyRequest` -> `ApplyReply`). Times are simulated-clock seconds.
"""

from __future__ import annotations

from typing import Literal

from ltlswarm.protocols.messages import Position
from ltlswarm.protocols.schema import Id, Message, MessageError, Probability, Seconds, message
from ltlswarm.protocols.telemetry import Observation

TaskState = Literal[
    "assigned",  # the cloud gave it to this group
    "generating",  # subtask schemes are being generated
    "scheduled",  # a scheme is chosen and its subtasks are in the dispatcher
    "running",  # at least one of its subtasks started
    "completed",  # every subtask of the chosen scheme succeeded
    "failed",  # it cannot be done (detail says why)
    "escalated",  # this group cannot do it; the cloud must re-allocate
    "cancelled",  # withdrawn (re-allocated elsewhere, or the operator rejected it)
]
MissionVerdict = Literal["satisfied", "pending", "violated"]


@message("task_status")
class TaskStatus(Message):
    """One task's lifecycle step, reported by the group that holds it."""

    task_id: Id  # the task
    group_id: Id  # the group reporting
    state: TaskState  # what happened
    time: Seconds  # simulated time
    proposition: str = ""  # its LTL proposition (the letter a completion contributes)
    scheme_id: str = ""  # the chosen scheme, once there is one
    detail: str = ""  # cause of failure or escalation, or other explanation
    missing_skills: tuple[str, ...] = ()  # for escalation: skills the group lacks
    prefer_group: str = ""  # for escalation: the group the reporter expects to start it soonest
    after_done: tuple[Id, ...] = ()  # for running: predecessors the reporter saw started


@message("resource_report")
class ResourceReport(Message):
    """A resource a group found (or found used up), shared with the cloud and other groups."""

    resource_id: Id  # unique id (the world feature id in simulation)
    resource_type: str  # the domain's resource type
    position: Position  # where it is
    group_id: Id  # the group that found it
    reported_by: Id  # robot or operator
    time: Seconds  # simulated time
    quantity: int = 1  # uses left, if known
    confidence: Probability = 1.0  # detector confidence
    available: bool = True  # False once used up or found missing


@message("mission_status")
class MissionStatus(Message):
    """The monitor's verdict on one mission after a task completion (eq. S28)."""

    mission_id: Id  # the mission
    status: MissionVerdict  # satisfied, pending or violated
    time: Seconds  # simulated time
    distance: float | None = None  # sum of distances to acceptance; None when infinite
    trace: tuple[str, ...] = ()  # propositions of the completed tasks, in order
    detail: str = ""  # e.g. the task whose completion violated it
    formula: str = ""  # the mission's formula (declared missions)
    declared: bool = False  # a declared mission over task types (else a batch mission)


TraceKind = Literal["found", "start", "done", "ended"]


@message("trace_event")
class TraceEvent(Message):
    """One event of the global trace the declared missions are judged on (the cloud's)."""

    task_id: Id
    task_type: Id  # the type's proposition abbreviation
    kind: TraceKind
    time: Seconds  # mission time it happened
    seq: int = 0  # the cloud's arrival order (ties of time)

    def check(self) -> None:
        if self.seq < 0:
            raise MessageError("seq", "an arrival order cannot be negative")


@message("module_timing")
class ModuleTiming(Message):
    """One invocation of a planning module, with its wall-clock duration (table S4)."""

    actor_id: Id  # who ran it
    module: Id  # e.g. task_reasoning, subtask_generation, subtask_assignment
    duration_s: float  # wall-clock seconds it took
    time: Seconds  # simulated time it ran
    trigger: str = ""  # the event kind that woke it

    def check(self) -> None:
        if self.duration_s < 0:
            raise MessageError("duration_s", "a duration cannot be negative")


@message("sense_request")
class SenseRequest(Message):
    """A robot asks the simulated world what its sensors see from where it is."""

    robot_id: Id  # who senses
    robot_type: Id  # platform type, sets the sensor range
    position: Position  # from where
    time: Seconds  # simulated time


@message("sense_reply")
class SenseReply(Message):
    """What the robot's sensors see: one Observation per detected feature."""

    robot_id: Id  # who sensed
    time: Seconds  # simulated time
    observations: tuple[Observation, ...] = ()  # nearest first


@message("apply_request")
class ApplyRequest(Message):
    """A robot performed a skill on a feature (possibly with a resource it carries)."""

    request_id: Id  # unique id
    robot_id: Id  # who acted
    skill: Id  # skill of table S2
    feature_id: Id  # the task (or resource) feature acted on
    position: Position  # where the robot is
    time: Seconds  # simulated time
    resource: str | None = None  # resource type used, if any
    resource_id: str | None = None  # the resource instance it came from, if known
    rejoin: bool = False  # asking again about a pending joint action (no new attempt)
    leave: bool = False  # the robot gives up its pending joint action (taken off the step)


@message("apply_reply")
class ApplyReply(Message):
    """What the skill did to the world."""

    request_id: Id  # the request answered
    ok: bool  # the skill had its effect
    time: Seconds  # simulated time
    completed: bool = False  # the world's state shows the feature's task done
    pending: bool = False  # waiting for partner robots (table S3 counts)
    cause: str = ""  # why not, when not ok
    effects: tuple[str, ...] = ()  # effects that happened
    resource_id: str = ""  # resource instance consumed, if any
