"""The incremental API of `Allocator`: online changes that keep the current plans.

Every change records the incumbent's trace and those of the best open nodes (as task and
group ids), applies the change to the instance, rebuilds the tree (`Allocator._rebuild`)
and replays the recorded traces minus whatever was removed, stopping a replay where a
letter is no longer allowed (a new mission would be violated). The next `solve` dives from
the deepest replayed node first, so a feasible plan is back after one dive.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from ltlswarm.planners.allocation.frontier import Frontier, Node
from ltlswarm.planners.allocation.instance import (
    Group,
    Mission,
    Task,
    group_from_data,
    mission_from_data,
    task_from_data,
)

if TYPE_CHECKING:
    from ltlswarm.planners.allocation.missions import (
        MissionAutomatonSet,
        MissionError,
        SyncConstraints,
    )

SEEDS_KEPT = 64
"""Open nodes (besides the incumbent) carried over by an incremental change."""


class IncrementalMixin:
    """add_/remove_ missions, tasks and groups (mixed into Allocator)."""

    missions: list[Mission]
    tasks: list[Task]
    groups: list[Group]
    incumbent: Node | None
    root: Node
    _full: int
    _capable: list[list[int]]
    _seed_nodes: list[Node]
    _posets: dict[str, SyncConstraints]
    _errors: dict[str, MissionError]
    _compiled: dict[str, MissionAutomatonSet]
    frontier: Frontier

    if TYPE_CHECKING:  # provided by Allocator
        def _rebuild(self, seeds: list[list[tuple[str, str]]]) -> None: ...

        def _compile(self, mission: Mission) -> None: ...

        def child(self, node: Node, t: int, g: int, ok: Any = None) -> Node | None: ...

        def _admit(self, node: Node) -> bool: ...

    def add_mission(self, mission: Mission | Mapping[str, Any]) -> None:
        """Activate a mission (its reachable-state set joins every node)."""
        if isinstance(mission, Mapping):
            mission = mission_from_data(mission)
        if any(m.id == mission.id for m in self.missions):
            raise ValueError(f"mission {mission.id!r} already exists")
        seeds = self._seeds()
        self.missions.append(mission)
        self._posets.pop(mission.id, None)
        self._errors.pop(mission.id, None)
        self._compile(mission)
        self._rebuild(seeds)

    def remove_mission(self, mission_id: str) -> None:
        """Deactivate a mission (KeyError if unknown)."""
        if not any(m.id == mission_id for m in self.missions):
            raise KeyError(f"unknown mission {mission_id!r}")
        self.missions = [m for m in self.missions if m.id != mission_id]
        self._rebuild(self._seeds())

    def add_task(self, task: Task | Mapping[str, Any]) -> None:
        """A new task instance (the current plans are kept; it is appended somewhere)."""
        if isinstance(task, Mapping):
            task = task_from_data(task)
        if any(t.id == task.id for t in self.tasks):
            raise ValueError(f"task {task.id!r} already exists")
        seeds = self._seeds()
        self.tasks.append(task)
        self._rebuild(seeds)

    def remove_task(self, task_id: str) -> None:
        """Drop a task instance (done elsewhere or cancelled)."""
        self._index_of(self.tasks, task_id, "task")
        seeds = [[s for s in seed if s[0] != task_id] for seed in self._seeds()]
        self.tasks = [t for t in self.tasks if t.id != task_id]
        self._rebuild(seeds)

    def add_group(self, group: Group | Mapping[str, Any]) -> None:
        """A new robot group becomes available."""
        if isinstance(group, Mapping):
            group = group_from_data(group)
        if any(g.id == group.id for g in self.groups):
            raise ValueError(f"group {group.id!r} already exists")
        seeds = self._seeds()
        self.groups.append(group)
        self._rebuild(seeds)

    def remove_group(self, group_id: str) -> None:
        """A group is lost: its tasks return to the pool, the other plans are kept."""
        self._index_of(self.groups, group_id, "group")
        seeds = [[s for s in seed if s[1] != group_id] for seed in self._seeds()]
        self.groups = [g for g in self.groups if g.id != group_id]
        self._rebuild(seeds)

    @staticmethod
    def _index_of(items: Sequence[Task | Group], item_id: str, kind: str) -> int:
        for index, item in enumerate(items):
            if item.id == item_id:
                return index
        raise KeyError(f"unknown {kind} {item_id!r}")

    def _seeds(self) -> list[list[tuple[str, str]]]:
        nodes = ([self.incumbent] if self.incumbent is not None else []) + self.frontier.best(
            SEEDS_KEPT)
        return [[(self.tasks[t].id, self.groups[g].id) for t, g in node.steps()]
                for node in nodes]

    def _replay(self, seed: list[tuple[str, str]]) -> None:
        task_index = {t.id: i for i, t in enumerate(self.tasks)}
        group_index = {g.id: i for i, g in enumerate(self.groups)}
        node = self.root
        for task_id, group_id in seed:
            t, g = task_index.get(task_id), group_index.get(group_id)
            if t is None or g is None or node.mask >> t & 1 or g not in self._capable[t]:
                continue
            child = self.child(node, t, g)
            if child is None:
                break
            node = child
        if node is not self.root:
            self._seed_nodes.append(node)
            self._admit(node)

    def _deepest_seed(self) -> Node:
        live = [n for n in self._seed_nodes if n.alive and n.mask != self._full]
        return max(live, key=lambda n: n.depth, default=self.root)

