"""Telemetry and runtime messages: robot state, observations, heartbeats, group status, failures.

Robots publish `RobotState` at the roster's state rate (4 Hz in the missions) and
`Observation` when they see a feature; edges aggregate their group into `GroupStatus`; every
actor may send `Heartbeat`; the supervisor reports `ActorFailure`;
`StatusQuery`/`ActorStatus` and `Ping`/`Pong` are request/reply pairs (status look-ups and
round-trip probes). Times are simulated-clock seconds.
"""

from __future__ import annotations

from dataclasses import field
from typing import Annotated, ClassVar, Literal

from ltlswarm.protocols.messages import Position
from ltlswarm.protocols.schema import (
    Fraction,
    Id,
    Message,
    Probability,
    Range,
    Record,
    Seconds,
    message,
    record,
)

NonNegative = Annotated[float, Range(0.0, None)]

Role = Literal["cloud", "edge", "robot", "operator", "world", "tool"]
RobotMode = Literal["idle", "moving", "working", "failed", "offline"]
FeatureKind = Literal["task", "resource", "obstacle"]


@message("robot_state")
class RobotState(Message):
    """A robot's pose and condition, published at the roster's state rate."""

    DROPPABLE: ClassVar[bool] = True  # superseded by the next sample

    robot_id: Id  # the robot
    group_id: Id  # its group (edge)
    robot_type: Id  # the domain's robot type
    position: Position  # where it is
    time: Seconds  # simulated time of the sample
    heading: float = 0.0  # yaw, radians, east = 0, counter-clockwise
    speed: NonNegative = 0.0  # ground speed, m/s
    battery: Fraction = 1.0  # remaining charge
    mode: RobotMode = "idle"  # what it is doing
    current_subtask: str = ""  # subtask id being executed, "" if none
    seq: int = 0  # sample counter, to spot gaps


@message("observation")
class Observation(Message):
    """A feature a robot perceived: a task (fire, casualty, ...) or a resource."""

    observation_id: Id  # unique id
    robot_id: Id  # observer
    feature_type: str  # e.g. "gas_fire", "water_source"
    kind: FeatureKind  # task, resource or obstacle
    position: Position  # where it is
    time: Seconds  # simulated time seen
    confidence: Probability = 1.0  # detector confidence
    attributes: dict[str, str] = field(default_factory=dict)  # e.g. temperature="high"


@message("heartbeat")
class Heartbeat(Message):
    """A periodic sign of life with the sender's sequence number."""

    DROPPABLE: ClassVar[bool] = True  # superseded by the next sample

    actor_id: Id  # sender
    role: Role  # its role
    time: Seconds  # simulated time
    seq: int = 0  # increases by one each beat


@record
class MemberStatus(Record):
    """One robot as its edge sees it."""

    robot_id: Id  # the robot
    alive: bool  # liveliness token present
    last_seen: Seconds  # simulated time of its last state sample (0 if never)
    mode: RobotMode = "offline"  # mode from its last state sample
    position: Position | None = None  # position from its last state sample
    samples: int = 0  # state samples received since the edge started
    free_at: Seconds | None = None  # when its dispatched and planned work ends (None: unknown)


@message("group_status")
class GroupStatus(Message):
    """An edge's aggregate of its group, published about once a second."""

    DROPPABLE: ClassVar[bool] = True  # superseded by the next sample

    group_id: Id  # the group
    edge_id: Id  # the edge reporting
    time: Seconds  # simulated time
    members: tuple[MemberStatus, ...]  # every configured robot, alive or not

    @property
    def alive_count(self) -> int:
        """How many members are alive."""
        return sum(1 for member in self.members if member.alive)


@message("actor_failure")
class ActorFailure(Message):
    """The supervisor reports that an actor failed, and whether it restarts it."""

    actor_id: Id  # the actor that failed
    error: str  # exception type and message
    time: Seconds  # simulated time
    restarts: int  # restarts within the current window, this one included
    gave_up: bool  # True when the restart budget is spent and the actor stays down


@message("status_query")
class StatusQuery(Message):
    """Ask an actor for its status (answered with ActorStatus)."""

    asker: Id = "tool"  # who asks
    time: Seconds = 0.0  # simulated time


@message("actor_status")
class ActorStatus(Message):
    """An actor's own view: role, counters and what it knows about others."""

    actor_id: Id  # the actor
    role: Role  # its role
    time: Seconds  # simulated time
    received: int  # messages accepted
    sent: int  # messages published or replied
    rejected: dict[str, int] = field(default_factory=dict)  # rejected payloads by reason
    alive: tuple[str, ...] = ()  # ids it currently believes alive (cloud/edge)
    detail: dict[str, str] = field(default_factory=dict)  # role-specific facts


@message("ping")
class Ping(Message):
    """A round-trip probe (answered with Pong carrying the same nonce)."""

    nonce: int  # echoed back
    sent_at: float = 0.0  # sender's clock, seconds
    payload: str = ""  # padding, to measure size effects


@message("pong")
class Pong(Message):
    """The answer to a Ping."""

    nonce: int  # the Ping's nonce
    sent_at: float = 0.0  # the Ping's sent_at, echoed
    responder: str = ""  # who answered


@message("error_reply")
class ErrorReply(Message):
    """A request could not be served: why."""

    code: Id  # short code, e.g. "unsupported", "handler_failed", "timeout"
    message: str  # explanation
