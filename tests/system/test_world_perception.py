"""Perception: sensor range per platform, presence over time, seeded misclassification rate."""

from __future__ import annotations

import math

import pytest

from ltlswarm.planners.world import WorldError

from helpers.world_helpers import domain, world

RANGES = {"uheli": 150.0, "uav": 80.0, "ugv": 25.0, "tugv": 25.0, "dog": 20.0}


def _ring(tmp_path, radius: float, feature_type: str = "water", appear: float = 0.0):
    return f"""
        [[feature]]
        id = "near"
        type = "{feature_type}"
        position = [{500 + radius - 0.1}, 500.0]
        appear_s = {appear}
        [[feature]]
        id = "far"
        type = "{feature_type}"
        position = [{500 + radius + 0.1}, 500.0]
        appear_s = {appear}
        """


@pytest.mark.parametrize(("platform", "reach"), list(RANGES.items()))
def test_range_per_platform(tmp_path, platform: str, reach: float) -> None:
    """A feature just inside the platform's range is seen, one just outside is not."""
    built = world(tmp_path, _ring(tmp_path, reach))
    seen = [d.feature_id for d in built.perceive("r1", (500.0, 500.0), platform, 0.0)]
    assert seen == ["near"]


def test_aerial_platforms_see_farther_than_ground_ones(tmp_path) -> None:
    """A helicopter sees a feature 100 m away, a multirotor and a ground robot do not."""
    built = world(tmp_path, '[[feature]]\nid = "x"\ntype = "foam"\nposition = [600.0, 500.0]\n')
    assert len(built.perceive("h", (500, 500), "helicopter", 0.0)) == 1
    assert built.perceive("u", (500, 500), "multirotor", 0.0) == []
    assert built.perceive("g", (500, 500, 0.5), "wheeled", 0.0) == []


def test_features_are_seen_only_while_present(tmp_path) -> None:
    """A task is invisible before it appears and after it is completed."""
    built = world(
        tmp_path,
        """
        [[feature]]
        id = "tank"
        type = "damaged_tank"
        position = [500.0, 500.0]
        appear_s = 100.0
        """,
        enforce=False,
    )
    assert built.perceive("r", (500, 500), "uav", 99.0) == []
    [seen] = built.perceive("r", (500, 500), "uav", 100.0)
    assert seen.feature_id == "tank" and seen.time == 100.0
    assert built.apply("fixing", "", "tank", ["dog1"], 120.0).completed == ("tank",)
    assert built.perceive("r", (500, 500), "uav", 130.0) == []


def _grid(count: int) -> str:
    tables = []
    for i in range(count):
        x, y = 440 + (i % 20) * 6, 440 + (i // 20) * 6  # all within 85 m of (497, 497)
        tables.append(f'[[feature]]\nid = "k{i}"\ntype = "trapped_person"\nposition = [{x}, {y}]\n')
    return "\n".join(tables)


def test_misclassification_rate_matches_the_config(tmp_path) -> None:
    """Over 4000 detections the wrong-type share is within 4 sigma of the configured 0.2."""
    built = world(tmp_path, _grid(400), rate=0.2)
    wrong = total = 0
    for robot in range(10):
        for detection in built.perceive(f"r{robot}", (497, 497), "uheli", 0.0):
            total += 1
            wrong += detection.type_guess != "trapped_person"
    assert total == 4000
    p = 0.2
    assert abs(wrong / total - p) < 4 * math.sqrt(p * (1 - p) / total)


def test_misclassified_detections_have_lower_confidence(tmp_path) -> None:
    """Wrong guesses fall in the low confidence band, right ones in the high band."""
    built = world(tmp_path, _grid(400), rate=0.3)
    sensing = built.scenario.perception
    right, wrong = [], []
    for robot in range(5):
        for d in built.perceive(f"r{robot}", (497, 497), "uheli", 0.0):
            (right if d.type_guess == "trapped_person" else wrong).append(d.confidence)
            assert d.kind_guess == domain().feature_types[d.type_guess].kind
    assert wrong and right
    assert all(sensing.confidence_wrong[0] <= c <= sensing.confidence_wrong[1] for c in wrong)
    assert all(sensing.confidence_correct[0] <= c <= sensing.confidence_correct[1] for c in right)
    assert max(wrong) < min(right)


@pytest.mark.parametrize(("rate", "expected_wrong"), [(0.0, 0), (1.0, 400)])
def test_extreme_rates(tmp_path, rate: float, expected_wrong: int) -> None:
    """Rate 0 never misclassifies; rate 1 always does."""
    built = world(tmp_path, _grid(400), rate=rate)
    detections = built.perceive("r", (497, 497), "uheli", 0.0)
    assert len(detections) == 400
    assert sum(d.type_guess != "trapped_person" for d in detections) == expected_wrong


def test_perception_does_not_depend_on_call_order(tmp_path) -> None:
    """The same robot sees the same features the same way whatever was asked before."""
    a = world(tmp_path, _grid(100), rate=0.3)
    b = world(tmp_path, _grid(100), rate=0.3)
    first = a.perceive("r1", (300, 200), "uheli", 5.0)
    for robot in ("r9", "r2", "r5"):
        b.perceive(robot, (350, 250), "uav", 3.0)
    assert b.perceive("r1", (300, 200), "uheli", 5.0) == first


def test_bad_perception_calls_are_named(tmp_path) -> None:
    """Unknown platforms, malformed positions and NaN times raise WorldError."""
    built = world(tmp_path, _grid(3))
    with pytest.raises(WorldError, match="platform"):
        built.perceive("r", (0, 0), "submarine", 0.0)
    with pytest.raises(WorldError, match="position"):
        built.perceive("r", ("a", None), "uav", 0.0)
    with pytest.raises(WorldError, match="position"):
        built.perceive("r", (math.nan, 0.0), "uav", 0.0)
    with pytest.raises(WorldError, match="time"):
        built.perceive("r", (0, 0), "uav", math.inf)


def test_perceive_matches_a_brute_force_oracle_on_the_hard_plant() -> None:
    """Vectorised perception sees exactly the features a plain loop finds in range and present."""
    from ltlswarm.planners.world import World

    from helpers.world_helpers import SCENARIOS

    built = World.from_config(SCENARIOS / "plant_hard.toml", domain())
    built.apply(
        "liquid_spray",
        "water",
        next(
            f.feature_id
            for f in built.features.values()
            if f.type == "alkane_gas_flame" and f.appear_s == 0.0
        ),
        ["g1_uav1"],
        5.0,
    )
    for robot, platform, (x, y), now in [
        ("g1_uheli1", "uheli", (300, 300), 100.0),
        ("g2_uav1", "uav", (700, 200), 400.0),
        ("g3_dog1", "dog", (500, 500), 650.0),
    ]:
        reach = built.scenario.perception.range_m[platform]
        status = built.feature_status(now)
        expected = sorted(
            fid
            for fid, f in built.features.items()
            if math.dist(f.position, (x, y)) <= reach
            and f.appear_s <= now
            and status[fid].state in ("active", "available")
        )
        got = sorted(d.feature_id for d in built.perceive(robot, (x, y), platform, now))
        assert got == expected


_DIGEST = """
import hashlib, sys
sys.path.insert(0, {root!r})
from ltlswarm.planners.world import World
world = World.from_config({path!r})
parts = [repr(sorted(world.features.items()))]
for robot in ("g1_uheli1", "g3_uav2", "g5_dog1"):
    parts.append(repr(world.perceive(robot, (520.0, 540.0), "uheli", 300.0)))
print(hashlib.sha256("".join(parts).encode()).hexdigest())
"""


def test_world_is_identical_across_processes_and_hash_seeds() -> None:
    """Two interpreters with different PYTHONHASHSEED build the same plant and detections."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    from helpers.world_helpers import SCENARIOS

    root = str(Path(__file__).resolve().parents[2])
    code = _DIGEST.format(root=root, path=str(SCENARIOS / "plant_hard.toml"))
    digests = set()
    for seed in ("1", "12345"):
        env = {**os.environ, "PYTHONHASHSEED": seed}
        out = subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            env=env,
            timeout=120,
            check=True,
        )
        digests.add(out.stdout.strip())
    assert len(digests) == 1


def test_a_single_robot_id_string_is_one_robot(tmp_path) -> None:
    """apply() given one id as a plain string treats it as one robot, not its characters."""
    built = world(
        tmp_path,
        '[[feature]]\nid = "t"\ntype = "damaged_tank"\nposition = [5.0, 5.0]\n',
        robots={"dog1": "dog"},
    )
    result = built.apply("fixing", "", "t", "dog1", 1.0)
    assert result.ok and result.robots == ("dog1",)


def test_detections_become_valid_observation_messages(tmp_path) -> None:
    """to_observation builds an Observation that survives the msgpack codec round trip."""
    from ltlswarm.planners.world import to_observation
    from ltlswarm.protocols.codec import decode, encode

    built = world(tmp_path, _grid(5), rate=0.0)
    [first, *_] = built.perceive("g1_uav1", (497, 497), "uav", 12.5)
    message = to_observation(first)
    assert message.attributes["feature_id"] == first.feature_id
    assert message.kind == "task" and message.feature_type == "trapped_person"
    assert decode(encode(message)) == message


def test_an_empty_plant_is_quiet(tmp_path) -> None:
    """A plant without features perceives nothing and reports nothing."""
    built = world(tmp_path, "")
    assert built.features == {}
    assert built.perceive("r", (1.0, 2.0), "uheli", 0.0) == []
    assert built.step(10.0) == []
    assert built.snapshot(10.0)["tasks_total"] == 0
    with pytest.raises(WorldError, match="position"):
        built.apply("fixing", "", "x", ["r"], 1.0, positions={"r": (math.inf, 0.0)})
