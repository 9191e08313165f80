"""Prompts of the three reasoning stages (paper Figs. S4–S6) and the JSON schemas they ask for.

Every prompt shares one core (instructions, task, related knowledge from retrieval, the
group's skills with robot counts, resources nearby and known, perception notes) and adds
its stage's part: (1) related-knowledge analysis, (2) subtask guide, (3) subtask
sequencing with the strict-JSON scheme format. `single_stage` asks for all three at once
(the paper's one-shot ablation). A repair prompt repeats stage 3 with the validator's
reasons for rejecting the previous answer.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

from ltlswarm.planners.subtasks.domain_model import Domain
from ltlswarm.planners.subtasks.models import GroupProfile, PerceptionContext, TaskRequest
from ltlswarm.planners.subtasks.validation import MAX_SCHEMES

Message = dict[str, str]

SYSTEM = ("You plan emergency-response subtasks for a group of robots. Use only the skills "
          "and resources listed. Answer with strict JSON only, no prose outside the JSON.")

STEP_SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {
        "id": {"type": "string"},
        "required_skill": {"type": "string"},
        "resource": {"type": "string"},
        "robots": {"type": "integer", "minimum": 1},
        "dependency": {"type": "array", "items": {"type": "string"}},
    },
    "required": ["id", "required_skill", "resource", "dependency"],
}
SCHEMES_SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {"schemes": {
        "type": "array", "minItems": 1, "maxItems": MAX_SCHEMES,
        "items": {"type": "object", "properties": {
            "name": {"type": "string"},
            "steps": {"type": "array", "minItems": 1, "items": STEP_SCHEMA}},
            "required": ["steps"]}}},
    "required": ["schemes"],
}
ANALYSIS_SCHEMA: dict[str, Any] = {
    "type": "object", "properties": {"related_knowledge_analysis": {"type": "string"}},
    "required": ["related_knowledge_analysis"]}
GUIDE_SCHEMA: dict[str, Any] = {
    "type": "object", "properties": {"schemes_draft": {"type": "string"}},
    "required": ["schemes_draft"]}
SINGLE_STAGE_SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {**ANALYSIS_SCHEMA["properties"], **GUIDE_SCHEMA["properties"],
                   **SCHEMES_SCHEMA["properties"]},
    "required": ["related_knowledge_analysis", "schemes_draft", "schemes"]}


@dataclass(frozen=True)
class PromptContext:
    """Everything a prompt is built from (eq. 4: task, knowledge, group, perception)."""

    task: TaskRequest
    task_type: str | None
    knowledge: tuple[str, ...]  # retrieved plan texts (empty without RAG)
    group: GroupProfile
    context: PerceptionContext
    domain: Domain


def core(ctx: PromptContext) -> str:
    """The part every stage's prompt shares."""
    domain, group = ctx.domain, ctx.group
    lines = [f"**Task**: name: {ctx.task.description}"]
    if ctx.task_type:
        lines.append(f"**Task type**: {ctx.task_type}")
    nearby = sorted(ctx.context.available())
    lines.append("**Resources nearby**: " + (", ".join(nearby) or "none seen yet"))
    if ctx.context.unavailable:
        lines.append("**Searched for and not found (do not use)**: "
                     + ", ".join(sorted(ctx.context.unavailable)))
    lines.append("**Known resource types** (others may be found by exploring): "
                 + ", ".join(f"{n} (used by {', '.join(sorted(r.used_by))})"
                             for n, r in domain.resources.items()))
    if ctx.knowledge:
        lines.append("**Related Knowledge**: " + " | ".join(ctx.knowledge))
    if ctx.context.notes:
        lines.append(f"**Perception**: {ctx.context.notes}")
    lines.append("**Instruction**: Combine the robot skills to accomplish the task. "
                 "A step uses one skill and 0-1 resources. Output must be strict JSON only.")
    lines.append("**Robot Skills** (name: description [robots in the group]):")
    for skill in sorted(group.skills):
        if skill in domain.skills:
            lines.append(f"- {skill}: {domain.skills[skill].description} "
                         f"[{group.capable(skill)}]")
    return "\n".join(lines)


def analysis_messages(ctx: PromptContext) -> list[Message]:
    """Stage 1 (Fig. S4): analyse the related knowledge."""
    ask = ('**Output Format**: {"related_knowledge_analysis": "<analyse the schemes and '
           'steps the related knowledge suggests, and which the group can do>"}')
    return _messages(core(ctx) + "\n" + ask)


def guide_messages(ctx: PromptContext, analysis: str) -> list[Message]:
    """Stage 2 (Fig. S5): a subtask guide in natural language."""
    ask = ('**Output Format**: {"schemes_draft": "<describe 1 to 3 alternative schemes and '
           'their steps in natural language, with which step must precede which>"}')
    return _messages(f"{core(ctx)}\n**Related Knowledge Analysis**: {analysis}\n{ask}")


def sequencing_messages(ctx: PromptContext, analysis: str, guide: str,
                        feedback: tuple[str, ...] = (), previous: str = "") -> list[Message]:
    """Stage 3 (Fig. S6): the schemes as strict JSON (with repair reasons if any)."""
    text = (f"{core(ctx)}\n**Related Knowledge Analysis**: {analysis}\n"
            f"**Subtask Guide**: {guide}\n{_scheme_format()}")
    return _messages(text + _feedback(feedback, previous))


def single_stage_messages(ctx: PromptContext, feedback: tuple[str, ...] = (),
                          previous: str = "") -> list[Message]:
    """All three stages in one prompt (ablation)."""
    ask = ('Give "related_knowledge_analysis" (analyse the knowledge), "schemes_draft" '
           '(describe the schemes) and "schemes" in one JSON object.\n')
    return _messages(core(ctx) + "\n" + ask + _scheme_format() + _feedback(feedback, previous))


def _scheme_format() -> str:
    example = {"schemes": [{"name": "short name", "steps": [
        {"id": "step_1", "required_skill": "skill name", "resource": "", "robots": 1,
         "dependency": []},
        {"id": "step_2", "required_skill": "skill name",
         "resource": "0-1 resource name, \"\" if none", "robots": 1,
         "dependency": ["step_1"]}]}]}
    return ("**Output Format**: 1 to 3 alternative schemes, each a list of steps; "
            "`dependency` lists the ids of steps that must finish first; `robots` is how "
            "many robots with the skill the step needs. JSON like: " + json.dumps(example))


MAX_ECHO = 3000  # characters of a rejected answer repeated in the repair prompt


def _feedback(feedback: tuple[str, ...], previous: str = "") -> str:
    if not feedback:
        return ""
    echo = previous.strip()
    if len(echo) > MAX_ECHO:
        echo = echo[:MAX_ECHO] + " ...(cut)"
    shown = f"\n**Your previous answer**: {echo}" if echo else ""
    return (f"{shown}\n**Your previous answer was rejected**, for these reasons:\n"
            + "\n".join(f"- {reason}" for reason in feedback)
            + "\nAnswer again with corrected strict JSON.")


def _messages(user: str) -> list[Message]:
    return [{"role": "system", "content": SYSTEM}, {"role": "user", "content": user}]
