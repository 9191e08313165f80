"""A task that waits for its LTL predecessors runs only its observing prefix (inspection,
exploration); its acting steps wait until the predecessors are completed."""

from __future__ import annotations

import pytest

from ltlswarm.actors.deploy.builder import MissionSetup
from ltlswarm.actors.deploy.parts import edge_actor
from ltlswarm.planners.edge.schemes import acting_steps
from ltlswarm.protocols.rendezvous import RendezvousPlan

from helpers.edge_rig import edge_rig
from helpers.mission_helpers import feature, small_scenario

OBSERVING = ("inspection", "local_exploration")


def step(sid: str, skill: str, *after: str) -> dict:
    return {"id": sid, "skill": skill, "after": list(after)}


def test_the_observing_prefix_runs_and_everything_from_the_first_action_waits() -> None:
    """Inspect and explore (in parallel) may run; the spray, and the monitoring after it,
    wait; an inspection after the spray waits too (a predecessor acts)."""
    scheme = [step("i", "inspection"), step("e", "local_exploration"),
              step("s", "gas_spray", "i", "e"), step("m", "monitoring", "s"),
              step("i2", "inspection", "s")]
    assert acting_steps(scheme, OBSERVING) == ("s", "m", "i2")


def test_nothing_observing_means_everything_waits_and_no_skills_hold_all() -> None:
    """A scheme that starts by acting waits whole; without preparatory skills all waits."""
    scheme = [step("r", "rescue"), step("i", "inspection", "r")]
    assert acting_steps(scheme, OBSERVING) == ("r", "i")
    assert acting_steps([step("i", "inspection")], ()) == ("i",)
    assert acting_steps([], OBSERVING) == ()


def test_predecessors_outside_the_list_do_not_hold_a_step() -> None:
    """A regenerated scheme whose done prefix was left out: the kept inspection may run."""
    assert acting_steps([step("i", "inspection", "gone"), step("f", "fixing", "i")],
                        OBSERVING) == ("f",)


@pytest.mark.virtual_time
async def test_a_waiting_task_prepares_but_does_not_act_before_its_predecessor(tmp_path):
    """f003 waits for f001 (S1: rescue first). Seen first, f003 is generated and inspected
    at once, reports no `running` and finishes no acting step until f001 has started;
    its `running` then names f001 as seen started."""
    features = (feature("f001", "trapped_person", 150, 150)
                + feature("f002", "water", 160, 150)
                + feature("f003", "alkane_gas_flame", 300, 300))
    async with edge_rig(small_scenario(tmp_path, features)) as rig:
        rig.cloud.precedence["f003"] = ("f001",)
        rig.see("g1_uav1", "f003", "alkane_gas_flame", 300, 300)

        def done_of(task: str) -> set[str]:
            return {sid for sid, state in rig.core.dispatcher.state.items()
                    if state == "done" and sid.startswith(task + ".")}

        await rig.until(lambda: any(".step_1" in s for s in done_of("f003")), within=15.0)
        skills = {rig.core.dispatcher.subtasks[s].skill for s in done_of("f003")}
        assert skills <= set(rig.setup.domain.preparatory_skills), skills
        assert rig.core.dispatcher.held, "the acting steps are held"
        assert "running" not in [s.state for s in rig.cloud.statuses if s.task_id == "f003"]
        rig.see("g1_uav1", "f001", "trapped_person", 150, 150)
        await rig.until(lambda: rig.cloud.states().get("f003") == "completed", within=30.0)
        order = [(s.task_id, s.state) for s in rig.cloud.statuses]
        assert order.index(("f001", "running")) < order.index(("f003", "running"))
        (running,) = [s for s in rig.cloud.statuses if (s.task_id, s.state) == ("f003", "running")]
        assert running.after_done == ("f001",)  # what the cloud may wait for (links down)
        assert rig.counts("subtask_generation", "group_plan") == 2  # once per task


def test_the_dispatch_objective_and_aging_come_from_the_run_table(tmp_path) -> None:
    """`[run] dispatch_objective` / `dispatch_aging_s` reach the dispatcher; a bad
    objective is refused when the edge is built, naming the setting."""
    def edge_of(run: str):
        path = small_scenario(tmp_path, feature("f001", "water", 10, 10), extra=run)
        setup = MissionSetup.load(path)
        return edge_actor(setup, setup.roster.edges[0], RendezvousPlan()).core

    default = edge_of("")
    assert not default.dispatcher.options.weighted_ends_first
    assert default.dispatcher.aging_s is None
    tuned = edge_of('[run]\ndispatch_objective = "weighted_ends"\ndispatch_aging_s = 45\n')
    assert tuned.dispatcher.options.weighted_ends_first and tuned.dispatcher.aging_s == 45.0
    with pytest.raises(ValueError, match="dispatch_objective must be"):
        edge_of('[run]\ndispatch_objective = "fastest"\n')
