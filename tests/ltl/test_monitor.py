"""Monitor on hand-written completed-task traces for the paper's S1 mission."""

from __future__ import annotations

import math

import pytest

from ltlswarm.planners.ltl import MissionAutomata, Monitor
from ltlswarm.planners.ltl.examples import paper_example

S1 = paper_example().formula


@pytest.fixture(scope="module")
def s1() -> MissionAutomata:
    return MissionAutomata.from_formula(S1)


def _statuses(mission: MissionAutomata, trace: list) -> list[tuple[str, float]]:
    monitor = Monitor(mission)
    return [(s.status, s.distance) for s in (monitor.record(x) for x in trace)]


def test_rescue_completed_and_monitored_is_satisfied(s1: MissionAutomata) -> None:
    """Trapped person found and inspected, then rescued under monitoring: satisfied."""
    statuses = _statuses(s1, [{"tp", "insp"}, {"res", "monitor"}])
    assert statuses[0][0] == "pending" and statuses[0][1] > 0
    assert statuses[-1] == ("satisfied", 0.0)


def test_pending_rescue_reports_a_finite_distance(s1: MissionAutomata) -> None:
    """A reported trapped person alone: pending, one letter away in exactly three conjuncts."""
    monitor = Monitor(s1)
    status = monitor.record("tp")
    assert status.status == "pending"
    assert 0 < status.distance < math.inf
    # G F monitor, (tp|poi) -> F(insp & F res) and (tp|poi) U (res & monitor) each need one
    # more letter ({insp, res, monitor} discharges all three); the hazard rules need none
    owing = {str(c): d for c, d in zip(s1.conjuncts, s1.distances(monitor.state), strict=True)}
    assert sorted(owing.values()) == [0.0] * 5 + [1.0] * 3 and status.distance == 3.0
    assert owing["G F monitor"] == 1.0 and owing[str(s1.conjuncts[-1])] == 0.0


def test_tank_after_the_rescue_is_pending_until_repaired(s1: MissionAutomata) -> None:
    """Rescue, then tank: pending after cooling, satisfied once repaired and monitored."""
    trace = [
        {"tp", "insp"}, {"res", "monitor"},
        {"tank", "insp", "res", "monitor"},
        {"cool", "res", "monitor"},
        {"repair", "res", "monitor"},
    ]
    statuses = _statuses(s1, trace)
    assert [s for s, _ in statuses] == [
        "pending", "satisfied", "pending", "pending", "satisfied"]
    assert 0 < statuses[2][1] < math.inf and 0 < statuses[3][1] < math.inf
    # after tank one letter {cool, repair, monitor} would finish it; after cool, {repair, monitor}
    assert statuses[2][1] == statuses[3][1] == 1.0


def test_tank_repair_before_a_pending_rescue_is_violated(s1: MissionAutomata) -> None:
    """tp reported, then a tank repair while the rescue is pending: violated at once."""
    assert _statuses(s1, ["tp", "repair"])[-1] == ("violated", math.inf)
    assert _statuses(s1, ["tp", {"tank", "insp"}])[-1] == ("violated", math.inf)


def test_violation_is_final(s1: MissionAutomata) -> None:
    """Once violated, no later letter brings the mission back."""
    monitor = Monitor(s1)
    monitor.record("tp")
    monitor.record("repair")
    for letter in [{"res", "monitor"}, "tp", {"tp", "insp"}, {"res", "monitor"}]:
        assert monitor.record(letter).status == "violated"


def test_high_voltage_fire_without_inspection_is_violated(s1: MissionAutomata) -> None:
    """hvf requires insp at the same step (hvf -> insp & ...)."""
    assert _statuses(s1, [{"hvf", "res", "monitor"}])[-1][0] == "violated"
    ok = _statuses(s1, [{"hvf", "insp", "res", "monitor"}, {"cut", "res", "monitor"},
                        {"ext", "res", "monitor"}])
    assert [s for s, _ in ok] == ["pending", "pending", "satisfied"]


def test_monitor_history_and_initial_status(s1: MissionAutomata) -> None:
    """Before any letter the S1 mission is not violated; history records every letter."""
    monitor = Monitor(s1)
    assert monitor.status().status in {"pending", "satisfied"}
    monitor.record("tp")
    monitor.record({"tp", "insp"})
    assert monitor.history == [frozenset({"tp"}), frozenset({"tp", "insp"})]


def test_malformed_letters_are_rejected_clearly(s1: MissionAutomata) -> None:
    """None, a number or a set with non-names is a TypeError naming the problem."""
    monitor = Monitor(s1)
    with pytest.raises(TypeError, match="proposition name"):
        monitor.record(None)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="proposition names"):
        monitor.record({"tp", 3})  # type: ignore[arg-type]
    assert monitor.history == []
