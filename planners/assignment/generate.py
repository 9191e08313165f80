"""Random assignment instances (raw JSON) for tests, the oracle and the benchmark.

`small_instance` draws tiny, adversarial instances (random skills, counts 1-2, schemes,
precedence, tight budgets) that the exhaustive oracle can still solve. `realistic_instance`
draws instances of a domain (default `load_domain()`, the shipped plant of tables S2/S3):
tasks are its task types with their required skills and robot counts per skill, padded
with exploration and carrying steps; robots are its robot types (but those that can only
explore) with their skills and speeds; sites lie in a square of the site.
"""

from __future__ import annotations

import random
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ltlswarm.planners.subtasks.domain_model import Domain

SMALL_SKILLS = ("gauge", "guard", "spray", "lift")


def small_instance(rng: random.Random, *, subtasks: int = 5, robots: int = 3,
                   budget: float | None = None) -> dict[str, Any]:
    """A tiny random instance (integer durations, probabilities on a 0.05 grid)."""
    fleet = []
    for k in range(robots):
        skills = sorted(set(rng.sample(SMALL_SKILLS, rng.randint(1, 3))))
        fleet.append({"id": f"r{k}", "skills": skills,
                      "position": [rng.uniform(0, 20), rng.uniform(0, 20)],
                      "speed": rng.choice([1.0, 2.0, 2.5])})
        if rng.random() < 0.2:
            fleet[-1]["available"] = float(rng.randint(0, 5))
    jobs = []
    task_schemes = {"T": ["A", "B"]}
    for i in range(subtasks):
        job: dict[str, Any] = {
            "id": f"s{i}", "skill": rng.choice(SMALL_SKILLS), "robots": rng.choice([1, 1, 1, 2]),
            "duration": float(rng.randint(1, 9)), "success": rng.choice([1.0, 0.95, 0.9, 0.8]),
            "location": [rng.uniform(0, 20), rng.uniform(0, 20)],
            "after": sorted({f"s{j}" for j in range(i) if rng.random() < 0.3}),
        }
        if rng.random() < 0.4:
            job["task"], job["scheme"] = "T", rng.choice(task_schemes["T"])
        if rng.random() < 0.15:
            job["release"] = float(rng.randint(0, 6))
        if rng.random() < 0.2:
            job["priority"] = rng.choice([0.5, 2.0])
        jobs.append(job)
    if budget is None:
        budget = rng.choice([0.1, 0.2, 0.3, 1.0, 5.0])
    return {"time": 0.0, "robots": fleet, "subtasks": jobs, "uncertainty_budget": budget}


def _scheme_steps(required: list[tuple[str, int]], length: int, padding: list[str],
                  rng: random.Random) -> list[tuple[str, int, list[int]]]:
    """A layered DAG of `length` steps over the required skills (first step first, last
    step after the middle ones, like the expert schemes); padded with one-robot steps of
    the `padding` skills (a search, fetching a resource) when the table lists fewer."""
    steps = [(skill, count) for skill, count in required]
    while len(steps) < length and padding:
        steps.insert(1, (rng.choice(padding), 1))
    steps = steps[:length]
    dag: list[tuple[str, int, list[int]]] = [(steps[0][0], steps[0][1], [])]
    for index in range(1, len(steps) - 1):
        dag.append((steps[index][0], steps[index][1], [0] if rng.random() < 0.7 else []))
    if len(steps) > 1:
        middle = list(range(1, len(steps) - 1)) or [0]
        dag.append((steps[-1][0], steps[-1][1], middle))
    return dag


def realistic_instance(rng: random.Random, *, tasks: int, robots: int, steps: int = 4,
                       schemes: int = 1, now: float = 0.0, area: float = 200.0,
                       budget: float | None = None, domain: Domain | None = None
                       ) -> dict[str, Any]:
    """An instance drawn from `domain` (default: the shipped one, tables S2 and S3)."""
    if domain is None:
        from ltlswarm.planners.subtasks.domain import load_domain

        domain = load_domain()
    explore = set(domain.exploration_skills)
    task_types = [f for f in domain.feature_types.values() if f.kind == "task"]
    types = [t for t in domain.robot_types.values() if not t.skills <= explore]
    padding = [*domain.exploration_skills[:1], *sorted(domain.skills_with_primitive("carry"))[:1]]
    fleet = []
    for k in range(robots):
        kind = types[k % len(types)]
        fleet.append({"id": f"{kind.abbreviation}{k}", "skills": sorted(kind.skills),
                      "position": [rng.uniform(0, area), rng.uniform(0, area)],
                      "speed": kind.max_speed_mps})
    jobs: list[dict[str, Any]] = []
    for t in range(tasks):
        feature = rng.choice(task_types)
        site = [rng.uniform(0, area), rng.uniform(0, area)]
        for scheme in range(schemes):
            dag = _scheme_steps(list(feature.required_skills), steps, padding, rng)
            ids = [f"t{t}.{scheme}.{i}" for i in range(len(dag))]
            for i, (skill, count, before) in enumerate(dag):
                default = domain.skills.get(skill)
                mean = default.duration_s if default else 30.0
                job: dict[str, Any] = {
                    "id": ids[i], "skill": skill, "robots": count,
                    "duration": round(mean * rng.uniform(0.5, 1.5)),
                    "success": domain.exploration_success if skill in explore else (
                        default.success if default else 0.9),
                    "location": [site[0] + rng.uniform(-10, 10), site[1] + rng.uniform(-10, 10)],
                    "after": [ids[b] for b in before],
                }
                if schemes > 1:
                    job["task"], job["scheme"] = f"{feature.name}#{t}", f"scheme{scheme + 1}"
                jobs.append(job)
    fitted = _usable(jobs, fleet)
    total_risk = sum(1 - j["success"] for j in fitted)
    return {"time": now, "robots": fleet, "subtasks": fitted,
            "uncertainty_budget": budget if budget is not None else round(total_risk + 1, 2)}


def _usable(jobs: list[dict[str, Any]], fleet: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Cap robot counts at what the fleet has (a small group cannot field 2 dogs)."""
    for job in jobs:
        able = sum(1 for r in fleet if job["skill"] in r["skills"])
        job["robots"] = max(1, min(job["robots"], able))
    return jobs
