"""The whole Zenoh key space of ltlswarm, in one place.

Every key starts with `ltlswarm/<deployment>/`, so two deployments never hear each other.
`KeySpace(deployment)` builds concrete keys and key expressions; `CATALOGUE` lists every
key family with its message type, publisher and subscribers (the README table is made
from it, and a test keeps the two in step). Ids that go into keys must be valid `Id`s
(letters, digits, `_ . : -`), so no id can inject `/`, `*` or `$` into a key.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

ROOT = "ltlswarm"
ROLES = ("cloud", "edge", "robot", "operator", "world", "tool")  # roles in alive/<role>/<id>
_CHUNK = re.compile(r"^[A-Za-z0-9_.:\-]{1,128}$")


class KeySpaceError(ValueError):
    """A key or key chunk that is not part of our key space."""


def check_chunk(value: str, what: str = "id") -> str:
    """Return `value` if it is safe as one key chunk, else raise KeySpaceError."""
    if not isinstance(value, str) or not _CHUNK.match(value):
        raise KeySpaceError(f"{what} {value!r} is not a valid key chunk (letters, digits, _ . : -)")
    return value


@dataclass(frozen=True)
class KeyDoc:
    """One key family of the catalogue."""

    pattern: str  # key with <placeholders>, relative to ltlswarm/<deployment>/
    message: str  # message type(s) carried
    publisher: str  # who puts
    subscribers: str  # who listens or queries


CATALOGUE: tuple[KeyDoc, ...] = (
    KeyDoc("cloud/missions", "MissionSpec", "operator", "cloud"),
    KeyDoc("cloud/tasks", "TaskInstance", "edge", "cloud, edges, recorder"),
    KeyDoc("group/<group>/plan", "GroupPlan", "cloud", "edge, recorder"),
    KeyDoc("group/<group>/status", "GroupStatus (1 Hz)", "edge", "cloud"),
    KeyDoc("group/<group>/schemes", "SubtaskScheme", "nobody yet (reserved)", "-"),
    KeyDoc("group/<group>/dispatch/<robot>", "Dispatch, DispatchCancel", "edge",
           "robot, recorder"),
    KeyDoc("group/<group>/task_status", "TaskStatus", "edge, cloud",
           "cloud, edges, recorder"),
    KeyDoc("group/<group>/resources", "ResourceReport", "edge", "cloud, other edges"),
    KeyDoc("cloud/mission_status", "MissionStatus", "cloud", "operator, recorder"),
    KeyDoc("cloud/trace", "TraceEvent", "cloud", "recorder"),
    KeyDoc("metrics/<actor>", "ModuleTiming", "any actor", "recorder"),
    KeyDoc("robot/<robot>/state", "RobotState (4 Hz)", "robot", "edge, recorder"),
    KeyDoc("robot/<robot>/observation", "Observation", "robot", "edge"),
    KeyDoc("robot/<robot>/progress", "Progress", "robot", "edge, recorder"),
    KeyDoc(
        "events/<kind>",
        "AdaptationEvent, ActorFailure",
        "cloud, edge, supervisor",
        "recorder, watchers",
    ),
    KeyDoc("operator/<group>/requests", "OperatorRequest", "edge, cloud", "operator"),
    KeyDoc("operator/<group>/responses", "OperatorResponse", "operator",
           "edge, cloud, recorder"),
    KeyDoc("heartbeat/<role>/<id>", "Heartbeat (1 Hz)", "cloud, edge",
           "cloud (edges), robots (their edge)"),
    KeyDoc(
        "alive/<role>/<id>",
        "liveliness token (no payload)",
        "every actor",
        "cloud (all), edge (robots)",
    ),
    KeyDoc(
        "rpc/<actor>",
        "queryable: any request -> reply (StatusQuery -> ActorStatus, Ping -> Pong)",
        "every actor",
        "any",
    ),
    KeyDoc("query/robot/<robot>/state", "queryable: latest RobotState", "edge of the robot", "any"),
    KeyDoc(
        "ack/<actor>",
        "DeliveryAck (reliable puts carry a DeliveryTag attachment)",
        "receiver of a reliable message",
        "its sender",
    ),
)


@dataclass(frozen=True)
class KeySpace:
    """Keys of one deployment: `KeySpace("demo").robot_state("robot-1")`."""

    deployment: str = "default"

    def __post_init__(self) -> None:
        check_chunk(self.deployment, "deployment")

    @property
    def prefix(self) -> str:
        """`ltlswarm/<deployment>`."""
        return f"{ROOT}/{self.deployment}"

    @property
    def everything(self) -> str:
        """Key expression matching all keys of this deployment."""
        return f"{self.prefix}/**"

    def _key(self, *chunks: str) -> str:
        return "/".join((self.prefix, *chunks))

    # cloud
    def missions(self) -> str:
        """Operators put MissionSpec here; the cloud subscribes."""
        return self._key("cloud", "missions")

    def tasks(self) -> str:
        """Edges put TaskInstance here; the cloud subscribes."""
        return self._key("cloud", "tasks")

    # groups (edges)
    def group_plan(self, group: str) -> str:
        """The cloud puts GroupPlan for one group."""
        return self._key("group", check_chunk(group, "group"), "plan")

    def group_status(self, group: str = "*") -> str:
        """An edge puts GroupStatus; `group_status()` matches every group."""
        return self._key("group", _chunk_or_star(group, "group"), "status")

    def group_schemes(self, group: str) -> str:
        """An edge puts SubtaskScheme candidates for its tasks."""
        return self._key("group", check_chunk(group, "group"), "schemes")

    def dispatch(self, group: str, robot: str = "*") -> str:
        """An edge puts Dispatch for one robot; `dispatch(g)` matches all robots of g."""
        return self._key(
            "group", check_chunk(group, "group"), "dispatch", _chunk_or_star(robot, "robot")
        )

    def dispatch_to(self, robot: str) -> str:
        """Key expression a robot subscribes to: its dispatch from any group."""
        return self._key("group", "*", "dispatch", check_chunk(robot, "robot"))

    def task_status(self, group: str = "*") -> str:
        """An edge puts TaskStatus; `task_status()` matches every group."""
        return self._key("group", _chunk_or_star(group, "group"), "task_status")

    def resources(self, group: str = "*") -> str:
        """An edge puts ResourceReport; `resources()` matches every group."""
        return self._key("group", _chunk_or_star(group, "group"), "resources")

    def mission_status(self) -> str:
        """The cloud puts MissionStatus after each monitor step."""
        return self._key("cloud", "mission_status")

    def trace(self) -> str:
        """The cloud puts each event of the global trace the missions are judged on."""
        return self._key("cloud", "trace")

    def metrics(self, actor: str = "*") -> str:
        """An actor puts ModuleTiming per module invocation; `metrics()` matches all."""
        return self._key("metrics", _chunk_or_star(actor, "actor"))

    # robots
    def robot_state(self, robot: str = "*") -> str:
        """A robot puts RobotState at its state rate; `robot_state()` matches every robot."""
        return self._key("robot", _chunk_or_star(robot, "robot"), "state")

    def robot_observation(self, robot: str = "*") -> str:
        """A robot puts Observation when it perceives a feature."""
        return self._key("robot", _chunk_or_star(robot, "robot"), "observation")

    def robot_progress(self, robot: str = "*") -> str:
        """A robot puts Progress on its subtasks."""
        return self._key("robot", _chunk_or_star(robot, "robot"), "progress")

    # events, operator, heartbeats
    def event(self, kind: str = "*") -> str:
        """AdaptationEvent/ActorFailure of one kind; `event()` matches all kinds."""
        return self._key("events", _chunk_or_star(kind, "event kind"))

    def operator_requests(self, group: str = "*") -> str:
        """Requests for the operator console of one group."""
        return self._key("operator", _chunk_or_star(group, "group"), "requests")

    def operator_responses(self, group: str = "*") -> str:
        """The operator's answers for one group."""
        return self._key("operator", _chunk_or_star(group, "group"), "responses")

    def heartbeat(self, role: str = "*", actor: str = "*") -> str:
        """Heartbeat of one actor (or a pattern)."""
        return self._key("heartbeat", _chunk_or_star(role, "role"), _chunk_or_star(actor, "id"))

    # liveliness and queryables
    def alive(self, role: str = "*", actor: str = "*") -> str:
        """Liveliness token of one actor; `alive()` matches every actor."""
        return self._key("alive", _chunk_or_star(role, "role"), _chunk_or_star(actor, "id"))

    def rpc(self, actor: str) -> str:
        """Queryable of one actor for request/reply."""
        return self._key("rpc", check_chunk(actor, "actor"))

    def ack(self, actor: str) -> str:
        """Acknowledgements of reliable messages sent by `actor` (protocols.rendezvous)."""
        return self._key("ack", check_chunk(actor, "actor"))

    def robot_state_query(self, robot: str = "*") -> str:
        """Queryable (served by the robot's edge) answering the latest RobotState."""
        return self._key("query", "robot", _chunk_or_star(robot, "robot"), "state")

    # parsing
    def chunks(self, key: str) -> list[str]:
        """The chunks of `key` after the deployment prefix; KeySpaceError if not ours."""
        head = self.prefix + "/"
        if not key.startswith(head):
            raise KeySpaceError(f"{key!r} is not under {head!r}")
        return key[len(head) :].split("/")

    def parse_alive(self, key: str) -> tuple[str, str]:
        """`(role, id)` of a liveliness key."""
        parts = self.chunks(key)
        if len(parts) != 3 or parts[0] != "alive" or parts[1] not in ROLES:
            raise KeySpaceError(f"{key!r} is not a liveliness key of a known role")
        return check_chunk(parts[1], "role"), check_chunk(parts[2], "id")

    def robot_of(self, key: str) -> str:
        """The robot id inside a `robot/<id>/...`, `query/robot/<id>/...` or dispatch key."""
        parts = self.chunks(key)
        if len(parts) >= 3 and parts[0] == "robot":
            return check_chunk(parts[1], "robot")
        if len(parts) >= 4 and parts[:2] == ["query", "robot"]:
            return check_chunk(parts[2], "robot")
        if len(parts) == 4 and parts[0] == "group" and parts[2] == "dispatch":
            return check_chunk(parts[3], "robot")
        raise KeySpaceError(f"{key!r} names no robot")


def _chunk_or_star(value: str, what: str) -> str:
    return value if value in ("*", "**") else check_chunk(value, what)


def catalogue_markdown(deployment: str = "<deployment>") -> str:
    """The key table for the README (Markdown)."""
    lines = [
        f"All keys start with `{ROOT}/{deployment}/`.",
        "",
        "| key | carries | put by | read by |",
        "|---|---|---|---|",
    ]
    lines += [
        f"| `{doc.pattern}` | {doc.message} | {doc.publisher} | {doc.subscribers} |"
        for doc in CATALOGUE
    ]
    return "\n".join(lines)
