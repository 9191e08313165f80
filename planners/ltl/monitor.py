"""Online monitoring of a mission from completed tasks (eqs. S28–S29).

`Monitor(mission).record(x)` feeds one letter — a proposition name means the letter
{name}, per the shared completed-task trace semantics — and reports `MonitorStatus`:
`violated` (no continuation can satisfy the mission; raised at once), `satisfied`
(every automaton can sit on an accepting cycle now, distance 0) or `pending` with the
remaining distance to acceptance (sum over the mission's automata).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Literal

from ltlswarm.planners.ltl.mission import MissionAutomata, MissionState, as_letter

Status = Literal["satisfied", "pending", "violated"]


@dataclass(frozen=True, slots=True)
class MonitorStatus:
    """Where the mission stands after the letters recorded so far."""

    status: Status
    distance: float


class Monitor:
    """Tracks one mission's reachable states as completed-task letters arrive."""

    def __init__(self, mission: MissionAutomata) -> None:
        self.mission = mission
        self.state: MissionState = mission.initial()
        self.history: list[frozenset[str]] = []

    def status(self) -> MonitorStatus:
        """The status for the letters recorded so far."""
        if self.mission.is_violated(self.state):
            return MonitorStatus("violated", float("inf"))
        if self.mission.is_satisfied(self.state):
            return MonitorStatus("satisfied", 0.0)
        return MonitorStatus("pending", self.mission.distance(self.state))

    def record(self, letter_or_proposition: str | Iterable[str]) -> MonitorStatus:
        """Feed one letter (or the letter {proposition}) and report the new status."""
        letter = as_letter(letter_or_proposition)
        self.history.append(letter)
        self.state = self.mission.advance(self.state, letter)
        return self.status()
