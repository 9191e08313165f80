"""The task lifecycle table (protocols.lifecycle): total, and right on hand-checked cases."""

from __future__ import annotations

import pytest

from ltlswarm.protocols.lifecycle import ACTS, REPORTS, Act, act_on
from ltlswarm.protocols.records import TASK_STATES


def test_the_table_is_total() -> None:
    """Every (state, report, holder or not) has an act; nothing else is in the table."""
    assert len(ACTS) == len(TASK_STATES) * len(REPORTS) * 2
    with pytest.raises(KeyError):
        act_on("lost", "completed", True)
    with pytest.raises(KeyError):
        act_on("allocated", "exploded", True)


@pytest.mark.parametrize(("state", "report", "holder", "act"), [
    ("allocated", "assigned", True, Act.SCHEDULE),
    ("scheduled", "generating", True, Act.SCHEDULE),
    ("executing", "scheduled", True, Act.IGNORE),  # a late planning word keeps the start
    ("scheduled", "running", True, Act.START),
    ("allocated", "running", False, Act.IGNORE),  # from a group that gave it away
    ("executing", "completed", True, Act.COMPLETE),
    ("executing", "completed", False, Act.COMPLETE),  # completions always count
    ("cancelled", "completed", True, Act.COMPLETE),  # the world did it after all
    ("failed", "completed", False, Act.COMPLETE),
    ("completed", "completed", True, Act.IGNORE),  # a duplicate
    ("executing", "failed", True, Act.DROP),
    ("allocated", "cancelled", True, Act.DROP),
    ("cancelled", "cancelled", True, Act.IGNORE),  # the echo of the cloud's withdrawal
    ("scheduled", "escalated", True, Act.ESCALATE),
    ("scheduled", "escalated", False, Act.IGNORE),
    ("completed", "running", True, Act.IGNORE),
    ("found", "assigned", True, Act.SCHEDULE),
])
def test_hand_checked_cells(state: str, report: str, holder: bool, act: Act) -> None:
    """The cells a reader checks by hand against the docstring's table."""
    assert act_on(state, report, holder) is act


def test_final_states_absorb_everything_but_a_first_completion() -> None:
    """A failed or cancelled task reacts only to a completion; a completed one to nothing."""
    for state in ("failed", "cancelled", "completed"):
        for report in REPORTS:
            for holder in (True, False):
                expected = (Act.COMPLETE if report == "completed" and state != "completed"
                            else Act.IGNORE)
                assert act_on(state, report, holder) is expected
