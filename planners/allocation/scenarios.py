"""Instance generators: random small instances (oracle tests) and the paper-sized case.

`random_small_instance(rng)` draws 2-7 tasks over propositions a-d, 1-3 groups with random
skill subsets, and 1-3 missions from the patterns of S1's conjuncts: precedence `!b U a`,
response `G(a -> F b)`, eventually `F a`, ordering `F(a & F b)`, exclusion-after
`G(b -> G !a)` (no a once b happened).

`paper_instance(seed)` is the benchmark of the chemical-plant scenario: 41 task instances
of the four task categories (rescue tp/poi, fires af/htlf/hvf, leak h2s, tank) plus
exploration, the skills of table S3, five groups built from the paper's twenty robots
(table S2: 3 helicopters, 6 UGVs, 4 tracked UGVs, 4 quadrupeds, 4 multirotors, all 2 m/s),
and missions over the task propositions that encode Fig. S2's order (rescue before the
hazards, af before htlf) plus response and eventuality conjuncts.
"""

from __future__ import annotations

import random

from ltlswarm.planners.allocation.instance import Group, Instance, Mission, Options, Task

PATTERNS = (
    "!{b} U {a}",
    "G({a} -> F {b})",
    "F {a}",
    "F({a} & F {b})",
    "G({b} -> G !{a})",
)
SMALL_PROPS = ("a", "b", "c", "d")
SMALL_SKILLS = ("s1", "s2", "s3")


def random_formula(rng: random.Random, props: tuple[str, ...] = SMALL_PROPS) -> str:
    """One pattern instantiated with two distinct propositions."""
    a, b = rng.sample(props, 2)
    return rng.choice(PATTERNS).format(a=a, b=b)


def random_small_instance(rng: random.Random, max_tasks: int = 7, max_groups: int = 3,
                          options: Options | None = None) -> Instance:
    """A random instance small enough for `exhaustive_optimum`."""
    n_tasks = rng.randint(2, max_tasks)
    n_groups = rng.randint(1, max_groups)
    props = SMALL_PROPS[: rng.randint(2, 4)]
    groups = []
    for g in range(n_groups):
        skills = frozenset(s for s in SMALL_SKILLS if rng.random() < 0.7)
        groups.append(Group(f"g{g}", skills, (rng.uniform(0, 50), rng.uniform(0, 50)),
                            rng.choice((1.0, 2.0))))
    # Every task needs skills some group has, so most instances are feasible.
    tasks = []
    for t in range(n_tasks):
        owner = rng.choice(groups)
        needed = frozenset(s for s in owner.skills if rng.random() < 0.5)
        tasks.append(Task(f"t{t}", rng.choice(props), (rng.uniform(0, 50), rng.uniform(0, 50)),
                          float(rng.randint(1, 20)), needed))
    missions = []
    for k in range(rng.randint(1, 3)):
        missions.append(Mission(f"m{k}", random_formula(rng, props)))
    return Instance(tuple(missions), tuple(tasks), tuple(groups), options or Options())


# Table S3 (skill names as printed there) and the propositions of table S1.
CATEGORY_SKILLS: dict[str, tuple[str, ...]] = {
    "tp": ("inspect", "clean_up", "rescue", "monitor"),
    "poi": ("inspect", "rescue", "gas_spray", "monitor"),
    "af": ("inspect", "operate", "liquid_spray", "monitor"),
    "htlf": ("inspect", "lay", "liquid_spray", "monitor"),
    "hvf": ("inspect", "liquid_spray", "monitor", "operate", "lay"),
    "h2s": ("inspect", "ignite", "monitor", "solid_spray"),
    "tank": ("liquid_spray", "monitor", "fix"),
    "explore": ("global_exploration",),
}
CATEGORY_DURATION = {"tp": 90.0, "poi": 80.0, "af": 120.0, "htlf": 150.0, "hvf": 140.0,
                     "h2s": 100.0, "tank": 110.0, "explore": 60.0}
CATEGORY_COUNT = {"tp": 5, "poi": 5, "af": 6, "htlf": 5, "hvf": 5, "h2s": 5, "tank": 5,
                  "explore": 5}  # 41 instances
# Table S2 skill sets, renamed to table S3's vocabulary where the two tables differ.
ROBOT_SKILLS: dict[str, frozenset[str]] = {
    "uheli": frozenset({"global_exploration"}),
    "uav": frozenset({"local_exploration", "inspect", "monitor", "detect", "throw",
                      "liquid_spray", "gas_spray", "ignite"}),
    "ugv": frozenset({"local_exploration", "inspect", "monitor", "transport", "ignite",
                      "solid_spray", "liquid_spray", "gas_spray"}),
    "tugv": frozenset({"local_exploration", "inspect", "monitor", "transport", "ignite",
                       "build", "solid_spray", "lay", "clean_up", "liquid_spray",
                       "gas_spray"}),
    "dog": frozenset({"local_exploration", "inspect", "monitor", "operate", "build", "rescue",
                      "clean_up", "ignite", "fix"}),
}
GROUP_ROBOTS: dict[str, dict[str, int]] = {
    "recon": {"uheli": 3},
    "alpha": {"ugv": 2, "tugv": 1, "dog": 1},
    "bravo": {"ugv": 2, "tugv": 1, "dog": 2, "uav": 1},
    "charlie": {"ugv": 1, "tugv": 1, "dog": 1, "uav": 1},
    "delta": {"ugv": 1, "tugv": 1, "uav": 2},
}
PAPER_MISSIONS = (
    ("rescue_first", "!(af | htlf | hvf | h2s | tank) U (tp | poi)"),
    ("rescue_all", "F tp & F poi"),
    ("alkane_before_liquid", "!htlf U af"),
    ("hazards", "F hvf & F h2s & F tank"),
    ("leak_then_tank", "G(h2s -> F tank)"),
    ("explore_first", "!(tp | poi) U explore"),
)


def paper_instance(seed: int = 0, area: float = 400.0, options: Options | None = None) -> Instance:
    """The 41-task, 5-group chemical-plant benchmark (deterministic for a seed)."""
    rng = random.Random(seed)
    tasks = []
    for category, count in CATEGORY_COUNT.items():
        for index in range(count):
            tasks.append(Task(
                f"{category}_{index + 1}", category,
                (round(rng.uniform(0, area), 1), round(rng.uniform(0, area), 1)),
                CATEGORY_DURATION[category] * rng.uniform(0.8, 1.2),
                frozenset(CATEGORY_SKILLS[category]), category))
    rng.shuffle(tasks)
    groups = []
    for index, (name, robots) in enumerate(GROUP_ROBOTS.items()):
        skills = frozenset().union(*(ROBOT_SKILLS[r] for r in robots))
        groups.append(Group(name, skills, (area / 2 + 20.0 * (index - 2), 0.0), 2.0))
    missions = tuple(Mission(mission_id, formula) for mission_id, formula in PAPER_MISSIONS)
    return Instance(missions, tuple(tasks), tuple(groups), options or Options())
