"""World generation: feature counts, categories, layouts and discovery schedule per difficulty."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest

from ltlswarm.planners.world import World, WorldError
from ltlswarm.planners.world.layout import clark_evans_ratio, dispersion_index, place_points

from helpers.world_helpers import SCENARIOS, domain

DIFFICULTY = {"easy": (100, "sparse"), "medium": (200, "even"), "hard": (400, "clustered")}


@pytest.fixture(scope="module")
def worlds() -> dict[str, World]:
    """The three shipped scenarios, built once."""
    return {d: World.from_config(SCENARIOS / f"plant_{d}.toml", domain()) for d in DIFFICULTY}


@pytest.mark.parametrize("difficulty", list(DIFFICULTY))
def test_feature_counts_and_layout_per_difficulty(worlds, difficulty: str) -> None:
    """easy/medium/hard have 100/200/400 features in sparse/even/clustered layouts."""
    built = worlds[difficulty]
    count, layout = DIFFICULTY[difficulty]
    assert len(built.features) == count
    assert built.scenario.layout == layout
    assert built.scenario.duration_s == 660.0
    ids = [f.feature_id for f in built.features.values()]
    assert len(set(ids)) == len(ids)
    for feature in built.features.values():
        assert 0 <= feature.position[0] <= 1000 and 0 <= feature.position[1] <= 1000
        assert feature.kind == domain().feature_types[feature.type].kind
    resources = {f.type for f in built.features.values() if f.kind == "resource"}
    assert resources == set(domain().resources), "every resource type is somewhere in the plant"


def test_hard_scenario_has_the_papers_task_mix(worlds) -> None:
    """Hard: 37 task features: 11 fires, 16 casualties, 5 equipment, 5 leaks (+4 exploration)."""
    categories = Counter(
        domain().feature_types[f.type].category
        for f in worlds["hard"].features.values()
        if f.kind == "task"
    )
    assert categories == {
        "fire_suppression": 11,
        "casualty_rescue": 16,
        "equipment_protection": 5,
        "leak_containment": 5,
    }


def test_layouts_are_measurably_different(worlds) -> None:
    """Clustered is clumped (Clark-Evans < 0.7, dispersion > 3); sparse and even are regular."""
    stats = {}
    for difficulty, built in worlds.items():
        points = np.array([f.position for f in built.features.values()])
        stats[difficulty] = (clark_evans_ratio(points, 1e6), dispersion_index(points, (1e3, 1e3)))
    assert stats["hard"][0] < 0.7 and stats["hard"][1] > 3.0
    assert stats["easy"][0] > 1.3 and stats["easy"][1] < 1.0
    assert stats["medium"][0] > 1.0 and stats["medium"][1] < 1.0
    assert stats["easy"][0] > stats["medium"][0] > stats["hard"][0]


def test_sparse_layout_keeps_its_minimum_separation() -> None:
    """Sparse placement never puts two features closer than the separation asked for."""
    points = place_points(
        "sparse", 100, (1000.0, 1000.0), np.random.default_rng(3), min_separation_m=70.0
    )
    gaps = [math.dist(a, b) for i, a in enumerate(points) for b in points[i + 1 :]]
    assert min(gaps) >= 70.0


def test_clark_evans_matches_a_brute_force_oracle_and_is_one_for_random_points() -> None:
    """The ratio equals a plain-loop computation and is about 1 for uniform random points."""
    rng = np.random.default_rng(0)
    ratios = []
    for _ in range(20):
        points = rng.uniform(0, 1000, (300, 2))
        nearest = (
            [
                min(math.dist(p, q) for j, q in enumerate(points) if j != i)
                for i, p in enumerate(points)
            ]
            if not ratios
            else None
        )
        ratio = clark_evans_ratio(points, 1e6)
        if nearest is not None:
            assert ratio == pytest.approx(np.mean(nearest) / (0.5 / math.sqrt(300 / 1e6)))
        ratios.append(ratio)
    assert 0.95 < float(np.mean(ratios)) < 1.12  # edge effects bias it slightly upwards


def test_generation_is_deterministic_per_seed() -> None:
    """Same seed, same plant; another seed, another plant."""
    path = SCENARIOS / "plant_medium.toml"
    a, b = World.from_config(path, domain()), World.from_config(path, domain())
    c = World.from_config(path, domain(), seed=999)
    assert a.features == b.features
    assert a.features != c.features


@pytest.mark.parametrize("difficulty", list(DIFFICULTY))
def test_discovery_schedule(worlds, difficulty: str) -> None:
    """Initial tasks exist at t=0, the rest appear inside the window; step reports each once."""
    built = World.from_config(SCENARIOS / f"plant_{difficulty}.toml", domain())
    low, high = built.scenario.discovery_window_s
    tasks = [f for f in built.features.values() if f.kind == "task"]
    assert sum(f.appear_s == 0.0 for f in tasks) == built.scenario.initial_tasks
    assert all(f.appear_s == 0.0 or low <= f.appear_s <= high for f in tasks)
    seen = []
    for now in range(0, 661, 30):
        for appearance in built.step(float(now)):
            assert appearance.time <= now
            seen.append(appearance.feature_id)
    assert sorted(seen) == sorted(built.features)
    assert built.step(700.0) == []
    with pytest.raises(WorldError, match="backwards"):
        built.step(10.0)


@pytest.mark.parametrize("difficulty", list(DIFFICULTY))
def test_every_task_type_is_achievable_with_the_resources_present(worlds, difficulty) -> None:
    """The effect rules can complete every task type using resource types present in the plant."""
    built = worlds[difficulty]
    present = frozenset(f.type for f in built.features.values() if f.kind == "resource")
    for task_type in {f.type for f in built.features.values() if f.kind == "task"}:
        assert built.scenario.effects.achievable(task_type, present), task_type


@pytest.mark.parametrize("difficulty", list(DIFFICULTY))
def test_every_task_can_be_reached_and_worked_within_the_mission(worlds, difficulty) -> None:
    """Appearance + drive from the nearest group base (ground speed) + 150 s of work <= 660 s."""
    from ltlswarm.planners.world import load_swarm

    swarm = load_swarm(SCENARIOS / "swarm_paper.toml", domain())
    bases = [robots[0].start for robots in swarm.groups.values()]
    speed = min(domain().robot_types[t].max_speed_mps for t in ("ugv", "tugv", "dog"))
    built = worlds[difficulty]
    for feature in built.features.values():
        if feature.kind == "task":
            drive = min(math.dist(feature.position, b) for b in bases) / speed
            assert feature.appear_s + drive + 150.0 <= built.scenario.duration_s, feature


def test_given_cluster_centres_are_used(tmp_path) -> None:
    """Clustered points gather around the configured centres; bad centres are refused."""
    from ltlswarm.planners.world import ScenarioError, load_scenario

    from helpers.world_helpers import write_scenario

    path = write_scenario(tmp_path, plant_features=300)
    text = path.read_text().replace(
        'layout = "even"',
        'layout = "clustered"\ncluster_sigma_m = 30.0'
        "\ncluster_centres = [[200.0, 200.0], [800.0, 700.0]]",
    )
    path.write_text(text)
    built = World.from_config(path, domain())
    near = [
        min(math.dist(f.position, c) for c in ((200, 200), (800, 700)))
        for f in built.features.values()
    ]
    assert max(near) < 30.0 * 5
    path.write_text(text.replace("[800.0, 700.0]", "[1800.0, 700.0]"))
    with pytest.raises(ScenarioError, match="cluster_centres"):
        load_scenario(path, domain())
