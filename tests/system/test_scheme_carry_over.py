"""A regenerated scheme leaves out the steps its task already did (hand-checked DAGs)."""

from __future__ import annotations

from typing import Any

import pytest

from ltlswarm.planners.edge.schemes import without_done_steps

from helpers.edge_rig import edge_rig
from helpers.mission_helpers import feature, small_scenario


def step(sid: str, skill: str, after: tuple[str, ...] = (), layer: int = 0, **extra: Any) -> dict:
    return {
        "id": sid,
        "skill": skill,
        "after": list(after),
        "layer": layer,
        "scheme": "s2",
        "resource": extra.get("resource"),
        "kind": extra.get("kind", "action"),
    }


CHAIN = [
    step("i", "inspection"),
    step("t", "treatment", ("i",), 1, resource="oxygen"),
    step("r", "rescue", ("t",), 2),
    step("m", "monitoring", ("r",), 3),
]


def test_a_done_prefix_is_left_out_and_the_rest_loses_those_predecessors() -> None:
    """Inspection and treatment were done: rescue waits for nothing, monitoring for rescue."""
    kept, dropped = without_done_steps(CHAIN, [("inspection", None), ("treatment", "oxygen")])
    assert dropped == ["i", "t"]
    assert [(s["id"], s["after"]) for s in kept] == [("r", []), ("m", ["r"])]


def test_a_step_after_a_step_still_to_do_runs_again() -> None:
    """Monitoring was done before, but its predecessor rescue was not: it runs again."""
    kept, dropped = without_done_steps(CHAIN, [("inspection", None), ("monitoring", None)])
    assert dropped == ["i"] and [s["id"] for s in kept] == ["t", "r", "m"]


def test_resource_and_count_must_match() -> None:
    """Treatment with another resource is other work; one done inspection covers one step."""
    twice = [
        step("i1", "inspection"),
        step("i2", "inspection"),
        step("r", "rescue", ("i1", "i2"), 1),
    ]
    kept, dropped = without_done_steps(twice, [("inspection", None)])
    assert dropped == ["i1"] and [s["id"] for s in kept] == ["i2", "r"]
    kept, dropped = without_done_steps(CHAIN, [("inspection", None), ("treatment", "antidote")])
    assert dropped == ["i"]


def test_searches_run_again_and_a_scheme_is_never_emptied() -> None:
    """An exploration step is never left out; a scheme done entirely keeps its last step."""
    search = [
        step("e", "uav_exploration", kind="exploration", resource="water"),
        step("s", "liquid_spray", ("e",), 1, resource="water"),
    ]
    kept, dropped = without_done_steps(search, [("uav_exploration", "water")])
    assert dropped == [] and len(kept) == 2
    done = [("inspection", None), ("treatment", "oxygen"), ("rescue", None), ("monitoring", None)]
    kept, dropped = without_done_steps(CHAIN, done)
    assert (
        dropped == ["i", "r", "t"] and [s["id"] for s in kept] == ["m"] and kept[0]["after"] == []
    )


def test_each_scheme_of_a_batch_is_judged_on_its_own() -> None:
    """Two alternative schemes both start with inspection: each leaves its own out."""
    other = [
        {**s, "id": "b." + s["id"], "scheme": "s3", "after": ["b." + a for a in s["after"]]}
        for s in CHAIN
    ]
    kept, dropped = without_done_steps(CHAIN + other, [("inspection", None)])
    assert dropped == ["i", "b.i"] and len(kept) == 6


@pytest.mark.virtual_time
async def test_regenerated_scheme_does_not_inspect_again(tmp_path) -> None:
    """A gas flame is inspected while its searches fail; water then turns up, the schemes
    are regenerated, and the new scheme goes on from the inspection already done."""
    def searches_fail(dispatch):  # type: ignore[no-untyped-def]
        if dispatch.subtask.skill.endswith("exploration"):
            return "failed", f"exploration_timeout: no {dispatch.subtask.resource} found"
        return "succeeded", ""

    path = small_scenario(tmp_path, feature("f003", "alkane_gas_flame", 300, 300))
    async with edge_rig(path, policy=searches_fail, delay=0.3) as rig:
        edge = rig.core
        rig.see("g1_uav1", "f003", "alkane_gas_flame", 300, 300)

        def inspected() -> bool:
            task = edge.tasks.get("f003")
            return task is not None and any(
                skill == "inspection" and edge.dispatcher.state.get(sid) == "done"
                for sid, (skill, _, _) in task.steps.items()
            )

        await rig.until(inspected, within=20.0)
        rounds = edge.tasks["f003"].generation_round
        rig.see("g1_uav1", "f010", "water", 310, 300)
        await rig.until(lambda: edge.tasks["f003"].generation_round > rounds, within=20.0)
        task = edge.tasks["f003"]
        await rig.until(lambda: any(f"r{task.generation_round}" in s for s in task.steps), 20.0)
        newest = [s for s in task.steps if f"r{task.generation_round}." in s]
        if not newest:
            pytest.fail(f"no subtask of round {task.generation_round}: {sorted(task.steps)}")
        skills = {task.steps[s][0] for s in newest}
        assert "inspection" not in skills and skills  # the rest of the work, not the start
