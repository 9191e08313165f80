"""Instance JSON: parsing, defaults and errors that name the offending field."""

from __future__ import annotations

import json

import pytest

from ltlswarm.planners.allocation.instance import InstanceError, instance_from_data, load_instance

GOOD = {
    "missions": [{"id": "m1", "formula": "F a"}],
    "tasks": [{"id": "t1", "proposition": "a", "site": [1, 2], "duration": 3,
               "skills": ["x"]}],
    "groups": [{"id": "g1", "skills": ["x"], "position": [0, 0], "speed": 2}],
}


def _with(path: list, value: object) -> dict:
    data = json.loads(json.dumps(GOOD))
    target = data
    for key in path[:-1]:
        target = target[key]
    if value is KeyError:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return data


def test_good_instance_round_trips() -> None:
    """A valid instance parses, and to_json parses back to the same instance."""
    parsed = instance_from_data(GOOD)
    assert parsed.tasks[0].site == (1.0, 2.0) and parsed.groups[0].speed == 2.0
    assert instance_from_data(parsed.to_json()) == parsed


def test_skill_ready_round_trips() -> None:
    """`skill_ready` parses to sorted (skill, seconds) pairs, bounds the skills' tasks only,
    and survives to_json."""
    data = _with(["groups", 0, "skill_ready"], {"x": 120, "rescue": 30.5})
    parsed = instance_from_data(data)
    assert parsed.groups[0].skill_ready == (("rescue", 30.5), ("x", 120.0))
    assert parsed.groups[0].ready_for(parsed.tasks[0]) == 120.0  # t1 needs x
    assert instance_from_data(parsed.to_json()) == parsed
    assert instance_from_data(GOOD).groups[0].ready_for(parsed.tasks[0]) == 0.0


def test_type_stands_in_for_proposition() -> None:
    """A task that gives only `type` uses it as its proposition."""
    data = _with(["tasks", 0, "proposition"], KeyError)
    data["tasks"][0]["type"] = "tp"
    assert instance_from_data(data).tasks[0].proposition == "tp"


@pytest.mark.parametrize(
    ("path", "value", "needle"),
    [
        (["tasks", 0, "site"], [1], "tasks[0].site"),
        (["tasks", 0, "duration"], -1, "tasks[0].duration"),
        (["tasks", 0, "duration"], float("nan"), "tasks[0].duration"),
        (["tasks", 0, "proposition"], "a b", "tasks[0].proposition"),
        (["tasks", 0, "proposition"], "G", "tasks[0].proposition"),
        (["groups", 0, "speed"], 0, "groups[0].speed"),
        (["groups", 0, "speed"], 1e-300, "groups[0].speed"),
        (["tasks", 0, "site"], [1e308, 0], "tasks[0].site[0]"),
        (["groups", 0, "position"], [0, -1e8], "groups[0].position[1]"),
        (["tasks", 0, "duration"], 1e300, "tasks[0].duration"),
        (["groups", 0, "available_at"], 1e300, "groups[0].available_at"),
        (["groups", 0, "skill_ready"], {"x": -1}, "groups[0].skill_ready.x"),
        (["groups", 0, "skill_ready"], {"x": "soon"}, "groups[0].skill_ready.x"),
        (["groups", 0, "skill_ready"], [["x", 1]], "groups[0].skill_ready"),
        (["groups", 0, "skill_ready"], {"": 1}, "groups[0].skill_ready"),
        (["tasks", 0, "proposition"], "Fire", "tasks[0].proposition"),
        (["tasks", 0, "proposition"], "V", "tasks[0].proposition"),
        (["groups", 0, "skills"], "x", "groups[0].skills"),
        (["missions", 0, "formula"], "", "missions[0].formula"),
        (["tasks", 0, "id"], None, "tasks[0].id"),
        (["options"], {"eta3": 1}, "options.eta3"),
        (["options"], {"H": 0}, "options.H"),
    ],
)
def test_bad_fields_are_named(path: list, value: object, needle: str) -> None:
    """Each malformed field raises InstanceError whose message names its JSON path."""
    with pytest.raises(InstanceError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        instance_from_data(_with(path, value))


def test_duplicate_ids_and_bad_json() -> None:
    """Duplicate task ids and non-JSON text are rejected with a clear message."""
    data = json.loads(json.dumps(GOOD))
    data["tasks"].append(dict(data["tasks"][0]))
    with pytest.raises(InstanceError, match=r"tasks\[1\]\.id: duplicate"):
        instance_from_data(data)
    with pytest.raises(InstanceError, match="not JSON"):
        load_instance("{missions: ")
    with pytest.raises(InstanceError, match="instance: expected an object"):
        load_instance("[1, 2]")
