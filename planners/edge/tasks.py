"""What the edge knows about one task of its group's plan (`EdgeTask`)."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Any

FINAL_STATES = ("completed", "failed", "escalated", "cancelled")


@dataclass
class EdgeTask:
    """One task of this group's plan: instance facts, precedence, schemes, failures."""

    task_id: str
    task_type: str
    proposition: str
    position: tuple[float, float]
    after: tuple[str, ...] = ()
    after_end: tuple[str, ...] = ()  # of `after`, those that must have ended first
    pre_held: tuple[str, ...] = ()  # tasks found meanwhile it waits for (`plans.on_instance`)
    blocks: int = 0  # open tasks waiting for this one (the cloud's plan): its priority
    tried: tuple[str, ...] = ()  # groups that gave it up before (the cloud's plan)
    state: str = "assigned"
    schemes: list[Any] = field(default_factory=list)  # ranked, validated
    scheme_index: int = -1  # the scheme in the dispatcher (index into schemes)
    scheme_ids: list[str] = field(default_factory=list)  # dispatcher scheme ids used
    unavailable: set[str] = field(default_factory=set)  # resources searched for in vain
    failures: Counter[str] = field(default_factory=Counter)  # subtask id -> failed attempts
    released: bool = False  # precedence satisfied and generation started
    staged: bool = False  # generated while waiting: only its observing prefix may run
    generation_round: int = 0
    # every subtask handed to the dispatcher: id -> (skill, resource, kind)
    steps: dict[str, tuple[str, str | None, str]] = field(default_factory=dict)

    @property
    def priority(self) -> float:
        """Weight of its subtasks in the assignment: 1, plus 1 per task waiting for it."""
        return 1.0 + max(0, self.blocks)

    @property
    def open(self) -> bool:
        """Still the group's to do."""
        return self.state not in FINAL_STATES
