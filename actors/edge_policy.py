"""Policy helpers of the mission edge (a mixin of `MissionEdge`; no state of its own).

- load balancing: `overload(task)` (a scarce skill queued too deep here while another
  group would start the task clearly sooner, its holders' walk included), `_holders`,
  `_load` (from every group's task_status), `_expected_start`;
- resources: `_blocked(task)` (searched in vain and known nowhere usable),
  `open_schemes(task)` (scheme ids still open in the dispatcher), `_waiting_on`;
- robots: `_robot_json` (the dispatcher's view of a member: reserved skills, position),
  `_refresh_positions` (idle robots where their last state says), `_missing_skills`;
- look-ups from a dispatcher subtask id back to the scheme step (`_step_of`, ...).
"""

from __future__ import annotations

import math
from typing import Any

from ltlswarm.actors.edge_parts import EdgeTask
from ltlswarm.actors.scheme_to_subtasks import offered_skills

# dispatch policy: robot types offered only these skills while others cover the rest (see
# offered_skills): the dogs' own (rescue, fixing, valve operation) and debris clearing, the
# step before a rescue at the same casualty. Without cleanup, a trapped person whose two
# clearing robots (tracked UGVs) were busy elsewhere waited for them beside an idle dog.
RESERVED = {"dog": ("rescue", "fixing", "operation", "cleanup")}
OVERLOAD = 2.0  # queued tasks per holder of a scarce skill before handing work to others
HOLDER_TASK_S = 100.0  # a holder's time per queued task: a 40 s rescue + ~250 m at 4.5 m/s
HANDOFF_MARGIN_S = 100.0  # another group must start that much sooner (one task) to hand off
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

    def overload(self, task: EdgeTask) -> tuple[str, str]:
        """Why this group should hand `task` to another: a skill it needs is held by few
        robots here and queued by at least `OVERLOAD` tasks per holder, and some other
        group would start the task at least `HANDOFF_MARGIN_S` sooner (`_task_start`:
        every needed skill's queue and its holders' travel): (why, that group); else
        ("", ""). A task some group already gave up is never handed on again: each edge
        judges the others' queues from its own view, and a chain of hand-offs would end
        with every group tried and the task failed."""
        if task.tried:
            return "", ""
        needed = [s for s, _ in self.domain.feature_types[task.task_type].required_skills]
        deep = [
            skill
            for skill in needed
            if (holders := self._holders(self.group, skill)) > 0
            and (self._load(self.group, skill, exclude=task.task_id) + 1) / holders >= OVERLOAD
        ]
        if not deep:
            return "", ""
        here = self._task_start(self.group, needed, task)
        others = {
            g: self._task_start(g, needed, task)
            for g in sorted({r.group for r in self.config.robots} - {self.group})
        }
        best = min(others, key=lambda g: others[g], default=None)
        if best is None or here - others[best] < HANDOFF_MARGIN_S:
            return "", ""
        skill = deep[0]
        why = (
            f"overloaded: {self._load(self.group, skill, exclude=task.task_id) + 1} tasks need "
            f"{skill} and {self._holders(self.group, skill)} robot(s) here have it (start in "
            f"~{here:.0f} s); {best} would start in ~{others[best]:.0f} s"
        )
        return why, best

    def _task_start(self, group: str, skills: list[str], task: EdgeTask) -> float:
        """Rough seconds until `group` could start `task`: the latest over its skills of
        `_expected_start` with the group's queue for that skill plus this task."""
        exclude = task.task_id if group == self.group else ""
        return max(
            self._expected_start(group, s, self._load(group, s, exclude=exclude) + 1, task.position)
            for s in skills
        )

    def _expected_start(
        self, group: str, skill: str, queued: int, where: tuple[float, float]
    ) -> float:
        """Rough seconds until a holder of `skill` in `group` could start a task at `where`
        with `queued` tasks (this one included) needing it: queue per holder times
        `HOLDER_TASK_S`, plus the nearest holder's travel from its start (its group's base)."""
        holders = [
            r
            for r in self.config.robots
            if r.group == group
            and skill in self.domain.robot_types[r.robot_type].skills
            and (group != self.group or r.robot_id in self.healthy)
        ]
        if not holders:
            return math.inf
        travel = min(math.dist(r.position[:2], where) / max(r.speed, 0.1) for r in holders)
        return (queued - 1) / len(holders) * HOLDER_TASK_S + travel

    def _holders(self, group: str, skill: str) -> int:
        robots = [r for r in self.config.robots if r.group == group]
        if group == self.group:
            robots = [r for r in robots if r.robot_id in self.healthy]
        return sum(skill in self.domain.robot_types[r.robot_type].skills for r in robots)

    def _load(self, group: str, skill: str, exclude: str = "") -> int:
        """Open tasks of `group` that need `skill` — or, for a reserved skill (a dog's),
        any skill of the same reserved family: one dog does them all, one at a time."""
        family = next((set(v) for v in self.reserved_skills.values() if skill in v), {skill})
        count = 0
        for task_id, (holder, state) in self.task_groups.items():
            if holder != group or task_id == exclude or state in FINAL_STATES:
                continue
            instance = self.instances.get(task_id)
            kind = instance and self.domain.canonical_feature(instance.task_type)
            if kind in self.domain.feature_types and any(
                s in family for s, _ in self.domain.feature_types[kind].required_skills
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
            "skills": offered_skills(robot_type, own, self.reserved_skills, self.covered_skills()),
            "position": [float(where[0]), float(where[1])],
            "speed": spec.speed,
        }

    def covered_skills(self) -> set[str]:
        """Skills the alive members of unreserved types have in enough robots for any task
        (table S3 counts: inspection and monitoring take two): what reserved robots, such
        as the dogs, need not be offered."""
        from collections import Counter

        holders: Counter[str] = Counter()
        for robot_id in self.healthy:
            kind = self.robot_types.get(robot_id)
            if kind and kind not in self.reserved_skills:
                holders.update(self.domain.robot_types[kind].skills)
        needed: dict[str, int] = {}
        for feature in self.domain.feature_types.values():
            for skill, count in getattr(feature, "required_skills", ()) or ():
                needed[skill] = max(needed.get(skill, 1), int(count))
        return {skill for skill, n in holders.items() if n >= needed.get(skill, 1)}

    def _refresh_reservations(self) -> None:
        """Re-offer the reserved robots (dogs) their skills after the membership changed:
        a skill only they still have in the group becomes theirs to do."""
        covered = self.covered_skills()
        for robot_id in list(self.dispatcher.robots):
            kind = self.robot_types.get(robot_id)
            if kind in self.reserved_skills:
                own = sorted(self.domain.robot_types[kind].skills)
                offered = offered_skills(kind, own, self.reserved_skills, covered)
                if set(offered) != set(self.dispatcher.robots[robot_id].skills):
                    self.dispatcher.set_skills(robot_id, offered)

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
