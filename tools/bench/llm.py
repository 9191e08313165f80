"""`ltlswarm bench llm`: what the paper's Table 1 measures, for any LLM endpoint.

    ltlswarm bench llm --endpoint http://127.0.0.1:11434 --model qwen3:8b [--no-rag]
                       [--single-stage] [--repeats 3] [--json out.json]

For every task type of the domain (or --tasks) and every repeat it generates schemes for
the group and reports, per configuration: the share of runs whose first LLM answer was
valid, the share valid after repairs (the rest fell back to the offline reasoner), the
mean planning time per stage, the scheme length against the expert (library) schemes,
and the planning quality (similarity to the expert schemes, 0–10; see
planners/subtasks/similarity.py). The offline reasoner is always measured in the same run
as the baseline. With no endpoint, the harness runs against the scripted fake server
(`fake_server.expert_responder`, with injected faults) so every code path is exercised;
those rows are labelled `fake-expert` and measure the harness, not a model.

`--retrieval` also reports first-hit retrieval accuracy on the domain's paraphrases.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import statistics
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ltlswarm.planners.subtasks.domain_model import Domain


def faults(domain: Domain) -> tuple[str, ...]:
    """The fake server's injected bad answers: an unknown skill, malformed JSON, and a
    dependency cycle over two skills of the domain's first task type."""
    required = [skill for skill, _ in domain.task(domain.task_types()[0]).required_skills]

    def step(step_id: str, skill: str, after: list[str]) -> dict[str, Any]:
        return {"id": step_id, "required_skill": skill, "resource": "", "dependency": after}

    cycle = [step("a", required[0], ["b"]), step("b", required[-1], ["a"])]
    return (json.dumps({"schemes": [{"steps": [step("step_1", "teleport", [])]}]}),
            '{"schemes": [ {"steps": ',
            json.dumps({"schemes": [{"steps": cycle}]}))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--endpoint", help="LLM endpoint (else LTLSWARM_LLM_ENDPOINT; none: "
                                           "the scripted fake server)")
    parser.add_argument("--model", help="LLM model name (else LTLSWARM_LLM_MODEL)")
    parser.add_argument("--backend", choices=("ollama", "openai"),
                        help="API of the endpoint (default: inferred from the URL)")
    parser.add_argument("--timeout", type=float, default=120.0, help="seconds per request")
    parser.add_argument("--no-rag", action="store_true", help="ablation: no retrieval")
    parser.add_argument("--single-stage", action="store_true", help="ablation: one prompt")
    parser.add_argument("--max-repairs", type=int, default=2,
                        help="times an invalid answer goes back to the model (default 2)")
    parser.add_argument("--repeats", type=int, default=1, help="runs per task type (default 1)")
    parser.add_argument("--tasks", help="comma-separated task types (default: all)")
    parser.add_argument("--group", default=None,
                        help="group of the domain (default: its first), group file or robot "
                             "type counts like TYPE:2,OTHER:1")
    parser.add_argument("--domain", help="domain folder or file (default: chemical plant)")
    parser.add_argument("--retriever", choices=("embedding", "keyword"), default="embedding",
                        help="plan-library search (default embedding)")
    parser.add_argument("--retrieval", action="store_true",
                        help="also measure retrieval accuracy on the domain's paraphrases")
    parser.add_argument("--json", metavar="FILE", help="also write the figures as JSON")


@dataclass
class Row:
    """Figures of one configuration."""

    name: str
    runs: int = 0
    first_valid: int = 0
    valid_after_repair: int = 0
    fallbacks: int = 0
    schemes: int = 0
    stage_times: dict[str, list[float]] = field(default_factory=dict)
    lengths: list[int] = field(default_factory=list)
    expert_lengths: list[int] = field(default_factory=list)
    gaps: list[float] = field(default_factory=list)
    quality: list[float] = field(default_factory=list)
    coverage: list[float] = field(default_factory=list)

    def summary(self) -> dict[str, Any]:
        def mean(values: Sequence[float]) -> float | None:
            return round(statistics.fmean(values), 4) if values else None

        runs = max(1, self.runs)
        return {
            "config": self.name, "runs": self.runs,
            "first_answer_valid": round(self.first_valid / runs, 3),
            "valid_after_repairs": round(self.valid_after_repair / runs, 3),
            "fallback": round(self.fallbacks / runs, 3),
            "schemes_per_task": round(self.schemes / runs, 2),
            "time_s": {k: mean(v) for k, v in self.stage_times.items()},
            "scheme_length": mean(self.lengths), "expert_length": mean(self.expert_lengths),
            "length_gap": mean(self.gaps),
            "quality_0_10": (None if not self.quality
                             else round(10 * statistics.fmean(self.quality), 2)),
            "coverage": mean(self.coverage),
        }


def run(args: argparse.Namespace) -> int:
    _configure_logs()
    return asyncio.run(_main(args))


async def _main(args: argparse.Namespace) -> int:
    from ltlswarm.drivers.llm import LlmSettings, make_chat_model
    from ltlswarm.planners.subtasks import load_domain
    from ltlswarm.planners.subtasks.groups import resolve_group

    try:
        domain = load_domain(args.domain)
        group = resolve_group(args.group or next(iter(domain.groups), ""), domain)
        if args.repeats < 1:
            raise ValueError(f"--repeats must be at least 1, got {args.repeats}")
        if args.max_repairs < 0:
            raise ValueError(f"--max-repairs must be at least 0, got {args.max_repairs}")
        settings = LlmSettings.from_env().merged(endpoint=args.endpoint, model=args.model,
                                                 backend=args.backend, timeout_s=args.timeout)
        chat = (make_chat_model(settings.merged(model=settings.model or "unknown"))
                if settings.endpoint else None)
        if settings.endpoint and chat is None:
            raise ValueError("an endpoint is set but the LLM backend is 'offline'")
    except ValueError as exc:  # DomainError is a ValueError
        print(f"bench llm: {exc}", file=sys.stderr)
        return 2
    task_types = args.tasks.split(",") if args.tasks else list(domain.task_types())
    unknown = [t for t in task_types if t not in domain.expert_schemes]
    if unknown:
        print(f"bench llm: no expert schemes for {unknown}", file=sys.stderr)
        return 2
    retriever = _retriever(args, domain)
    retriever.search("warm-up query", 1)  # load the model before anything is timed
    rows = [await _measure("offline (no LLM)", None, args, domain, group, task_types,
                           retriever)]
    if chat is not None:
        rows.append(await _measure(_label(chat.name, args), chat, args, domain, group,
                                   task_types, retriever))
    else:
        from ltlswarm.drivers.llm import OllamaChat
        from ltlswarm.drivers.llm.fake_server import FakeLlmServer, expert_responder

        responder = expert_responder(domain.expert_schemes, faults(domain), fault_every=3)
        async with FakeLlmServer(responder) as server:
            chat = OllamaChat(server.url, "fake-expert", timeout_s=10)
            rows.append(await _measure(_label("fake-expert (harness check, no model)", args),
                                       chat, args, domain, group, task_types, retriever))
    report: dict[str, Any] = {"group": group.group_id, "tasks": task_types,
                              "repeats": args.repeats, "rows": [r.summary() for r in rows]}
    if args.retrieval:
        report["retrieval"] = _retrieval_accuracy(domain, retriever)
    _print(report)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as out:
            json.dump(report, out, indent=2)
    return 0


def _label(name: str, args: argparse.Namespace) -> str:
    flags = [f for f, on in (("no-rag", args.no_rag), ("single-stage", args.single_stage)) if on]
    return name + (f" [{', '.join(flags)}]" if flags else "")


def _retriever(args: argparse.Namespace, domain):
    from ltlswarm.drivers.llm import EmbeddingRetriever
    from ltlswarm.planners.subtasks.retrieval import KeywordRetriever

    if args.retriever == "keyword":
        return KeywordRetriever(domain.plans)
    return EmbeddingRetriever(domain.plans)


async def _measure(name, chat, args, domain, group, task_types, retriever) -> Row:
    from ltlswarm.drivers.llm import scheme_generator
    from ltlswarm.planners.subtasks.models import PerceptionContext, ResourceSighting, TaskRequest
    from ltlswarm.planners.subtasks.similarity import plain_steps, set_quality

    generator = scheme_generator(domain, retriever, chat, max_repairs=args.max_repairs,
                                 use_rag=not args.no_rag, single_stage=args.single_stage)
    context = PerceptionContext(tuple(ResourceSighting(r, (0.0, 0.0)) for r in domain.resources))
    row = Row(name)
    for task_type in task_types:
        experts = domain.expert_schemes[task_type]
        for repeat in range(args.repeats):
            task = TaskRequest(f"{task_type}-{repeat}", domain.task(task_type).description,
                               task_type, (0.0, 0.0))
            result = await generator.generate_async(task, group, context)
            row.runs += 1
            if chat is not None:
                row.first_valid += int(result.used_llm and result.attempts == 1)
                row.valid_after_repair += int(result.used_llm)
                row.fallbacks += int(not result.used_llm)
            else:
                row.first_valid += int(bool(result.schemes))
                row.valid_after_repair += int(bool(result.schemes))
            row.schemes += len(result.schemes)
            for stage, seconds in result.timings.items():
                row.stage_times.setdefault(stage, []).append(seconds)
            row.lengths += [len(plain_steps(s)) for s in result.schemes]
            row.expert_lengths += [len(e.steps) for e in experts]
            quality = set_quality(result.schemes, experts)
            row.quality.append(quality.score)
            row.coverage.append(quality.coverage)
            if result.schemes:
                row.gaps.append(quality.length_gap)
    return row


def _retrieval_accuracy(domain, retriever) -> dict[str, Any]:
    from ltlswarm.planners.subtasks.domain import load_paraphrases
    from ltlswarm.planners.subtasks.retrieval import KeywordRetriever

    folder = Path(domain.source) if domain.source and Path(domain.source).is_dir() else None
    queries = {q: t for q, t in load_paraphrases(folder).items() if t in domain.task_types()}
    out = {}
    for candidate in (retriever, KeywordRetriever(domain.plans)):
        hits = sum(candidate.search(q, 1)[0].task_type == t for q, t in queries.items())
        out[candidate.name] = {"correct": hits, "queries": len(queries),
                               "accuracy": round(hits / max(1, len(queries)), 3)}
    return out


def _print(report: dict[str, Any]) -> None:
    print(f"group {report['group']}, {len(report['tasks'])} task types x {report['repeats']}")
    header = (f"{'configuration':<48} {'runs':>4} {'valid1':>6} {'valid':>6} {'fallbk':>6} "
              f"{'schm':>4} {'len':>5} {'exp':>5} {'gap':>5} {'PQ':>5} {'total s':>8}")
    print(header)
    for row in report["rows"]:
        def fmt(value, width, digits=2):
            return f"{'-':>{width}}" if value is None else f"{value:>{width}.{digits}f}"

        print(f"{row['config']:<48} {row['runs']:>4} {row['first_answer_valid']:>6.2f} "
              f"{row['valid_after_repairs']:>6.2f} {row['fallback']:>6.2f} "
              f"{row['schemes_per_task']:>4.1f} {fmt(row['scheme_length'], 5)} "
              f"{fmt(row['expert_length'], 5)} {fmt(row['length_gap'], 5)} "
              f"{fmt(row['quality_0_10'], 5)} {fmt(row['time_s'].get('total'), 8, 3)}")
    print("\nmean time per stage (s):")
    for row in report["rows"]:
        stages = ", ".join(f"{k} {v:.3f}" for k, v in row["time_s"].items() if v is not None)
        print(f"  {row['config']}: {stages}")
    for name, figures in report.get("retrieval", {}).items():
        print(f"retrieval {name}: {figures['correct']}/{figures['queries']} first hits "
              f"({figures['accuracy']:.1%})")
    print("valid1: first LLM answer valid; valid: valid after repairs (offline row: a "
          "scheme came out); len/exp: action steps per scheme vs expert schemes; "
          "PQ: similarity to expert schemes x10")


def _configure_logs() -> None:
    from ltlswarm.actors.runtime.logs import configure_logging

    configure_logging("warning")
