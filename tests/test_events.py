"""Adaptation events and module timings the cores raise (`CloudBase.raise_event`,
`EdgeBase.raise_event`, `Core.timing`): where they go, and ids that a restart never repeats."""

from __future__ import annotations

from ltlswarm.actors.cloud.actor import CloudActor
from ltlswarm.actors.edge.actor import EdgeActor
from ltlswarm.planners.cloud.base import MAX_DETAIL, Persist
from ltlswarm.planners.edge.base import EdgeSettings
from ltlswarm.planners.effects import Publish
from ltlswarm.protocols.messages import AdaptationEvent
from ltlswarm.protocols.mission import ModuleTiming

from helpers.cloud_helpers import cloud_settings, domain, fast_clock, small_swarm

ROSTER = small_swarm("events")


def _cloud(tmp_path) -> CloudActor:
    """A cloud actor as a (re)start makes it (not running: its core is all we use)."""
    return CloudActor(ROSTER, cloud_settings(ROSTER), store_path=tmp_path / "cloud.sqlite",
                      clock=fast_clock())


def _edge() -> EdgeActor:
    settings = EdgeSettings(domain=domain(), generator=None,
                            robot_types={r.robot_id: r.robot_type for r in ROSTER.robots})
    return EdgeActor(ROSTER.edges[0], ROSTER, settings, clock=fast_clock())


def _events(effects: list) -> list[tuple[str, AdaptationEvent]]:
    return [(e.key, e.message) for e in effects
            if isinstance(e, Publish) and isinstance(e.message, AdaptationEvent)]


def test_cloud_events_are_published_by_kind_logged_and_unique_across_restarts(tmp_path):
    """Cloud events go out on event/<kind> and to the store, cut and timed; no id repeats."""
    first = _cloud(tmp_path).core
    first.now = -3.0
    first.raise_event("edge_failure", "edge-g1", "x" * (MAX_DETAIL + 50), "g1")
    first.raise_event("edge_recovered", "edge-g1", "back")
    effects = first.take_effects()
    restarted = _cloud(tmp_path).core
    restarted.raise_event("edge_failure", "edge-g1", "gone")
    events = _events(effects) + _events(restarted.take_effects())
    keys = ROSTER.keys
    assert [key for key, _ in events] == [keys.event("edge_failure"),
                                          keys.event("edge_recovered"),
                                          keys.event("edge_failure")]
    one, two, again = (event for _, event in events)
    assert len({one.event_id, two.event_id, again.event_id}) == 3
    assert len(one.detail) == MAX_DETAIL and one.group_id == "g1" and two.group_id == ""
    assert one.time == 0.0 and one.source == "cloud"
    logged = [e.events for e in effects if isinstance(e, Persist) and e.events]
    assert [(kind, data["subject"]) for (_, kind, _, data), in logged] == [
        ("edge_failure", "edge-g1"), ("edge_recovered", "edge-g1")]


def test_edge_events_are_of_its_group_and_unique_across_restarts():
    """An edge's events carry its group; a restarted edge repeats no id."""
    first, restarted = _edge().core, _edge().core
    first.raise_event("robot_failure", "g1_uav0", "gone")
    restarted.raise_event("robot_failure", "g1_uav0", "gone")
    events = _events(first.take_effects()) + _events(restarted.take_effects())
    assert [key for key, _ in events] == [ROSTER.keys.event("robot_failure")] * 2
    assert events[0][1].event_id != events[1][1].event_id
    assert {e.group_id for _, e in events} == {"g1"} and {e.source for _, e in events} == {
        "edge-g1"}


def test_timings_go_to_the_actors_metrics_key_with_no_negative_duration(tmp_path):
    """A module timing is one ModuleTiming on metrics/<actor id>, never negative, counted."""
    cloud = _cloud(tmp_path).core
    cloud.timing("task_allocation", "new_task_instance", -0.5)
    (effect,) = cloud.take_effects()
    assert isinstance(effect, Publish) and effect.key == ROSTER.keys.metrics("cloud")
    timing = effect.message
    assert isinstance(timing, ModuleTiming)
    assert (timing.module, timing.trigger, timing.duration_s) == (
        "task_allocation", "new_task_instance", 0.0)
    assert cloud.module_counts == {"task_allocation": 1}
