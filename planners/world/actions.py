"""The acting half of `World`: apply a skill with a resource to a feature, by the rules.

`WorldActions` is mixed into `World` and works on its state (`features`, `_live`,
`scenario`, `domain`, `robots`). Failures are `EffectResult`s with a `cause`, never
exceptions. The domain's robot counts may be reached jointly: robots applying the same skill
(and resource) to the same feature within `join_window_s` of the first of them add up;
until enough have, the result is `pending`. A robot asks again (`rejoin=True`) until its
team is complete — then it gets the team's result, marked `joined` — or until the window
since its first question has passed: then its action failed for want of partners.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

from ltlswarm.planners.world.generate import Feature
from ltlswarm.planners.world.types import EffectResult, check_position, check_time


def distance(a: Feature, b: Feature) -> float:
    """Distance between two features (m)."""
    return math.hypot(a.position[0] - b.position[0], a.position[1] - b.position[1])


@dataclass(frozen=True)
class NoTeam:
    """Too few robots for a joint action: why, and whether the world still waits."""

    cause: str
    pending: bool


class WorldActions:
    """apply() and its helpers (see module docstring)."""

    features: dict[str, Feature]
    scenario: Any
    domain: Any
    robots: dict[str, str]
    _live: dict[str, Any]
    _history: list[EffectResult]
    _joint: dict[tuple[str, str, str], dict[str, float]]  # waiting robots, first asked at
    _joined: dict[tuple[str, str, str], EffectResult]  # the last joint action per key

    def _present(self, feature: Feature, now: float) -> bool:
        raise NotImplementedError

    def _mark_gone(self, feature_id: str) -> None:
        raise NotImplementedError

    def apply(
        self,
        skill: str,
        resource: str | None,
        feature_id: str,
        robot_ids: Iterable[str],
        now: float,
        *,
        resource_id: str | None = None,
        positions: Mapping[str, Sequence[float]] | None = None,
        rejoin: bool = False,
        leave: bool = False,
    ) -> EffectResult:
        """Apply `skill` (with `resource`, a type name or "") to feature `feature_id`.

        The target is the task; `resource_id` picks the resource instance (else the nearest
        present one is used). Operating a fixed resource may also target the resource
        feature itself: it then acts on the tasks within `control_radius_m` that it feeds.
        `positions` (robot id -> (x, y)), when given, must lie within `action_range_m`.
        `rejoin`: the robots ask again about their pending joint action (module docstring);
        `leave`: they give it up (taken off the step): they no longer count for the team.
        A failed action is a result with a `cause`; malformed arguments (a non-finite time,
        a position that is not two finite numbers) raise `WorldError`.
        """
        now = check_time(now)
        robots = sorted({robot_ids} if isinstance(robot_ids, str) else set(robot_ids))
        skill_name = self.domain.canonical_skill(skill) or skill
        res_name = "" if not resource else (self.domain.canonical_resource(resource) or resource)
        if leave:  # a question about the world's record, not an action: no history
            waiting = self._joint.get((feature_id, skill_name, res_name), {})
            gone = [robot for robot in robots if waiting.pop(robot, None) is not None]
            return EffectResult(False, feature_id, skill_name, res_name, now,
                                cause=f"left the joint {skill_name}" if gone else
                                "nothing to leave", robots=tuple(robots))
        checked = {robot: check_position(xy) for robot, xy in (positions or {}).items()}
        result = self._apply(skill_name, res_name, feature_id, robots, now, resource_id, checked,
                             rejoin)
        if not rejoin or not (result.pending or result.joined):  # a question, not an action
            self._history.append(result)
        return result

    def _apply(
        self,
        skill: str,
        resource: str,
        feature_id: str,
        robots: list[str],
        now: float,
        resource_id: str | None,
        positions: Mapping[str, Sequence[float]],
        rejoin: bool = False,
    ) -> EffectResult:
        def fail(cause: str, pending: bool = False) -> EffectResult:
            return EffectResult(
                False,
                feature_id,
                skill,
                resource,
                now,
                cause=cause,
                pending=pending,
                robots=tuple(robots),
            )

        if skill not in self.domain.skills:
            return fail(f"unknown skill {skill!r}")
        if resource and resource not in self.domain.resources:
            return fail(f"unknown resource {resource!r}")
        feature = self.features.get(feature_id)
        if feature is None:
            return fail(f"unknown feature {feature_id!r}")
        if feature.appear_s > now:
            return fail(f"feature {feature_id} is not present yet")
        problem = self._check_robots(skill, feature, robots, positions)
        if problem:
            return fail(problem)
        if feature.kind == "resource":
            return self._apply_to_resource(skill, feature, robots, now)
        instance: Feature | None = None
        if resource:
            found = self._resource_instance(resource, feature, resource_id, now)
            if isinstance(found, str):
                return fail(found)
            instance = found
        team = self._join(skill, resource, feature, robots, now, rejoin)
        if isinstance(team, NoTeam):
            return fail(team.cause, pending=team.pending)
        if isinstance(team, EffectResult):
            return team
        result = self._affect(skill, resource, feature, now, instance, robots=team)
        if len(team) > len(robots):  # a joint action: the partners' questions get it too
            self._joined[(feature.feature_id, skill, resource)] = result
        return result

    def _join(
        self, skill: str, resource: str, feature: Feature, robots: list[str], now: float,
        rejoin: bool,
    ) -> tuple[str, ...] | EffectResult | NoTeam:
        """The team acting now; or the result its team got (the robots already acted
        jointly); or why not: waiting for more (pending), or no partner came in time."""
        needed = self.domain.feature_types[feature.type].robot_count(skill, 1)
        if not self.scenario.enforce_robot_counts or len(robots) >= needed:
            return tuple(robots)
        key = (feature.feature_id, skill, resource)
        window = self.scenario.join_window_s
        done = self._joined.get(key)
        if rejoin and done is not None and set(robots) <= set(done.robots) \
                and now - done.time <= window:
            return replace(done, time=now, effects=(), completed=(), joined=True)
        waiting = {r: t for r, t in self._joint.get(key, {}).items() if now - t <= window}
        if rejoin and not set(robots) <= set(waiting):
            for robot in robots:
                self._joint.get(key, {}).pop(robot, None)
            return NoTeam(f"{skill} on {feature.type} needs {needed} robots; no partner "
                          f"joined {', '.join(robots)} within {window:g} s", pending=False)
        if not rejoin:  # a new attempt starts the robots' window again
            waiting.update(dict.fromkeys(robots, now))
        if len(waiting) >= needed:
            self._joint.pop(key, None)
            return tuple(sorted(waiting))
        self._joint[key] = waiting
        return NoTeam(f"{skill} on {feature.type} needs {needed} robots; {len(waiting)} so far "
                      f"({', '.join(sorted(waiting))}), waiting {window:g} s for more",
                      pending=True)

    def _affect(
        self,
        skill: str,
        resource: str,
        task: Feature,
        now: float,
        instance: Feature | None,
        via: str | None = None,
        robots: tuple[str, ...] = (),
    ) -> EffectResult:
        live = self._live[task.feature_id]
        verdict = self.scenario.effects.evaluate(
            task.type, skill, resource, frozenset(live.effects)
        )
        rid = instance.feature_id if instance else None
        target = via or task.feature_id
        if not verdict.ok:
            return EffectResult(
                False,
                target,
                skill,
                resource,
                now,
                resource_id=rid,
                cause=verdict.cause,
                robots=robots,
            )
        if instance is not None and self.domain.resources[resource].portable:
            stock = self._live[instance.feature_id]
            if stock.remaining is not None:
                stock.remaining -= 1
                if stock.remaining == 0:
                    self._mark_gone(instance.feature_id)
        new = tuple(e for e in verdict.effects if e not in live.effects)
        live.effects.update(verdict.effects)
        completed: tuple[str, ...] = ()
        if live.completed_at is None and self.scenario.effects.is_complete(
            task.type, frozenset(live.effects)
        ):
            live.completed_at = now
            self._mark_gone(task.feature_id)
            completed = (task.feature_id,)
        return EffectResult(
            True,
            target,
            skill,
            resource,
            now,
            new,
            completed,
            (task.feature_id,),
            rid,
            robots=robots,
        )

    def _apply_to_resource(
        self, skill: str, feature: Feature, robots: list[str], now: float
    ) -> EffectResult:
        spec = self.domain.resources[feature.type]
        fid, rtype, team = feature.feature_id, feature.type, tuple(robots)
        carried = skill in self.domain.skills_with_primitive("carry") and spec.portable
        if skill not in spec.used_by and not carried:
            cause = f"{skill} has no use on {rtype}"
            return EffectResult(False, fid, skill, rtype, now, cause=cause, robots=team)
        if spec.portable:
            if not self._present(feature, now):
                cause = f"{fid} ({rtype}) is used up"
                return EffectResult(False, fid, skill, rtype, now, cause=cause, robots=team)
            return EffectResult(
                True, fid, skill, rtype, now, ("acquired",), resource_id=fid, robots=team
            )
        effects: list[str] = []
        completed: list[str] = []
        affected: list[str] = []
        for task in self._tasks_near(feature, now):
            outcome = self._affect(skill, rtype, task, now, feature, fid, team)
            if outcome.ok:
                effects += outcome.effects
                completed += outcome.completed
                affected.append(task.feature_id)
        radius = self.scenario.control_radius_m
        cause = "" if affected else f"no task within {radius:g} m depends on {fid} ({rtype})"
        return EffectResult(
            True,
            fid,
            skill,
            rtype,
            now,
            tuple(dict.fromkeys(effects)),
            tuple(completed),
            tuple(affected),
            fid,
            cause,
            robots=team,
        )

    def _check_robots(
        self,
        skill: str,
        feature: Feature,
        robots: list[str],
        positions: Mapping[str, Sequence[float]],
    ) -> str:
        if not robots:
            return "no robot applies the skill"
        if self.robots:
            for robot in robots:
                robot_type = self.robots.get(robot)
                if robot_type is None:
                    return f"unknown robot {robot!r}"
                if skill not in self.domain.robot_types[robot_type].skills:
                    return f"robot {robot} ({robot_type}) lacks skill {skill}"
        reach = self.scenario.action_range_m
        for robot in robots:
            if robot in positions:
                x, y = check_position(positions[robot])
                gap = math.hypot(feature.position[0] - x, feature.position[1] - y)
                if gap > reach:
                    return (
                        f"robot {robot} is {gap:.0f} m from {feature.feature_id} "
                        f"(action range {reach:g} m)"
                    )
        return ""

    def _resource_instance(
        self, resource: str, task: Feature, resource_id: str | None, now: float
    ) -> Feature | str:
        fixed = not self.domain.resources[resource].portable
        radius = self.scenario.control_radius_m
        if resource_id is not None:
            instance = self.features.get(resource_id)
            if instance is None or instance.type != resource:
                return f"{resource_id!r} is not a {resource} of the plant"
            if not self._present(instance, now):
                return f"{resource_id} ({resource}) is not available"
            if fixed and distance(instance, task) > radius:
                return (
                    f"{resource_id} is {distance(instance, task):.0f} m from "
                    f"{task.feature_id}; a {resource} acts within {radius:g} m"
                )
            return instance
        candidates = [
            f
            for f in self.features.values()
            if f.type == resource
            and self._present(f, now)
            and (not fixed or distance(f, task) <= radius)
        ]
        if not candidates:
            where = f" within {radius:g} m" if fixed else " in the plant"
            return f"no {resource} available{where}"
        return min(candidates, key=lambda f: (distance(f, task), f.feature_id))

    def _tasks_near(self, resource: Feature, now: float) -> list[Feature]:
        radius = self.scenario.control_radius_m
        near = (
            f
            for f in self.features.values()
            if f.kind == "task" and self._present(f, now) and distance(f, resource) <= radius
        )
        return sorted(near, key=lambda f: (distance(f, resource), f.feature_id))
