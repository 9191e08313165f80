"""The scripted operator policy for demos and tests (pure, deterministic).

Per request kind: which choice, after how many simulated seconds, with what probability
of answering at all. The draw depends only on the seed and the request id, so every run
and every process agrees; `use_truth` lets the script correct misclassified detections
with the world's ground truth.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from ltlswarm.protocols.operator_flow import (
    KIND_SPECS,
    OperatorFlowError,
    OperatorRequest,
    RequestKind,
    parse_kind,
)


@dataclass(frozen=True)
class ScriptRule:
    """How the scripted operator answers one request kind."""

    choice: str | None = None
    """Option to answer; None answers the kind's default option."""
    delay_s: float = 5.0
    answer_probability: float = 1.0
    """Chance of answering at all; the rest are left to time out."""
    use_truth: bool = False
    """Low-confidence detections: confirm if the guess is right, else reclassify to the truth."""


@dataclass(frozen=True)
class PlannedAnswer:
    """An answer the scripted operator will give at simulated time `at`."""

    request_id: str
    choice: str
    value: Any
    at: float


class ScriptedOperator:
    """Deterministic operator for demos and tests (the same answers in every process)."""

    def __init__(self, rules: Mapping[str, ScriptRule] | None = None, seed: int = 0) -> None:
        self.rules = {parse_kind(name): rule for name, rule in (rules or {}).items()}
        for kind, rule in self.rules.items():
            if rule.choice is not None and rule.choice not in KIND_SPECS[kind].options:
                raise OperatorFlowError(
                    f"script for {kind.value!r}: choice {rule.choice!r} is not one of "
                    f"{list(KIND_SPECS[kind].options)}"
                )
            if not 0.0 <= rule.answer_probability <= 1.0 or not rule.delay_s >= 0.0:
                raise OperatorFlowError(
                    f"script for {kind.value!r}: probability must be in [0, 1] and delay_s >= 0"
                )
        self.seed = seed

    @classmethod
    def from_config(cls, table: Mapping[str, Any], seed: int = 0) -> ScriptedOperator:
        """Build from a TOML table `{kind: {choice, delay_s, answer_probability, use_truth}}`."""
        rules = {}
        for name, fields in table.items():
            if not isinstance(fields, Mapping):
                raise OperatorFlowError(f"script for {name!r} must be a table")
            unknown = set(fields) - {"choice", "delay_s", "answer_probability", "use_truth"}
            if unknown:
                raise OperatorFlowError(f"script for {name!r} has unknown fields {sorted(unknown)}")
            rules[name] = ScriptRule(
                choice=fields.get("choice"),
                delay_s=float(fields.get("delay_s", 5.0)),
                answer_probability=float(fields.get("answer_probability", 1.0)),
                use_truth=bool(fields.get("use_truth", False)),
            )
        return cls(rules, seed)

    def plan(
        self,
        request: OperatorRequest,
        truth: Callable[[str], str | None] | None = None,
    ) -> PlannedAnswer | None:
        """The answer to give to `request` (None: stay silent and let it time out)."""
        rule = self.rules.get(request.kind, ScriptRule())
        draw = random.Random(f"{self.seed}:{request.request_id}").random()
        if draw >= rule.answer_probability:
            return None
        choice = rule.choice or KIND_SPECS[request.kind].default
        value: Any = None
        if rule.use_truth and request.kind is RequestKind.LOW_CONFIDENCE_DETECTION and truth:
            true_type = truth(str(request.payload.get("feature_id", "")))
            if true_type is None:
                choice = "reject"
            elif true_type == request.payload.get("type_guess"):
                choice = "confirm"
            else:
                choice, value = "reclassify", true_type
        return PlannedAnswer(request.request_id, choice, value, request.created_at + rule.delay_s)
