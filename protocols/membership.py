"""Membership as a table: who is alive, out of reach, or lost — for the cloud and the edges.

One `Membership` follows a set of members (the cloud: every actor, with the edges' health
also depending on their heartbeats; an edge: its group's robots, whose health depends on
their state samples). Inputs carry the time (simulated seconds); nothing here reads a clock.

A member is **healthy** while its liveliness token is present and, when it must report
(`reports=True`: edges, robots), its last report is at most `stale_after_s` old. The table
of health changes (what `evaluate` decides, from the member's current standing):

| standing now                | healthy | token present, stale, contact due | otherwise (gone) |
|-----------------------------|---------|-----------------------------------|------------------|
| unknown (never healthy)     | joined  | -                                 | -                |
| healthy                     | -       | unreachable (kept healthy)        | lost             |
| unreachable                 | back    | - (until the contact is missed)   | lost             |
| lost                        | back    | -                                 | -                |

A report from an unreachable member is a `contact` (the rendezvous happened).

"Contact due" means the caller's `expected_back(member, now)` says a planned rendezvous
is still to come (a backhaul pass, a robot's return to its base): a silent member with its
token is out of radio range, not failed, until that contact is missed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

Change = Literal["joined", "back", "lost", "unreachable", "contact"]


@dataclass(frozen=True)
class MemberChange:
    """One decision of `Membership.evaluate`."""

    change: Change
    member: str
    role: str
    why: str


@dataclass
class Membership:
    """The health table of a set of members (see the module docstring)."""

    stale_after_s: float  # simulated seconds without a report before a reporter is stale
    reports: Callable[[str], bool] = lambda role: False  # which roles must report
    tokens: set[str] = field(default_factory=set)  # members whose token is present
    roles: dict[str, str] = field(default_factory=dict)  # member -> role
    last_report: dict[str, float] = field(default_factory=dict)  # member -> time
    healthy: dict[str, str] = field(default_factory=dict)  # member -> role, healthy now
    lost: dict[str, str] = field(default_factory=dict)  # member -> role: was healthy, is not
    unreachable: set[str] = field(default_factory=set)  # silent, token present, contact due

    def token(self, member: str, role: str, alive: bool, now: float,
              expected_back: Callable[[str, float], bool]) -> MemberChange | None:
        """A liveliness token appeared or vanished."""
        self.roles[member] = role
        if alive:
            self.tokens.add(member)
        else:
            self.tokens.discard(member)
        return self.evaluate(member, now, expected_back)

    def report(self, member: str, now: float,
               expected_back: Callable[[str, float], bool]) -> MemberChange | None:
        """A report (heartbeat or state sample) of `member` arrived at `now`."""
        self.last_report[member] = now
        was_unreachable = member in self.unreachable
        self.unreachable.discard(member)
        change = self.evaluate(member, now, expected_back)
        if change is None and was_unreachable:
            return MemberChange("contact", member, self.roles.get(member, ""), "heard again")
        return change

    def age(self, member: str, now: float) -> float:
        """Simulated seconds since the member's last report (inf: never)."""
        last = self.last_report.get(member)
        return float("inf") if last is None else max(0.0, now - last)

    def evaluate(self, member: str, now: float,
                 expected_back: Callable[[str, float], bool]) -> MemberChange | None:
        """Re-derive one member's health; the change it makes, if any (see the table)."""
        role = self.roles.get(member)
        if role is None:
            return None
        token = member in self.tokens
        age = self.age(member, now)
        fresh = not self.reports(role) or age <= self.stale_after_s
        if token and fresh:
            self.unreachable.discard(member)
            if member in self.healthy:
                return None
            self.healthy[member] = role
            came_back = self.lost.pop(member, None) is not None
            return MemberChange("back" if came_back else "joined", member, role,
                                "token present and reports fresh")
        if member not in self.healthy:
            return None
        if token and expected_back(member, now):
            if member in self.unreachable:
                return None
            self.unreachable.add(member)
            return MemberChange("unreachable", member, role, f"no report for {age:.1f} s")
        self.unreachable.discard(member)
        del self.healthy[member]
        self.lost[member] = role
        why = "liveliness token vanished" if not token else f"no report for {age:.1f} s"
        return MemberChange("lost", member, role, why)

    def stale_check(self, now: float,
                    expected_back: Callable[[str, float], bool]) -> list[MemberChange]:
        """Re-evaluate every healthy reporter (periodically): who went silent."""
        changes = []
        for member in sorted(self.healthy):
            if self.reports(self.healthy[member]):
                change = self.evaluate(member, now, expected_back)
                if change is not None:
                    changes.append(change)
        return changes
