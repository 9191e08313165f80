"""The parametric monitor vs hand-checked traces and vs the direct semantics per slice."""

from __future__ import annotations

import itertools
import random

import pytest

from ltlswarm.planners.ltl import LtlSyntaxError, parse
from ltlswarm.planners.ltl.parametric import (
    MissionDeclarationError,
    ParametricMonitor,
    declare,
    typed_proposition,
)
from ltlswarm.planners.ltl.semantics import holds_on_lasso

RESCUE_FIRST = "G(found_tp -> (!start_af W (start_tp | ended_tp)))"
RESCUED = "G(found_tp -> F done_tp)"


def monitor(*formulas: str) -> ParametricMonitor:
    return ParametricMonitor(declare(f"m{i}", f) for i, f in enumerate(formulas))


def test_typed_propositions() -> None:
    assert typed_proposition("start_af") == ("start", "af")
    assert typed_proposition("done_h2s") == ("done", "h2s")
    assert typed_proposition("found_tank_top") == ("found", "tank_top")
    assert typed_proposition("start_") is None
    assert typed_proposition("af") is None


def test_a_hazard_started_while_a_known_rescue_waits_is_a_violation() -> None:
    m = monitor(RESCUE_FIRST)
    assert m.record("tp_1", "tp", "found", 10.0) == []
    assert m.record("af_1", "af", "found", 12.0) == []
    assert m.blockers("af_1").predecessors == ("tp_1",)
    broken = m.record("af_1", "af", "start", 20.0)
    assert len(broken) == 1
    violation = broken[0]
    assert violation.binding == (("af", "af_1"), ("tp", "tp_1"))
    assert [e.letter for e in violation.prefix] == ["found_tp", "found_af", "start_af"]
    assert m.verdict("m0").verdict == "violated"


def test_a_wait_for_done_is_told_apart_from_a_wait_for_start() -> None:
    """`!start_fb W (done_lw | ended_lw)`: the basement waits for the live wire to END —
    its start does not lift the block (until_end); the rescue-first rule's partner only
    has to start. Hand-checked on both rules at once."""
    m = monitor("G(found_lw -> (!start_fb W (done_lw | ended_lw)))", RESCUE_FIRST)
    m.record("lw_1", "lw", "found", 1.0)
    m.record("fb_1", "fb", "found", 2.0)
    m.record("tp_1", "tp", "found", 3.0)
    m.record("af_1", "af", "found", 4.0)
    assert m.blockers("fb_1").predecessors == ("lw_1",)
    assert m.blockers("fb_1").until_end == ("lw_1",)
    assert m.blockers("af_1").predecessors == ("tp_1",) and m.blockers("af_1").until_end == ()
    m.record("lw_1", "lw", "start", 5.0)
    assert m.blockers("fb_1").until_end == ("lw_1",)  # started, still blocks
    assert m.record("fb_1", "fb", "start", 6.0)  # a violation
    m2 = monitor("G(found_lw -> (!start_fb W (done_lw | ended_lw)))")
    m2.record("lw_1", "lw", "found", 1.0)
    m2.record("fb_1", "fb", "found", 2.0)
    m2.record("lw_1", "lw", "start", 5.0)
    m2.record("lw_1", "lw", "done", 7.0)
    assert m2.blockers("fb_1") == m2.blockers("no such task")
    assert m2.record("fb_1", "fb", "start", 8.0) == []


def test_an_earlier_report_of_a_start_moves_it_and_cures_the_violation() -> None:
    """The rescue's start was first heard as 105.84 (attested by another report), after the
    hazard's 105.83: a violation. Its own report, heard later, says 105.76: the start moves
    there, the violation is retracted, and the trace keeps one start, at the earlier time."""
    m = monitor(RESCUE_FIRST)
    m.record("h", "af", "found", 68.7)
    m.record("p", "tp", "found", 82.6)
    assert m.record("p", "tp", "start", 105.84) == []
    (broken,) = m.record("h", "af", "start", 105.83)
    assert m.record("p", "tp", "start", 105.76) == []
    assert m.take_retracted() == [broken] and m.violations == []
    starts = [(e.task_id, e.time) for e in m.trace if e.kind == "start"]
    assert starts == [("p", 105.76), ("h", 105.83)]
    assert m.record("p", "tp", "start", 110.0) == []  # a later repeat changes nothing
    assert [e.time for e in m.trace if e.task_id == "p" and e.kind == "start"] == [105.76]


def test_an_earlier_report_of_a_hazards_start_can_break_a_rule() -> None:
    """Moved earlier, before the rescue it must follow started: the binding breaks then,
    and the violation's prefix ends at the moved start; a start never moves before the
    find it follows."""
    m = monitor(RESCUE_FIRST)
    m.record("r", "tp", "found", 10.0)
    m.record("h", "af", "found", 12.0)
    m.record("r", "tp", "start", 25.0)
    assert m.record("h", "af", "start", 30.0) == []
    (broken,) = m.record("h", "af", "start", 20.0)
    assert broken.event.time == 20.0 and broken.prefix[-1].letter == "start_af"
    assert [e.letter for e in broken.prefix] == ["found_tp", "found_af", "start_af"]
    m.record("h", "af", "start", 1.0)
    assert [e.time for e in m.trace if e.task_id == "h" and e.kind == "start"] == [12.0]


def test_a_hazard_after_the_rescue_started_is_kept() -> None:
    m = monitor(RESCUE_FIRST)
    m.record("tp_1", "tp", "found", 10.0)
    m.record("af_1", "af", "found", 12.0)
    m.record("tp_1", "tp", "start", 15.0)
    assert m.blockers("af_1").predecessors == ()
    assert m.record("af_1", "af", "start", 20.0) == []
    m.record("af_1", "af", "done", 40.0)
    assert m.verdict("m0").verdict == "pending"  # tp_1 still open
    m.record("tp_1", "tp", "done", 50.0)
    assert m.verdict("m0").verdict == "satisfied"


def test_hazard_work_begun_before_the_rescue_was_found_breaks_nothing() -> None:
    """The rule is an event response: it binds from the rescue's discovery on."""
    m = monitor(RESCUE_FIRST)
    m.record("af_1", "af", "found", 1.0)
    m.record("af_1", "af", "start", 2.0)
    assert m.record("tp_1", "tp", "found", 3.0) == []
    m.close()
    assert m.verdict("m0").verdict == "satisfied"


def test_an_ended_rescue_releases_the_hazard_and_a_failed_obligation_is_unmet() -> None:
    m = monitor(RESCUE_FIRST, RESCUED)
    m.record("tp_1", "tp", "found", 0.0)
    m.record("af_1", "af", "found", 0.0)
    m.record("tp_1", "tp", "ended", 5.0)
    assert m.blockers("af_1").predecessors == ()
    assert m.record("af_1", "af", "start", 6.0) == []
    m.close()
    assert m.verdict("m0").verdict == "satisfied"
    rescued = m.verdict("m1")
    assert rescued.verdict == "unmet" and rescued.violations == ()
    assert rescued.unmet[0].binding == (("tp", "tp_1"),)


def test_a_late_report_is_placed_by_its_time() -> None:
    """The rescue's start arrives after the hazard's but happened before it."""
    m = monitor(RESCUE_FIRST)
    m.record("tp_1", "tp", "found", 0.0)
    m.record("af_1", "af", "found", 1.0)
    assert m.record("tp_1", "tp", "start", 5.0) == []
    # arrives later, happened earlier than something already read: replayed in order
    m.record("af_1", "af", "start", 7.0)
    m.record("tp_1", "tp", "done", 6.0)
    assert m.violations == []
    m2 = monitor(RESCUE_FIRST)
    m2.record("tp_1", "tp", "found", 0.0)
    m2.record("af_1", "af", "found", 1.0)
    m2.record("tp_1", "tp", "start", 9.0)
    # the hazard started at 7 (before the rescue's 9) but is heard after it
    broken = m2.record("af_1", "af", "start", 7.0)
    assert [v.event.task_id for v in broken] == ["af_1"]


def test_a_rule_that_can_no_longer_be_kept_is_named() -> None:
    m = monitor("G(found_tp -> F done_tp) & G(found_af -> (!start_af U done_tp))")
    m.record("tp_1", "tp", "found", 0.0)
    m.record("af_1", "af", "found", 1.0)
    m.record("tp_1", "tp", "ended", 2.0)
    blocked = m.blockers("af_1")
    assert blocked.predecessors == ()
    assert len(blocked.unkeepable) == 1 and "tp=tp_1" in blocked.unkeepable[0]


def test_bindings_are_made_per_pair_whenever_the_instances_come() -> None:
    m = monitor(RESCUE_FIRST)
    for i in range(3):
        m.record(f"tp_{i}", "tp", "found", float(i))
    for j in range(4):
        m.record(f"af_{j}", "af", "found", 10.0 + j)
    assert m.binding_count() == 12
    assert set(m.blockers("af_0").predecessors) == {"tp_0", "tp_1", "tp_2"}
    m.record("tp_1", "tp", "start", 20.0)
    assert set(m.blockers("af_0").predecessors) == {"tp_0", "tp_2"}


def test_adding_a_mission_judges_the_past_and_withdrawing_forgets_it() -> None:
    m = monitor()
    m.record("tp_1", "tp", "found", 0.0)
    m.record("af_1", "af", "found", 0.0)
    m.record("af_1", "af", "start", 1.0)
    broken = m.add(declare("late", RESCUE_FIRST))
    assert len(broken) == 1 and broken[0].mission == "late"
    m.withdraw("late")
    assert m.violations == [] and m.binding_count() == 0
    with pytest.raises(KeyError):
        m.verdict("late")


def test_repeats_and_events_after_the_end_are_ignored() -> None:
    m = monitor(RESCUED)
    m.record("tp_1", "tp", "found", 0.0)
    m.record("tp_1", "tp", "start", 1.0)
    m.record("tp_1", "tp", "start", 2.0)
    m.record("tp_1", "tp", "done", 3.0)
    m.record("tp_1", "tp", "ended", 4.0)
    assert [e.kind for e in m.trace] == ["found", "start", "done"]
    with pytest.raises(ValueError, match="is a tp"):
        m.record("tp_1", "af", "start", 5.0)
    with pytest.raises(ValueError, match="finite"):
        m.record("tp_2", "tp", "start", float("nan"))
    with pytest.raises(ValueError, match="unknown event"):
        m.record("tp_2", "tp", "begun", 1.0)  # type: ignore[arg-type]


@pytest.mark.parametrize(("formula", "message"), [
    ("G(found_tp -> F af)", "'af' is not <event>_<type>"),
    ("G(found_xx -> F done_xx)", "unknown task type 'xx'"),
    ("true", "demands nothing"),
    ("G(found_tp -> F(done_af & done_hvf & done_h2s))", "at most 3"),
])
def test_bad_declarations_are_refused_with_the_reason(formula: str, message: str) -> None:
    with pytest.raises(MissionDeclarationError, match=message):
        declare("bad", formula, {"tp", "af", "hvf", "h2s"})


def test_a_formula_that_does_not_parse_names_the_column() -> None:
    with pytest.raises(LtlSyntaxError) as caught:
        declare("bad", "G(found_tp -> )")
    assert caught.value.column == 15


RULES = [
    RESCUE_FIRST,
    RESCUED,
    "G(found_af -> F(start_af & F done_af))",
    "G(found_htlf -> (!start_htlf U (done_af | ended_af)))",
    "(!done_tp U done_af) | G !found_af",
]
KINDS = ("start", "done", "ended")


def _random_trace(rng: random.Random) -> list[tuple[str, str, str, float]]:
    events = []
    for task_type in ("tp", "af", "htlf"):
        for n in range(rng.randint(0, 2)):
            task_id = f"{task_type}_{n}"
            t = rng.uniform(0, 10)
            events.append((task_id, task_type, "found", t))
            for kind in rng.sample(KINDS, rng.randint(0, 2)):
                t += rng.uniform(0, 5)
                events.append((task_id, task_type, kind, t))
    rng.shuffle(events)  # arrival order differs from time order
    return events


@pytest.mark.parametrize("seed", range(60))
def test_verdicts_agree_with_the_direct_semantics_on_every_slice(seed: int) -> None:
    """Oracle: each binding's slice judged by `holds_on_lasso` (no automaton), and every
    instantiation the monitor should have made counted independently."""
    rng = random.Random(seed)
    formula = rng.choice(RULES)
    m = monitor(formula)
    for task_id, task_type, kind, time in _random_trace(rng):
        m.record(task_id, task_type, kind, time)  # type: ignore[arg-type]
    m.close()
    parsed = parse(formula)
    rule = m.missions["m0"].rules[0]
    pools = [[i for i, inst in m.instances.items() if inst.task_type == t] for t in rule.types]
    expected = set(itertools.product(*pools))
    seen = set()
    for judged in m.bindings("m0"):
        ids = tuple(task for _, task in judged.binding)
        seen.add(ids)
        letters = [{e.letter} for e in judged.slice]
        accepted = holds_on_lasso(parsed, letters, [set()])
        if judged.verdict == "violated":
            assert not accepted
            # no continuation of the offending prefix helps: try every short one
            names = sorted(parsed.propositions())
            for continuation in itertools.product([*names, ""], repeat=2):
                word = [*letters, *({c} if c else set() for c in continuation)]
                assert not holds_on_lasso(parsed, word, [set()])
        else:
            assert judged.verdict == ("satisfied" if accepted else "unmet")
    assert seen == expected
