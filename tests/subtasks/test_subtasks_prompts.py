"""Prompts carry task, knowledge, group skills, resources and perception; repairs echo."""

from __future__ import annotations

from ltlswarm.planners.subtasks import prompts
from ltlswarm.planners.subtasks.models import (
    GroupProfile,
    PerceptionContext,
    ResourceSighting,
    TaskRequest,
)


def _ctx(domain, group, knowledge=("Plan text about valves.",)):
    context = PerceptionContext(resources=(ResourceSighting("water", (1.0, 2.0)),),
                                notes="thick smoke to the north")
    task = TaskRequest("t", "gas flame at pipe 3", "alkane_gas_flame")
    return prompts.PromptContext(task, "alkane_gas_flame", knowledge, group, context, domain)


def test_core_prompt_contents(domain):
    """The shared core lists the group's skills with counts, resources and perception."""
    air = GroupProfile.from_spec(domain.groups["air"])
    text = prompts.core(_ctx(domain, air))
    assert "gas flame at pipe 3" in text and "**Task type**: alkane_gas_flame" in text
    assert "Plan text about valves." in text and "thick smoke to the north" in text
    assert "**Resources nearby**: water" in text
    assert "- liquid_spray: Spray pressurised liquid (water, foam) [2]" in text
    assert "- rescue:" not in text and "- operation:" not in text  # the group lacks them
    assert "strict JSON" in text


def test_stage_prompts_and_no_rag(domain, alpha):
    """Stage 2 carries stage 1's analysis, stage 3 both; without RAG no knowledge line."""
    ctx = _ctx(domain, alpha)
    assert "ANALYSIS" in prompts.guide_messages(ctx, "ANALYSIS")[1]["content"]
    stage3 = prompts.sequencing_messages(ctx, "ANALYSIS", "GUIDE")[1]["content"]
    assert "ANALYSIS" in stage3 and "GUIDE" in stage3 and '"required_skill"' in stage3
    bare = prompts.core(_ctx(domain, alpha, knowledge=()))
    assert "Related Knowledge" not in bare
    assert prompts.analysis_messages(ctx)[0]["role"] == "system"


def test_repair_prompt_echoes_answer_and_reasons(domain, alpha):
    """A repair repeats the rejected answer (cut when long) and every reason."""
    ctx = _ctx(domain, alpha)
    text = prompts.sequencing_messages(ctx, "a", "g", ("reason one", "reason two"),
                                       previous='{"schemes": 1}')[1]["content"]
    assert '**Your previous answer**: {"schemes": 1}' in text
    assert "- reason one" in text and "- reason two" in text
    long = prompts.single_stage_messages(ctx, ("r",), previous="x" * 10_000)[1]["content"]
    assert "...(cut)" in long and len(long) < 10_000
