"""Cloud task allocation: multiple-automaton-guided tree search over robot groups.

Public API (see docs/allocation.md and the README section "allocation"):
- `Allocator(instance).solve(budget=..., max_expansions=...) -> AllocationResult`, with the
  incremental `add_mission`, `remove_mission`, `add_task`, `remove_task`, `add_group`,
  `remove_group` and `best()`;
- `Instance`, `Mission`, `Task`, `Group`, `Options`, `load_instance`, `instance_from_data`,
  `InstanceError`;
- `AllocationResult`, `GroupPlan`, `Explanation`, `SearchStats`;
- `plan_problems` (independent plan check with the LTL monitor), `greedy_allocation`
  (baseline), `exhaustive_optimum` (oracle for small instances).
"""

from ltlswarm.planners.allocation.exhaustive import exhaustive_optimum
from ltlswarm.planners.allocation.greedy import greedy_allocation
from ltlswarm.planners.allocation.instance import (
    Group,
    Instance,
    InstanceError,
    Mission,
    Options,
    Task,
    instance_from_data,
    load_instance,
)
from ltlswarm.planners.allocation.result import (
    AllocationResult,
    Explanation,
    GroupPlan,
    SearchStats,
)
from ltlswarm.planners.allocation.search import Allocator
from ltlswarm.planners.allocation.verify import plan_problems

__all__ = [
    "AllocationResult",
    "Allocator",
    "Explanation",
    "Group",
    "GroupPlan",
    "Instance",
    "InstanceError",
    "Mission",
    "Options",
    "SearchStats",
    "Task",
    "exhaustive_optimum",
    "greedy_allocation",
    "instance_from_data",
    "load_instance",
    "plan_problems",
]
