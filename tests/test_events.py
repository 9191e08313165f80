"""EventSource: adaptation events and module timings an actor publishes."""

from __future__ import annotations

from ltlswarm.actors.runtime.events import MAX_DETAIL, EventSource
from ltlswarm.protocols.keys import KeySpace
from ltlswarm.protocols.messages import AdaptationEvent
from ltlswarm.protocols.mission import ModuleTiming


class Reporter(EventSource):
    """An EventSource that records what it publishes."""

    def __init__(self, actor_id: str) -> None:
        self.actor_id, self.keys = actor_id, KeySpace("test")
        self.sent: list[tuple[str, object]] = []

    def now(self) -> float:
        return -3.0  # before the mission's start: reported as 0

    def publish(self, key: str, msg: object) -> None:
        self.sent.append((key, msg))


def test_events_are_numbered_published_by_kind_and_unique_across_restarts() -> None:
    """Each call publishes on event/<kind>; a restarted actor repeats no id; long details
    are cut, the group and time are set."""
    first = Reporter("edge_g1")
    one = first.raise_event("robot_failure", "g1_uav1", "x" * (MAX_DETAIL + 50), "g1")
    two = first.raise_event("robot_recovered", "g1_uav1", "back")
    restarted = Reporter("edge_g1")
    again = restarted.raise_event("robot_failure", "g1_uav1", "gone")
    assert [key for key, _ in first.sent] == [first.keys.event("robot_failure"),
                                               first.keys.event("robot_recovered")]
    assert all(isinstance(msg, AdaptationEvent) for _, msg in first.sent)
    assert len({one.event_id, two.event_id, again.event_id}) == 3
    assert len(one.detail) == MAX_DETAIL and one.group_id == "g1" and two.group_id == ""
    assert one.time == 0.0 and one.source == "edge_g1"


def test_timings_go_to_the_actors_metrics_key_with_no_negative_duration() -> None:
    """report_timing publishes one ModuleTiming on metrics/<actor id>."""
    cloud = Reporter("cloud")
    timing = cloud.report_timing("task_allocation", "new_task_instance", -0.5)
    assert cloud.sent == [(cloud.keys.metrics("cloud"), timing)]
    assert isinstance(timing, ModuleTiming)
    assert (timing.module, timing.trigger, timing.duration_s) == (
        "task_allocation", "new_task_instance", 0.0)
