"""The operator actor: answers operator requests with the scenario's scripted policy.

`OperatorActor` listens on operator/<g>/requests (its groups, or every group) and answers
each `OperatorRequest` on operator/<g>/responses with `OperatorResponse`, after the
script's reaction delay in simulated time (`ltlswarm.protocols.operator_script.ScriptedOperator`:
choice, delay, answer probability, use of the world's ground truth for low-confidence
detections). `script=None` is the "absent" operator: it reads requests and never answers,
so the requesters' deadlines apply the safe defaults. The operator only answers: the side
that asked (edge or cloud) owns the request's `OperatorFlow`, its deadline and its default,
and ignores answers that come too late.

Conventions shared with the requesters: `subject` is the id of what is asked about (for a
low-confidence detection the world feature id); a prompt may name the detector's guess as
`type=<feature type>`, which `use_truth` compares with the ground truth. A reclassification
is sent as decision "edit", choice "reclassify", `edits={"feature_type": <true type>}`.
Request kinds outside the five trigger points (acknowledge, review_scheme, ...) are
accepted after the default delay with the first offered option.
"""

from __future__ import annotations

import asyncio
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from ltlswarm.actors.runtime.actor import Actor, Envelope
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.keys import KeySpace
from ltlswarm.protocols.messages import OperatorRequest, OperatorResponse
from ltlswarm.protocols.operator_flow import OperatorFlowError, decision_for_choice, parse_kind
from ltlswarm.protocols.operator_flow import OperatorRequest as FlowRequest
from ltlswarm.protocols.operator_script import ScriptedOperator, ScriptRule
from ltlswarm.protocols.schema import Message

_GUESS = re.compile(r"\btype\s*[=:]\s*([A-Za-z0-9_.\-]+)")
OTHER_KIND_DELAY_S = ScriptRule().delay_s


@dataclass(frozen=True)
class Answered:
    """One answer the operator gave (for tests and the console)."""

    request_id: str
    kind: str
    choice: str | None
    decision: str
    at: float


class OperatorActor(Actor):
    """A scripted (or absent) operator for one or more groups."""

    role = "operator"

    def __init__(
        self,
        actor_id: str = "operator",
        *,
        keys: KeySpace,
        clock: SimClock,
        script: ScriptedOperator | None,
        groups: Sequence[str] = (),
        truth: Callable[[str], str | None] | None = None,
    ) -> None:
        super().__init__(actor_id, keys=keys, clock=clock)
        self.script = script
        self.groups = tuple(groups)
        self.truth = truth
        self.requests: dict[str, OperatorRequest] = {}  # every request seen, by id
        self.answers: list[Answered] = []
        self.silent: list[str] = []  # request ids left to time out

    @property
    def absent(self) -> bool:
        """True for the operator who never answers."""
        return self.script is None

    async def on_start(self) -> None:
        for group in self.groups or ("*",):
            self.listen(self.keys.operator_requests(group), OperatorRequest)

    async def on_receive(self, envelope: Envelope) -> Message | None:
        msg = envelope.message
        if isinstance(msg, OperatorRequest) and msg.request_id not in self.requests:
            self.requests[msg.request_id] = msg
            self._plan(msg)
        return None

    def status_detail(self) -> dict[str, str]:
        return {
            "policy": "absent" if self.absent else "scripted",
            "requests": str(len(self.requests)),
            "answered": str(len(self.answers)),
            "silent": str(len(self.silent)),
        }

    def _plan(self, msg: OperatorRequest) -> None:
        if self.script is None:
            self.silent.append(msg.request_id)
            return
        try:
            kind = parse_kind(msg.kind)
        except OperatorFlowError:
            choice = msg.options[0] if msg.options else None
            self._schedule(msg, choice, None, msg.time + OTHER_KIND_DELAY_S)
            return
        guess = _GUESS.search(msg.prompt)
        request = FlowRequest(
            msg.request_id,
            kind,
            msg.group_id,
            msg.time,
            msg.deadline if msg.deadline is not None else float("inf"),
            {"feature_id": msg.subject, "type_guess": guess.group(1) if guess else None},
            msg.options,
        )
        planned = self.script.plan(request, self.truth)
        if planned is None:
            self.silent.append(msg.request_id)
            return
        self._schedule(msg, planned.choice, planned.value, planned.at)

    def _schedule(
        self, msg: OperatorRequest, choice: str | None, value: object, at: float
    ) -> None:
        async def answer_later() -> None:
            await asyncio.sleep(self.clock.wall_delay(max(0.0, at - self.now())))
            self._respond(msg, choice, value)

        self.spawn(answer_later())

    def _respond(self, msg: OperatorRequest, choice: str | None, value: object) -> None:
        try:
            decision = decision_for_choice(msg.kind, choice) if choice else "accept"
        except OperatorFlowError:
            decision = "accept"
        edits = {"feature_type": str(value)} if choice == "reclassify" and value else {}
        if decision == "edit" and not edits and choice is None:
            decision = "accept"
        now = max(0.0, self.now())
        self.publish(
            self.keys.operator_responses(msg.group_id),
            OperatorResponse(
                request_id=msg.request_id,
                operator_id=self.actor_id,
                decision=decision,  # type: ignore[arg-type]
                time=now,
                choice=choice,
                edits=edits,
                comment="scripted operator",
            ),
        )
        self.answers.append(Answered(msg.request_id, msg.kind, choice, decision, now))
