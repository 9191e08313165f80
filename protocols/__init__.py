"""Pure protocol layer: message types, their msgpack codec and the Zenoh key space (no I/O).

from protocols import KeySpace, RobotState, Position, encode, decode, MessageError
"""

from protocols.codec import (
    MSGPACK_ENCODING,
    SCHEMA_VERSION,
    decode,
    decode_plain,
    describe_payload,
    encode,
    to_json,
)
from protocols.keys import CATALOGUE, KeySpace, KeySpaceError, catalogue_markdown
from protocols.messages import (
    AdaptationEvent,
    Dispatch,
    GroupPlan,
    MissionSpec,
    OperatorRequest,
    OperatorResponse,
    PlannedTask,
    Position,
    Progress,
    Subtask,
    SubtaskScheme,
    TaskInstance,
)
from protocols.schema import MESSAGE_TYPES, Message, MessageError, Record
from protocols.telemetry import (
    ActorFailure,
    ActorStatus,
    ErrorReply,
    GroupStatus,
    Heartbeat,
    MemberStatus,
    Observation,
    Ping,
    Pong,
    RobotState,
    StatusQuery,
)

__all__ = [
    "CATALOGUE",
    "MESSAGE_TYPES",
    "MSGPACK_ENCODING",
    "SCHEMA_VERSION",
    "ActorFailure",
    "ActorStatus",
    "AdaptationEvent",
    "Dispatch",
    "ErrorReply",
    "GroupPlan",
    "GroupStatus",
    "Heartbeat",
    "KeySpace",
    "KeySpaceError",
    "MemberStatus",
    "Message",
    "MessageError",
    "MissionSpec",
    "Observation",
    "OperatorRequest",
    "OperatorResponse",
    "Ping",
    "PlannedTask",
    "Pong",
    "Position",
    "Progress",
    "Record",
    "RobotState",
    "StatusQuery",
    "Subtask",
    "SubtaskScheme",
    "TaskInstance",
    "catalogue_markdown",
    "decode",
    "decode_plain",
    "describe_payload",
    "encode",
    "to_json",
]
