"""Edge subtask assignment: scheme choice, robot assignment and scheduling (eqs. 6, 9,
S18-S27), the paper's literal MILP as reference, an independent checker, an exhaustive
oracle and the rolling-horizon dispatcher. See docs/assignment.md.

Solver imports (OR-Tools) happen on first use of `solve` / `solve_literal`.
"""

from __future__ import annotations

from typing import Any

from ltlswarm.planners.assignment.checker import check
from ltlswarm.planners.assignment.instance import (
    Instance,
    InstanceError,
    Result,
    Robot,
    ScheduledSubtask,
    Subtask,
    Unassigned,
    parse_instance,
)
from ltlswarm.planners.assignment.rolling import (
    Decision,
    Recall,
    ResourceMoved,
    RobotFailed,
    RobotJoined,
    RollingDispatcher,
    RollingError,
    SubtaskCompleted,
    SubtaskFailed,
    TaskAdded,
    Tick,
    Withdrawal,
)


def solve(instance: Instance, **options: Any) -> Result:
    """CP-SAT assignment (see cpsat_model.solve for the options)."""
    from ltlswarm.planners.assignment.cpsat_model import solve as cpsat_solve

    return cpsat_solve(instance, **options)


def solve_literal(instance: Instance, **options: Any) -> Result:
    """The paper's literal MILP through SCIP (see milp_literal.solve_literal)."""
    from ltlswarm.planners.assignment.milp_literal import solve_literal as milp_solve

    return milp_solve(instance, **options)


__all__ = [
    "Decision",
    "Instance",
    "InstanceError",
    "Recall",
    "ResourceMoved",
    "Result",
    "Robot",
    "RobotFailed",
    "RobotJoined",
    "RollingDispatcher",
    "RollingError",
    "ScheduledSubtask",
    "Subtask",
    "SubtaskCompleted",
    "SubtaskFailed",
    "TaskAdded",
    "Tick",
    "Unassigned",
    "Withdrawal",
    "check",
    "parse_instance",
    "solve",
    "solve_literal",
]
