"""Policy helpers of the mission edge (a mixin of `MissionEdge`; no state of its own).

- load balancing: `overload(task)` (a scarce skill queued too deep here while another
  group is lighter), `_holders`, `_load` (from every group's task_status);
- resources: `_blocked(task)` (searched in vain and known nowhere usable),
  `open_schemes(task)` (scheme ids still open in the dispatcher), `_waiting_on`;
- robots: `_robot_json` (the dispatcher's view of a member: reserved skills, position),
  `_refresh_positions` (idle robots where their last state says), `_missing_skills`;
- look-ups from a dispatcher subtask id back to the scheme step (`_step_of`, ...).
"""

from __future__ import annotations

import math
from typing import Any

from actors.edge_parts import EdgeTask
from actors.scheme_to_subtasks import offered_skills

# dispatch policy: robot types offered only the skills nobody else has (see offered_skills)
RESERVED = {"dog": ("rescue", "fixing", "operation")}
OVERLOAD = 2.0  # queued tasks per holder of a scarce skill before handing work to others
FINAL_STATES = ("completed", "failed", "escalated", "cancelled")


class EdgePolicy:
    """Mixed into `MissionEdge` (uses its attributes: domain, config, dispatcher, tasks,
    instances, task_groups, healthy, latest, analyzer, robot_types, reserved_skills)."""

    domain: Any
    config: Any
    dispatcher: Any
    tasks: dict[str, EdgeTask]
    instances: dict[str, Any]
    task_groups: dict[str, tuple[str, str]]
    healthy: set[str]
    latest: dict[str, Any]
    analyzer: Any
    robot_types: dict[str, str]
    reserved_skills: dict[str, tuple[str, ...]]
    lost: set[str]
    group: str
    control_radius_m: float

    def group_profile(self) -> Any:
        raise NotImplementedError

    def overload(self, task: EdgeTask) -> str:
        """Why this group should hand `task` to another: a skill it needs is held by few
        robots here, queued by at least `OVERLOAD` tasks per holder, and some other group
        with that skill is at least two tasks per holder lighter; else ""."""
        needed = [s for s, _ in self.domain.feature_types[task.task_type].required_skills]
        for skill in needed:
            mine = self._load(self.group, skill, exclude=task.task_id) + 1
            holders = self._holders(self.group, skill)
            if holders == 0 or mine / holders < OVERLOAD:
                continue
            others = [
                self._load(g, skill) / h
                for g in {r.group for r in self.config.robots} - {self.group}
                if (h := self._holders(g, skill)) > 0
            ]
            if others and mine / holders - min(others) >= 2.0:
                return (
                    f"overloaded: {mine} tasks need {skill} and {holders} robot(s) here have "
                    f"it; another group has {min(others):.1f} per robot"
                )
        return ""

    def _holders(self, group: str, skill: str) -> int:
        robots = [r for r in self.config.robots if r.group == group]
        if group == self.group:
            robots = [r for r in robots if r.robot_id in self.healthy]
        return sum(skill in self.domain.robot_types[r.robot_type].skills for r in robots)

    def _load(self, group: str, skill: str, exclude: str = "") -> int:
        count = 0
        for task_id, (holder, state) in self.task_groups.items():
            if holder != group or task_id == exclude or state in FINAL_STATES:
                continue
            instance = self.instances.get(task_id)
            kind = instance and self.domain.canonical_feature(instance.task_type)
            if kind in self.domain.feature_types and any(
                s == skill for s, _ in self.domain.feature_types[kind].required_skills
            ):
                count += 1
        return count

    def _blocked(self, task: EdgeTask) -> set[str]:
        """Resources searched for in vain near the task that the group knows nowhere usable
        (a portable one known anywhere can be fetched; a fixed one must be in range)."""
        blocked = set()
        for resource in task.unavailable:
            spec = self.domain.resources.get(resource)
            known = self.analyzer.resources.get(resource, {})
            limit = math.inf if spec is None or spec.portable else self.control_radius_m
            if not any(math.dist(p, task.position) <= limit for p in known.values()):
                blocked.add(resource)
        return blocked

    def open_schemes(self, task: EdgeTask) -> list[str]:
        """Scheme ids of the task still open in the dispatcher."""
        return [
            sid for sid in task.scheme_ids if (task.task_id, sid) not in self.dispatcher.dropped
        ]

    def _refresh_positions(self) -> None:
        """Idle robots are where their last state says (they may patrol meanwhile)."""
        seen = {rid: (state.position.x, state.position.y) for rid, state in self.latest.items()}
        self.dispatcher.relocate_idle(seen)

    def _robot_json(self, robot_id: str) -> dict[str, Any]:
        robot_type = self.robot_types[robot_id]
        state = self.latest.get(robot_id)
        spec = next(r for r in self.config.robots if r.robot_id == robot_id)
        where = (state.position.x, state.position.y) if state else spec.position[:2]
        own = sorted(self.domain.robot_types[robot_type].skills)
        return {
            "id": robot_id,
            "skills": offered_skills(robot_type, own, {} if self.lost else self.reserved_skills),
            "position": [float(where[0]), float(where[1])],
            "speed": spec.speed,
        }

    def _missing_skills(self, task: EdgeTask) -> tuple[str, ...]:
        """Skills no open scheme of the task can staff with the alive robots (() if one can)."""
        profile = self.group_profile()
        gaps = []
        for scheme in task.schemes:
            if any(sid.startswith(scheme.scheme_id) for sid in self.open_schemes(task)):
                need = {s.skill for s in scheme.steps if profile.capable(s.skill) < s.robots}
                if not need:
                    return ()
                gaps.append(tuple(sorted(need)))
        return min(gaps, key=len) if gaps else ()

    def _committed(self, task: EdgeTask) -> bool:
        return self.dispatcher.commitment.get(task.task_id) is not None

    def _waiting_on(self, task: EdgeTask, resource: str) -> bool:
        """Scheduled, nothing dispatched yet, and a scheme of it explores for `resource`."""
        if task.scheme_index < 0 or self._committed(task):
            return False
        return any(
            s.kind == "exploration" and s.resource == resource
            for scheme in task.schemes
            for s in scheme.steps
        )

    def _step_of(self, subtask_id: str) -> Any:
        spec = self.dispatcher.subtasks[subtask_id]
        task = self.tasks.get(spec.task or "")
        if task is None:
            return None
        for scheme in task.schemes:
            for step in scheme.steps:
                if subtask_id.endswith("." + step.id) and spec.skill == step.skill:
                    return step
        return None

    def _resource_of(self, subtask_id: str) -> str | None:
        step = self._step_of(subtask_id)
        return step.resource if step is not None else None

    def _layer_of(self, subtask_id: str) -> int:
        step = self._step_of(subtask_id)
        return int(step.layer) if step is not None else 0
