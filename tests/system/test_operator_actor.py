"""The operator actor (in-memory bus, virtual time): scripted answers with delay, the absent
operator."""

from __future__ import annotations

import asyncio

import pytest

from ltlswarm.actors.operator.actor import OperatorActor
from ltlswarm.actors.runtime.actor import Actor, Envelope
from ltlswarm.protocols.keys import KeySpace
from ltlswarm.protocols.messages import OperatorRequest, OperatorResponse
from ltlswarm.protocols.operator_flow import (
    KIND_SPECS,
    OperatorFlow,
    RequestKind,
    choice_for_decision,
)
from ltlswarm.protocols.operator_script import ScriptedOperator
from ltlswarm.protocols.schema import Message

from helpers.cloud_helpers import Probe, Running, fast_clock, two_sessions

pytestmark = [pytest.mark.virtual_time, pytest.mark.timeout(60)]
SCRIPT = {
    "low_confidence_detection": {"use_truth": True, "delay_s": 3.0},
    "scheme_confirmation": {"choice": "accept", "delay_s": 4.0},
    "infeasible_assignment": {"choice": "drop", "delay_s": 2.0},
    "exploration_failure": {"answer_probability": 0.0},
    "new_task_type": {"delay_s": 40.0},  # slower than its 30 s deadline
}
TRUTH = {"f1": "water", "f2": "foam"}


class Requester(Actor):
    """Asks like an edge does: owns an OperatorFlow, ticks its deadlines, applies defaults."""

    role = "edge"

    def __init__(self, keys: KeySpace, clock) -> None:
        super().__init__("asker", keys=keys, clock=clock)
        self.flow = OperatorFlow({"scheme_confirmation": 10.0, "exploration_failure": 5.0})
        self.resolved = []
        self.refused = []
        self.asked: set[str] = set()

    async def on_start(self) -> None:
        self.listen(self.keys.operator_responses("g1"), OperatorResponse)
        self.every(0.05, self._tick)

    def _tick(self) -> None:
        self.resolved += self.flow.tick(self.now())

    def ask(self, request_id: str, kind: str, subject: str = "s", prompt: str = "?") -> None:
        opened = self.flow.open(request_id, kind, "g1", self.now())
        self.asked.add(request_id)
        self.publish(self.keys.operator_requests("g1"), OperatorRequest(
            request_id=request_id, group_id="g1", kind=kind, prompt=prompt, subject=subject,
            time=opened.created_at, options=opened.options, deadline=opened.deadline))

    async def on_receive(self, envelope: Envelope) -> Message | None:
        msg = envelope.message
        if isinstance(msg, OperatorResponse) and msg.request_id in self.asked:
            choice = msg.choice or choice_for_decision(
                self.flow._entry(msg.request_id).request.kind, msg.decision)
            outcome = self.flow.answer(msg.request_id, choice, self.now())
            if outcome.applied_default is not None:
                self.resolved.append(outcome.applied_default)
            if outcome.accepted:
                self.resolved.append(outcome.resolution)
            else:
                self.refused.append((msg.request_id, outcome.note))
        return None


@pytest.fixture
async def setup():
    keys = KeySpace("op-test")
    clock = fast_clock(10.0)
    async with two_sessions() as (first, second):
        running = Running()
        probe = running.start(Probe(keys, clock), second)
        asker = running.start(Requester(keys, clock), second)
        await asyncio.sleep(0.2)
        try:
            yield keys, clock, first, probe, asker, running
        finally:
            await running.stop_all()


async def test_scripted_answers_after_the_reaction_delay(setup):
    """Each kind gets the script's choice, `delay_s` simulated seconds after the request."""
    keys, clock, bus, probe, asker, running = setup
    script = ScriptedOperator.from_config(SCRIPT, seed=3)
    operator = running.start(OperatorActor(keys=keys, clock=clock, script=script), bus)
    await asyncio.sleep(0.3)
    asker.ask("r1", "scheme_confirmation")
    asker.ask("r2", "infeasible_assignment")
    responses = await probe.until(lambda: len(probe.of(OperatorResponse)) == 2 and
                                  probe.of(OperatorResponse))
    by_id = {r.request_id: r for r in responses}
    requests = {r.request_id: r for r in probe.of(OperatorRequest)}
    assert (by_id["r1"].choice, by_id["r1"].decision) == ("accept", "accept")
    assert (by_id["r2"].choice, by_id["r2"].decision) == ("drop", "reject")
    for request_id, delay in (("r1", 4.0), ("r2", 2.0)):
        waited = by_id[request_id].time - requests[request_id].time
        assert delay - 0.2 <= waited <= delay + 2.0
    await probe.until(lambda: len(asker.resolved) == 2)
    assert {r.by for r in asker.resolved} == {"operator"}
    assert operator.status_detail()["answered"] == "2"


async def test_truth_corrects_low_confidence_detections(setup):
    """use_truth: right guess confirms, wrong guess reclassifies to the truth, unknown rejects."""
    keys, clock, bus, probe, asker, running = setup
    script = ScriptedOperator.from_config(SCRIPT)
    running.start(OperatorActor(keys=keys, clock=clock, script=script, truth=TRUTH.get), bus)
    await asyncio.sleep(0.3)
    asker.ask("d1", "low_confidence_detection", "f1", "Is this water? type=water")
    asker.ask("d2", "low_confidence_detection", "f2", "Detected type=water (0.41)")
    asker.ask("d3", "low_confidence_detection", "f9", "type=water")
    responses = await probe.until(lambda: len(probe.of(OperatorResponse)) == 3 and
                                  probe.of(OperatorResponse))
    by_id = {r.request_id: r for r in responses}
    assert by_id["d1"].choice == "confirm"
    assert (by_id["d2"].choice, by_id["d2"].decision) == ("reclassify", "edit")
    assert by_id["d2"].edits == {"feature_type": "foam"}
    assert (by_id["d3"].choice, by_id["d3"].decision) == ("reject", "reject")


async def test_absent_operator_lets_the_requester_apply_defaults(setup):
    """Policy absent: nothing is answered; at each deadline the requester's default applies."""
    keys, clock, bus, probe, asker, running = setup
    operator = running.start(OperatorActor(keys=keys, clock=clock, script=None), bus)
    await asyncio.sleep(0.3)
    asker.ask("a1", "scheme_confirmation")
    asker.ask("a2", "exploration_failure")
    await probe.until(lambda: len(asker.resolved) == 2, timeout=5.0)
    assert not probe.of(OperatorResponse)
    resolved = {r.request_id: r for r in asker.resolved}
    assert resolved["a1"].by == resolved["a2"].by == "default"
    assert resolved["a1"].choice == KIND_SPECS[RequestKind.SCHEME_CONFIRMATION].default
    assert resolved["a2"].choice == "backup_scheme"
    assert resolved["a1"].latency_s >= 10.0 and resolved["a2"].latency_s >= 5.0
    assert sorted(operator.silent) == ["a1", "a2"]
    assert operator.status_detail()["policy"] == "absent"


async def test_silent_and_late_answers_leave_the_default_in_place(setup):
    """answer_probability 0 never answers; an answer after the deadline is refused."""
    keys, clock, bus, probe, asker, running = setup
    script = ScriptedOperator.from_config(SCRIPT)
    running.start(OperatorActor(keys=keys, clock=clock, script=script), bus)
    await asyncio.sleep(0.3)
    asker.ask("x1", "exploration_failure")
    asker.ask("x2", "new_task_type")  # deadline 30 s, the script answers after 40 s
    await probe.until(lambda: probe.of(OperatorResponse), timeout=8.0)
    assert [r.request_id for r in probe.of(OperatorResponse)] == ["x2"]
    await probe.until(lambda: asker.refused)
    resolved = {r.request_id: r for r in asker.resolved}
    assert resolved["x1"].by == resolved["x2"].by == "default"
    assert resolved["x2"].choice == "approve"
    assert "default" in asker.refused[0][1]


async def test_other_kinds_and_other_groups(setup):
    """Kinds outside the trigger points get the first option; other groups are not heard."""
    keys, clock, bus, probe, _asker, running = setup
    script = ScriptedOperator.from_config(SCRIPT)
    operator = running.start(
        OperatorActor(keys=keys, clock=clock, script=script, groups=("g1",)), bus)
    await asyncio.sleep(0.3)
    probe.publish(keys.operator_requests("g1"), OperatorRequest(
        request_id="k1", group_id="g1", kind="acknowledge", prompt="ok?", subject="x",
        time=probe.now(), options=("ok", "later")))
    probe.publish(keys.operator_requests("g2"), OperatorRequest(
        request_id="k2", group_id="g2", kind="scheme_confirmation", prompt="?", subject="x",
        time=probe.now()))
    responses = await probe.until(lambda: probe.of(OperatorResponse))
    await asyncio.sleep(0.8)
    assert [(r.request_id, r.choice, r.decision) for r in probe.of(OperatorResponse)] == [
        ("k1", "ok", "accept")]
    assert responses[0].time - probe.of(OperatorRequest)[0].time >= 4.5
    assert set(operator.requests) == {"k1"}
