"""The offline reasoner: schemes from the retrieved plan text and the skill vocabulary, no LLM.

It reads the plan with `ltlswarm.planners.subtasks.plan_text.read_plan` (alternatives become
separate schemes), chains each variant's actions in plan order (a concurrent action,
e.g. "throughout, monitor", waits only for the first action) and hands the result to the
validator like any other answer. If the text yields no action at all, it falls back to
the task type's required skills of table S3 in their order. Its name and every scheme's
notes say that no LLM was used.
"""

from __future__ import annotations

from typing import Any

from ltlswarm.planners.subtasks.domain_model import Domain, PlanEntry
from ltlswarm.planners.subtasks.plan_text import Action, read_plan

OFFLINE_REASONER_NAME = "offline-plan-reader (no LLM)"
NO_LLM_NOTE = "generated without an LLM by the offline plan reader"


class OfflineReasoner:
    """Deterministic scheme drafts from plan-library text; uses no LLM."""

    name = OFFLINE_REASONER_NAME
    uses_llm = False

    def __init__(self, max_schemes: int = 3) -> None:
        self.max_schemes = max_schemes

    def propose(self, plan: PlanEntry | None, task_type: str | None,
                domain: Domain) -> tuple[dict[str, Any], list[str]]:
        """A raw answer (same JSON shape an LLM returns) and notes on how it was built."""
        notes = [NO_LLM_NOTE]
        variants = read_plan(plan.text, domain, self.max_schemes) if plan else []
        if plan is not None:
            notes.append(f"read {len(variants)} alternative(s) from plan {plan.id!r}")
        canonical = domain.canonical_feature(task_type) if task_type else None
        if not variants and canonical is not None:
            feature = domain.feature_types[canonical]
            variants = [[Action(skill) for skill, _ in feature.required_skills]]
            notes.append(f"no action read from the plan text; used the required skills of "
                         f"{feature.name!r} (table S3) in order")
        return {"schemes": [{"steps": _steps(v)} for v in variants]}, notes


def _steps(variant: list[Action]) -> list[dict[str, Any]]:
    steps: list[dict[str, Any]] = []
    previous: str | None = None  # last non-concurrent step
    first: str | None = None
    for index, action in enumerate(variant):
        step_id = f"step_{index + 1}"
        if action.concurrent and first is not None:
            depends = [first]
        else:
            depends = [previous] if previous else []
        steps.append({"id": step_id, "required_skill": action.skill,
                      "resource": action.resource or "", "dependency": depends})
        first = first or step_id
        if not action.concurrent or previous is None:
            previous = step_id
    return steps
