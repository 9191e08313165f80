"""Skill primitives: each skill of the domain, per platform, as driver actions with durations.

`plan_skill(skill, robot_type, site, start=..., **args)` returns a `SkillPlan`: the
steps a robot of that type takes to carry the skill out at `site`, each with an
estimated duration (simulated seconds), or raises `SkillRefused` with the reason (an
unknown skill, or one the robot type lacks). `execute_plan(driver, plan)` runs the
steps on any `Driver`; `perform_skill` does both.

Skill names, robot types and their skill sets come from the domain (`domain=`, or the
one `ltlswarm.planners.subtasks.domain.load_domain` reads from `domain_path=`, default
the shipped `configs/domain/`); aliases resolve to the canonical names. Work durations
default to the domain's per-skill estimate and can be given as `seconds=`.

A skill's `primitive` (domain data) says how it is carried out:
- work: go to the site, actuate the skill's `payload` for the work seconds;
- operate: go to the site, operate the fixed resource `target=` — a resource of the
  domain that the skill uses and that is not portable (default: the first such);
- search: a lawnmower route over the square of half-width `radius=` around the site,
  lines `spacing=` apart (defaults: the skill's search_radius_m, search_spacing_m);
- carry: go to `pickup=`, actuate the payload, go to `dropoff=`, actuate it again, each
  for half the work seconds.

Platform classes: aerial (helicopter, multirotor) work from `altitude` (default 10 m)
above the site, holding there; ground (wheeled, tracked) and legged (quadruped) work at
the site. A payload is an `actuate` action (a relay on a MAVLink vehicle, the bridge's
`tool` command on a quadruped); a legged robot operates a resource with its own
`operate` action, any other platform by actuating the skill's payload.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import TYPE_CHECKING, Any

from ltlswarm.drivers.base import Driver, Outcome, OutcomeStatus, Site
from ltlswarm.drivers.quadruped.codec import Command

if TYPE_CHECKING:
    from ltlswarm.planners.subtasks.domain_model import Domain

CLIMB_SPEED = 1.5
DEFAULT_ALTITUDE = 10.0
OPERATE = str(Command.OPERATE)  # the operate primitive, named after the legged action


class SkillRefused(ValueError):
    """The skill cannot be planned for this robot; the message says why."""


@dataclass(frozen=True)
class Step:
    """One driver action: goto(site), hold(), or perform(action, **args)."""

    kind: str  # "goto", "hold" or "perform"
    action: str = ""
    args: dict[str, Any] = field(default_factory=dict)
    site: Site | None = None
    duration_s: float = 0.0
    """Estimated simulated seconds."""

    def describe(self) -> str:
        if self.kind == "goto" and self.site is not None:
            return f"goto({self.site.x:.1f}, {self.site.y:.1f}, {self.site.z:.1f})"
        return self.action or self.kind


@dataclass(frozen=True)
class SkillPlan:
    """The steps of one skill on one robot type."""

    skill: str
    robot_type: str
    platform: str
    steps: tuple[Step, ...]

    @property
    def duration_s(self) -> float:
        """Estimated total, simulated seconds."""
        return sum(step.duration_s for step in self.steps)

    @property
    def actions(self) -> frozenset[str]:
        return frozenset(step.action for step in self.steps if step.kind == "perform")


@lru_cache(maxsize=4)
def _domain(path: str | None) -> Domain:
    from ltlswarm.planners.subtasks.domain import load_domain

    return load_domain(path)


def _travel(start: Site, site: Site, speed: float) -> float:
    return math.dist((start.x, start.y, start.z), (site.x, site.y, site.z)) / speed


def _work_seconds(args: dict[str, Any], default: float) -> float:
    value = args.get("seconds", default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value < 0:
        raise SkillRefused(f"seconds must be a non-negative number, got {value!r}")
    return float(value)


def _lawnmower(center: Site, half_width: float, spacing: float, altitude: float) -> list[Site]:
    """Back-and-forth sweep of the square of `half_width` around `center`."""
    if not half_width > 0 or not spacing > 0:
        raise SkillRefused("a search needs a positive radius and spacing")
    rows = max(1, math.ceil(2 * half_width / spacing))
    if rows > 200:
        raise SkillRefused(f"search area too large for spacing {spacing} m ({rows} rows)")
    points = []
    for row in range(rows + 1):
        y = center.y - half_width + row * (2 * half_width / rows)
        xs = (center.x - half_width, center.x + half_width)
        for x in xs if row % 2 == 0 else xs[::-1]:
            points.append(Site(x, y, altitude))
    return points


def _operate_target(domain: Domain, skill: str, args: dict[str, Any]) -> str:
    """The fixed resource `skill` operates: `target=` (a name or alias), default the first."""
    allowed = [name for name, resource in domain.resources.items()
               if skill in resource.used_by and not resource.portable]
    if not allowed:
        raise SkillRefused(f"{skill} operates a fixed resource, but the domain has none it uses")
    target = args.get("target", allowed[0])
    canonical = domain.canonical_resource(target) if isinstance(target, str) else None
    if canonical is None or canonical not in allowed:
        raise SkillRefused(f"{skill} target must be one of {', '.join(allowed)}, got {target!r}")
    return canonical


def plan_skill(skill: str, robot_type: str, site: Site, *, start: Site | None = None,
               domain: Domain | None = None, domain_path: str | None = None,
               **args: Any) -> SkillPlan:
    """The steps for `skill` by a `robot_type` robot at `site` (see module docstring)."""
    if domain is None:
        domain = _domain(domain_path)
    canonical = domain.canonical_skill(skill)
    if canonical is None:
        raise SkillRefused(f"unknown skill {skill!r}; known: {', '.join(sorted(domain.skills))}")
    kind = domain.robot_types.get(robot_type)
    if kind is None:
        raise SkillRefused(f"unknown robot type {robot_type!r}; known: "
                           f"{', '.join(sorted(domain.robot_types))}")
    if canonical not in kind.skills:
        raise SkillRefused(f"{robot_type} ({kind.name}) lacks skill {canonical}; it has: "
                           f"{', '.join(sorted(kind.skills))}")
    spec = domain.skills[canonical]
    speed = kind.max_speed_mps
    here = start or Site(0.0, 0.0, 0.0)
    altitude = float(args.get("altitude", site.z if site.z > 0 else DEFAULT_ALTITUDE))
    work_site = Site(site.x, site.y, altitude if kind.aerial else 0.0, site.name)
    steps: list[Step] = []
    if kind.aerial and here.z < 0.5:
        steps.append(Step("perform", "takeoff", {"altitude": altitude},
                          duration_s=altitude / CLIMB_SPEED))
        here = Site(here.x, here.y, altitude)
    work = _work_seconds(args, spec.duration_s)
    actuation = {"payload": spec.payload, "seconds": work}

    if spec.primitive == "search":
        radius = float(args.get("radius", spec.search_radius_m))
        spacing = float(args.get("spacing", spec.search_spacing_m))
        route = _lawnmower(work_site, radius, spacing, work_site.z)
        length, last = 0.0, here
        for point in route:
            length += _travel(last, point, speed)
            last = point
        steps.append(Step("perform", "route", {"waypoints": route}, duration_s=length))
    elif spec.primitive == "carry":
        pickup = Site.from_value(args.get("pickup", site))
        dropoff = Site.from_value(args.get("dropoff", site))
        half = {**actuation, "seconds": work / 2}
        steps += [Step("goto", site=pickup, duration_s=_travel(here, pickup, speed)),
                  Step("perform", "actuate", half, duration_s=work / 2),
                  Step("goto", site=dropoff, duration_s=_travel(pickup, dropoff, speed)),
                  Step("perform", "actuate", half, duration_s=work / 2)]
    else:
        target = _operate_target(domain, canonical, args) if spec.primitive == OPERATE else None
        steps.append(Step("goto", site=work_site, duration_s=_travel(here, work_site, speed)))
        if kind.aerial:
            steps.append(Step("hold", "hold"))
        if target is not None and kind.legged:
            steps.append(Step("perform", OPERATE, {"target": target, "seconds": work},
                              duration_s=work))
        else:
            steps.append(Step("perform", "actuate", actuation, duration_s=work))
    return SkillPlan(canonical, robot_type, kind.platform, tuple(steps))


async def execute_plan(driver: Driver, plan: SkillPlan, *, tolerance: float = 1.0) -> Outcome:
    """Run the plan's steps in order; the first failing step's outcome, renamed to the skill."""
    missing = plan.actions - driver.actions
    if "takeoff" in missing and driver.state.z >= 0.5:
        missing -= {"takeoff"}
    if missing:
        return Outcome.refused(plan.skill, f"driver {driver.robot_id} ({driver.platform}) "
                               f"lacks actions {sorted(missing)} needed by {plan.skill}")
    elapsed = 0.0
    for index, step in enumerate(plan.steps):
        if step.kind == "goto":
            assert step.site is not None
            outcome = await driver.goto(step.site, tolerance=tolerance)
        elif step.kind == "hold":
            outcome = await driver.hold()
        elif step.action == "takeoff" and driver.state.z >= 0.5:
            continue
        else:
            outcome = await driver.perform(step.action, **step.args)
        elapsed += outcome.elapsed
        if not outcome.ok:
            return Outcome(outcome.status, plan.skill,
                           f"step {index + 1} ({step.describe()}): {outcome.reason}", elapsed)
    return Outcome(OutcomeStatus.SUCCEEDED, plan.skill, "", elapsed)


async def perform_skill(driver: Driver, robot_type: str, skill: str, site: Site,
                        **args: Any) -> Outcome:
    """Plan `skill` for `robot_type` from the driver's position and run it."""
    state = driver.state
    try:
        plan = plan_skill(skill, robot_type, site, start=Site(state.x, state.y, state.z), **args)
    except SkillRefused as exc:
        return Outcome.refused(skill, str(exc))
    return await execute_plan(driver, plan)
