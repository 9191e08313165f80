"""What the rolling-horizon dispatcher takes in and gives out (pure data, no logic).

Events (`Event`), each carrying its time, go into `RollingDispatcher.update`; it answers
with decisions: `ScheduledSubtask` (send this subtask to these robots now; the same type
the solvers schedule with) and `Recall` (take a dispatched subtask back). A task the
caller gives up on is withdrawn with `RollingDispatcher.withdraw_task`, which answers a
`Withdrawal`. Anything malformed or out of place raises `RollingError`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ltlswarm.planners.assignment.instance import ScheduledSubtask


@dataclass(frozen=True)
class TaskAdded:
    """New subtasks (a new task with its schemes, as instance JSON objects). `held` names
    some of them to keep out of planning until `RollingDispatcher.release_held`."""

    time: float
    subtasks: tuple[dict[str, Any], ...]
    held: tuple[str, ...] = ()


@dataclass(frozen=True)
class SubtaskCompleted:
    """A dispatched subtask finished (all its robots)."""

    time: float
    subtask: str


@dataclass(frozen=True)
class SubtaskFailed:
    """`retry`: run it again (any robots); otherwise abandon it and its scheme."""

    time: float
    subtask: str
    retry: bool = True


@dataclass(frozen=True)
class RobotFailed:
    """A robot is gone: its running subtask is planned anew without it."""

    time: float
    robot: str


@dataclass(frozen=True)
class RobotJoined:
    """A robot joins the group, or reports a new position (same id)."""

    time: float
    robot: dict[str, Any]


@dataclass(frozen=True)
class ResourceMoved:
    """A (closer) resource was found: these subtasks now happen at `location`."""

    time: float
    subtasks: tuple[str, ...]
    location: tuple[float, float]


@dataclass(frozen=True)
class Tick:
    """Re-plan without any change (e.g. periodically)."""

    time: float


Event = (TaskAdded | SubtaskCompleted | SubtaskFailed | RobotFailed | RobotJoined
         | ResourceMoved | Tick)


@dataclass(frozen=True)
class Recall:
    """Withdraw `subtask` from `robots`: a predecessor must run again, so its plan is void."""

    subtask: str
    robots: tuple[str, ...]


Decision = ScheduledSubtask | Recall
"""What `update` returns: recalls first, then the subtasks to dispatch now."""


@dataclass(frozen=True)
class Withdrawal:
    """What `withdraw_task` did: nothing more of `task` known so far is dispatched."""

    time: float
    """The dispatcher's time: the `time` given, else that of its latest event."""
    task: str
    reason: str
    abandoned: tuple[str, ...]
    """Its subtasks that were pending and are now abandoned (never to be sent)."""
    running: tuple[str, ...]
    """Its subtasks already dispatched: left to their robots (their reports still count)."""


class RollingError(ValueError):
    """An event names an unknown subtask, robot or task, or is out of place; or a bad setting."""
