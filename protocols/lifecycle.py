"""The task lifecycle as a table: what the cloud does with an edge's report on a task.

A task the cloud knows is in one of `TASK_STATES` (`protocols.records`): found (waiting
for a batch or the operator's verdict on its type), allocated (in a group's plan),
scheduled (its edge generates or schedules it), executing (its edge dispatched it),
completed, failed, cancelled (the last three final). Edges report `REPORTS`
(`TaskStatus.state`). `ACTS[(state, report, from_holder)]` — `from_holder`: the report
comes from the group that holds the task now — is what the cloud does:

| report                 | open, from its holder | from another group | final              |
|------------------------|-----------------------|--------------------|--------------------|
| assigned, generating,  | schedule (executing:  | ignore (stale)     | ignore             |
| scheduled              | ignore)               |                    |                    |
| running                | start (precedence)    | ignore             | ignore             |
| completed              | complete (monitor)    | complete           | complete, unless   |
|                        |                       |                    | completed already  |
| failed, cancelled      | drop (mission revised)| ignore             | ignore             |
| escalated              | escalate (elsewhere)  | ignore             | ignore             |

A completion always counts, from whoever reports it and even for a task the cloud gave up:
the world did it (the monitor reads the letter; a second completion is a duplicate).
`ROWS` is that table cell by cell; `ACTS` spells it out for every state, and
`tests/test_lifecycle.py` checks it is total and replays hand-checked report sequences.
"""

from __future__ import annotations

import enum
import itertools
from collections.abc import Mapping

from ltlswarm.protocols.records import TASK_STATES

REPORTS = ("assigned", "generating", "scheduled", "running", "completed", "failed",
           "escalated", "cancelled")
FINAL = frozenset({"completed", "failed", "cancelled"})


class Act(enum.StrEnum):
    """What the cloud does with one report."""

    IGNORE = "ignore"  # a duplicate, a stale report, the echo of its own withdrawal
    SCHEDULE = "schedule"  # the edge works on it: state scheduled
    START = "start"  # the edge dispatched it: state executing, check its precedence
    COMPLETE = "complete"  # advance the missions that read it
    DROP = "drop"  # it will not complete: leaves its batch mission
    ESCALATE = "escalate"  # its group cannot do it: another group, or failed


# report -> (open task from its holder, open task from another group, failed or cancelled
# task, completed task): the table of the module docstring, cell by cell
ROWS: Mapping[str, tuple[Act, Act, Act, Act]] = {
    "assigned": (Act.SCHEDULE, Act.IGNORE, Act.IGNORE, Act.IGNORE),
    "generating": (Act.SCHEDULE, Act.IGNORE, Act.IGNORE, Act.IGNORE),
    "scheduled": (Act.SCHEDULE, Act.IGNORE, Act.IGNORE, Act.IGNORE),
    "running": (Act.START, Act.IGNORE, Act.IGNORE, Act.IGNORE),
    "completed": (Act.COMPLETE, Act.COMPLETE, Act.COMPLETE, Act.IGNORE),
    "failed": (Act.DROP, Act.IGNORE, Act.IGNORE, Act.IGNORE),
    "cancelled": (Act.DROP, Act.IGNORE, Act.IGNORE, Act.IGNORE),
    "escalated": (Act.ESCALATE, Act.IGNORE, Act.IGNORE, Act.IGNORE),
}
SCHEDULING = frozenset({"assigned", "generating", "scheduled"})


def _cell(state: str, report: str, from_holder: bool) -> Act:
    holder, other, given_up, done = ROWS[report]
    if state == "completed":
        return done
    if state in FINAL:
        return given_up
    if not from_holder:
        return other
    if state == "executing" and report in SCHEDULING:
        return Act.IGNORE  # a late word of planning does not undo the start
    return holder


ACTS: Mapping[tuple[str, str, bool], Act] = {
    (state, report, holder): _cell(state, report, holder)
    for state, report, holder in itertools.product(TASK_STATES, REPORTS, (True, False))
}


def act_on(state: str, report: str, from_holder: bool) -> Act:
    """The cloud's act for a report (KeyError for a state or report not in the table)."""
    return ACTS[(state, report, from_holder)]
