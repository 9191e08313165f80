"""The operator request/response table: complete, deadline-driven, late answers never win."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ltlswarm.protocols.operator_flow import (
    FINAL_STATES,
    KIND_SPECS,
    TRANSITIONS,
    FlowEvent,
    OperatorFlow,
    OperatorFlowError,
    RequestKind,
    RequestState,
)
from ltlswarm.protocols.operator_script import ScriptedOperator, ScriptRule


def test_table_defines_every_state_event_pair() -> None:
    """Every state x event has exactly one transition in the table."""
    pairs = set(itertools.product(RequestState, FlowEvent))
    assert set(TRANSITIONS) == pairs


def test_final_states_absorb_every_event() -> None:
    """Once answered or defaulted, no event moves or re-accepts the request."""
    for state in FINAL_STATES:
        for event in FlowEvent:
            transition = TRANSITIONS[(state, event)]
            assert transition.next_state is state and not transition.accepted


def test_every_kind_has_a_timeout_and_a_safe_default_among_its_options() -> None:
    """Each request kind names a positive timeout and a default that is one of its options."""
    assert set(KIND_SPECS) == set(RequestKind)
    for spec in KIND_SPECS.values():
        assert spec.timeout_s > 0
        assert spec.default in spec.options
        assert spec.why_default_is_safe


@pytest.mark.parametrize("kind", list(RequestKind))
def test_timeout_applies_the_safe_default(kind: RequestKind) -> None:
    """A request nobody answers is defaulted at its deadline, not before."""
    flow = OperatorFlow()
    request = flow.open("r1", kind, "g1", now=100.0)
    assert flow.tick(request.deadline - 0.001) == []
    assert flow.state("r1") is RequestState.PENDING
    [resolution] = flow.tick(request.deadline)
    assert resolution.by == "default"
    assert resolution.choice == KIND_SPECS[kind].default
    assert resolution.latency_s == pytest.approx(KIND_SPECS[kind].timeout_s)
    assert flow.state("r1") is RequestState.DEFAULTED
    assert flow.tick(request.deadline + 50) == []


def test_answer_in_time_is_accepted_and_final() -> None:
    """An in-time valid answer resolves the request; a second answer is ignored."""
    flow = OperatorFlow()
    flow.open("r1", "scheme_confirmation", "g2", now=0.0, payload={"task": "t7"})
    outcome = flow.answer("r1", "choose", now=3.0, value=1)
    assert outcome.accepted and outcome.state is RequestState.ANSWERED
    assert outcome.resolution is not None and outcome.resolution.value == 1
    assert outcome.resolution.latency_s == 3.0
    again = flow.answer("r1", "reject", now=4.0)
    assert not again.accepted and flow.resolution("r1").choice == "choose"
    assert flow.tick(1000.0) == []


def test_late_answer_loses_to_the_default() -> None:
    """An answer arriving after the deadline is refused and the default stands."""
    flow = OperatorFlow()
    flow.open("r1", "exploration_failure", "g1", now=0.0)
    outcome = flow.answer("r1", "abandon", now=1000.0)
    assert not outcome.accepted
    assert outcome.applied_default is not None and outcome.applied_default.by == "default"
    assert flow.tick(1001.0) == []
    assert flow.state("r1") is RequestState.DEFAULTED
    assert flow.resolution("r1").choice == "backup_scheme"


def test_invalid_choice_is_rejected_and_request_stays_pending() -> None:
    """A choice that is not an option is refused with the options named."""
    flow = OperatorFlow()
    flow.open("r1", "low_confidence_detection", "g1", now=0.0)
    outcome = flow.answer("r1", "launch_missiles", now=1.0)
    assert not outcome.accepted and "not one of" in outcome.note
    assert flow.state("r1") is RequestState.PENDING
    assert flow.answer("r1", "reject", now=2.0).accepted


def test_bad_use_raises_named_errors() -> None:
    """Unknown kinds, duplicate or unknown ids, NaN times and bad timeouts raise clear errors."""
    flow = OperatorFlow()
    with pytest.raises(OperatorFlowError, match="unknown request kind"):
        flow.open("x", "coffee_break", "g1", now=0.0)
    flow.open("r1", "new_task_type", "g1", now=0.0)
    with pytest.raises(OperatorFlowError, match="already open"):
        flow.open("r1", "new_task_type", "g1", now=0.0)
    with pytest.raises(OperatorFlowError, match="unknown request id"):
        flow.answer("nope", "approve", now=1.0)
    with pytest.raises(OperatorFlowError, match="finite"):
        flow.tick(float("nan"))
    with pytest.raises(OperatorFlowError, match="positive"):
        OperatorFlow({"new_task_type": -1})


def test_custom_timeouts_and_next_deadline() -> None:
    """Configured timeouts override the defaults; next_deadline tells when to tick."""
    flow = OperatorFlow({"scheme_confirmation": 2.0})
    flow.open("a", "scheme_confirmation", "g1", now=10.0)
    flow.open("b", "new_task_type", "g1", now=10.0)
    assert flow.next_deadline() == 12.0
    assert [r.request_id for r in flow.tick(12.0)] == ["a"]
    assert [r.request_id for r in flow.pending()] == ["b"]


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(st.sampled_from(["answer", "bad", "tick"]), st.floats(min_value=0, max_value=60)),
        max_size=12,
    )
)
def test_any_event_sequence_ends_with_at_most_one_resolution(steps: list) -> None:
    """Whatever happens, a request is resolved at most once, by operator or default."""
    flow = OperatorFlow()
    flow.open("r", "infeasible_assignment", "g1", now=0.0)
    resolutions = []
    now = 0.0
    for action, dt in steps:
        now += dt
        if action == "tick":
            resolutions += flow.tick(now)
        else:
            out = flow.answer("r", "wait" if action == "answer" else "???", now)
            if out.accepted:
                resolutions.append(out.resolution)
            if out.applied_default is not None:
                resolutions.append(out.applied_default)
    resolutions += flow.tick(now + 100.0)
    assert len(resolutions) == 1
    assert flow.state("r") in FINAL_STATES
    res = resolutions[0]
    assert (res.by == "operator") == (res.state is RequestState.ANSWERED)


def test_scripted_operator_is_deterministic_and_respects_probability() -> None:
    """The script answers the same way in every run; answer_probability 0 never answers."""
    script = ScriptedOperator.from_config(
        {
            "scheme_confirmation": {"choice": "accept", "delay_s": 4.0},
            "exploration_failure": {"answer_probability": 0.0},
            "new_task_type": {"answer_probability": 0.5},
        },
        seed=3,
    )
    flow = OperatorFlow()
    req = flow.open("s1", "scheme_confirmation", "g1", now=10.0)
    planned = script.plan(req)
    assert planned is not None and planned.choice == "accept" and planned.at == 14.0
    assert script.plan(flow.open("e1", "exploration_failure", "g1", now=0.0)) is None
    answered = [
        script.plan(flow.open(f"n{i}", "new_task_type", "g1", now=0.0)) is not None
        for i in range(400)
    ]
    assert 0.4 < sum(answered) / 400 < 0.6
    again = ScriptedOperator.from_config({"new_task_type": {"answer_probability": 0.5}}, seed=3)
    requests = [flow._entry(f"n{i}").request for i in range(400)]
    assert [again.plan(r) is not None for r in requests] == answered


def test_scripted_operator_uses_truth_to_correct_detections() -> None:
    """With use_truth the script confirms right guesses and reclassifies wrong ones."""
    script = ScriptedOperator({"low_confidence_detection": ScriptRule(use_truth=True)})
    flow = OperatorFlow()
    truth = {"f1": "water", "f2": "trapped_person"}.get
    right = flow.open(
        "a", "low_confidence_detection", "g", 0.0, {"feature_id": "f1", "type_guess": "water"}
    )
    wrong = flow.open(
        "b", "low_confidence_detection", "g", 0.0, {"feature_id": "f2", "type_guess": "foam"}
    )
    ghost = flow.open(
        "c", "low_confidence_detection", "g", 0.0, {"feature_id": "f9", "type_guess": "foam"}
    )
    assert script.plan(right, truth).choice == "confirm"
    planned = script.plan(wrong, truth)
    assert (planned.choice, planned.value) == ("reclassify", "trapped_person")
    assert script.plan(ghost, truth).choice == "reject"
    assert flow.answer("b", planned.choice, planned.at, planned.value).accepted


def test_script_config_errors_are_named() -> None:
    """A script naming an option that does not exist, or an unknown field, is refused."""
    with pytest.raises(OperatorFlowError, match="not one of"):
        ScriptedOperator.from_config({"scheme_confirmation": {"choice": "maybe"}})
    with pytest.raises(OperatorFlowError, match="unknown fields"):
        ScriptedOperator.from_config({"scheme_confirmation": {"mood": "grumpy"}})
    with pytest.raises(OperatorFlowError, match="unknown request kind"):
        ScriptedOperator.from_config({"tea": {}})


def test_decisions_map_to_options_and_back() -> None:
    """accept/edit/reject map onto each kind's options one-to-one; defaults are accept-like."""
    from ltlswarm.protocols.operator_flow import (
        DECISIONS,
        MESSAGE_KINDS,
        choice_for_decision,
        decision_for_choice,
    )

    assert set(MESSAGE_KINDS) == set(RequestKind)
    for kind, spec in KIND_SPECS.items():
        assert [choice_for_decision(kind, d) for d in DECISIONS] == list(spec.options)
        assert [decision_for_choice(kind, c) for c in spec.options] == list(DECISIONS)
        assert decision_for_choice(kind, spec.default) == "accept"
    with pytest.raises(OperatorFlowError, match="decision"):
        choice_for_decision("new_task_type", "shrug")
    with pytest.raises(OperatorFlowError, match="not one of"):
        decision_for_choice("new_task_type", "confirm")


def test_message_kinds_are_valid_operator_request_kinds() -> None:
    """Every mapped kind is one the OperatorRequest message accepts."""
    import typing

    from ltlswarm.protocols.messages import OperatorRequestKind
    from ltlswarm.protocols.operator_flow import MESSAGE_KINDS

    assert set(MESSAGE_KINDS.values()) <= set(typing.get_args(OperatorRequestKind))
