"""`SchemeGenerator`: retrieval -> reasoning (offline or three-stage LLM) -> validation.

    generator = SchemeGenerator(domain, retriever, reasoner)
    result = generator.generate(task, group, context)          # offline reasoner
    result = await generator.generate_async(task, group, context)  # any reasoner

With an LLM (`reasoner` a `ChatModel`): stage 1 related-knowledge analysis, stage 2
subtask guide, stage 3 subtask sequencing as strict JSON (or one stage with
`single_stage=True`). The stage-3 answer is validated; an invalid answer goes back to the
model with the reasons, up to `max_repairs` times; if it stays invalid, or the endpoint
fails, the task falls back to the offline reasoner and a `fallback` event is recorded.
Every scheme returned has passed `validation.validate_answer`; a result may hold no
scheme (the group cannot do the task), never an invalid one.

The pipeline is one coroutine and imports no event loop: how to run a blocking call
(retrieval: CPU-heavy embedding) and how to bound an awaitable in time are injected as
`offload` and `within`. `ltlswarm.drivers.llm` builds generators with the asyncio ones
(`asyncio.to_thread`, `asyncio.wait_for`), so `generate_async` keeps an actor's loop
free; LLM calls are awaited. Without them `generate_async` runs retrieval inline and
`llm_budget_s` is refused (it could not be enforced). `generate` is the same code driven
synchronously; it works with reasoners that do no I/O (the offline reasoner) and raises
`RuntimeError` for an LLM reasoner.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Awaitable, Callable
from typing import Any, Protocol, TypeVar

import structlog

from ltlswarm.planners.subtasks import prompts
from ltlswarm.planners.subtasks.domain_model import Domain, PlanEntry
from ltlswarm.planners.subtasks.llm_protocol import (
    ChatModel,
    LlmBackendError,
    MalformedAnswer,
    parse_json_answer,
)
from ltlswarm.planners.subtasks.models import (
    GenerationEvent,
    GenerationResult,
    GroupProfile,
    PerceptionContext,
    RetrievalHit,
    TaskRequest,
)
from ltlswarm.planners.subtasks.offline import OfflineReasoner
from ltlswarm.planners.subtasks.retrieval import EmbeddingModelError, KeywordRetriever, Retriever
from ltlswarm.planners.subtasks.validation import AnswerCheck, Origin, validate_answer

T = TypeVar("T")
Offload = Callable[..., Awaitable[Any]]
"""`await offload(fn, *args)`: the value of `fn(*args)`, computed without stalling the loop."""
_log = structlog.get_logger(__name__)


class Within(Protocol):
    """`await within(awaitable, seconds, what)`: its value, or LlmBackendError naming `what`
    once `seconds` have passed (None: no limit)."""

    def __call__(self, awaitable: Awaitable[T], seconds: float | None, what: str
                 ) -> Awaitable[T]: ...


async def _inline(fn: Callable[..., Any], *args: Any) -> Any:
    return fn(*args)


class SchemeGenerator:
    """Produces validated candidate schemes for a group's task."""

    def __init__(self, domain: Domain, retriever: Retriever | None = None,
                 reasoner: ChatModel | OfflineReasoner | None = None, *, top_k: int = 3,
                 max_repairs: int = 2,
                 use_rag: bool = True, single_stage: bool = False,
                 fallback: OfflineReasoner | None = None,
                 llm_budget_s: float | None = None, offload: Offload | None = None,
                 within: Within | None = None) -> None:
        if top_k < 1:
            raise ValueError(f"top_k must be at least 1, got {top_k}")
        if max_repairs < 0:
            raise ValueError(f"max_repairs must be at least 0, got {max_repairs}")
        if llm_budget_s is not None and not llm_budget_s > 0:
            raise ValueError(f"llm_budget_s must be positive, got {llm_budget_s}")
        if llm_budget_s is not None and within is None:
            raise ValueError("llm_budget_s needs a `within` helper to enforce it "
                             "(ltlswarm.drivers.llm.scheme_generator gives the asyncio one)")
        self.domain = domain
        self.retriever = retriever or KeywordRetriever(domain.plans)
        self.reasoner: Any = reasoner or OfflineReasoner()
        self.fallback = fallback or OfflineReasoner()
        self.top_k, self.max_repairs = top_k, max_repairs
        self.use_rag, self.single_stage = use_rag, single_stage
        self.llm_budget_s = llm_budget_s  # whole LLM path (all stages and repairs)
        self.offload: Offload = offload or _inline  # runs retrieval in generate_async
        self.within = within

    def generate(self, task: TaskRequest, group: GroupProfile,
                 context: PerceptionContext | None = None) -> GenerationResult:
        """Generate synchronously (reasoners without I/O only)."""
        if getattr(self.reasoner, "uses_llm", False):
            raise RuntimeError(f"reasoner {self.reasoner.name!r} does I/O; use generate_async")
        coroutine = self._run(task, group, context or PerceptionContext(), _inline)
        try:
            coroutine.send(None)
        except StopIteration as done:
            return done.value
        coroutine.close()
        raise RuntimeError(f"reasoner {self.reasoner.name!r} does I/O; use generate_async")

    async def generate_async(self, task: TaskRequest, group: GroupProfile,
                             context: PerceptionContext | None = None) -> GenerationResult:
        """Generate inside an event loop; retrieval runs through `offload` (a worker
        thread in generators from `ltlswarm.drivers.llm`)."""
        return await self._run(task, group, context or PerceptionContext(), self.offload,
                               self._with_budget)

    async def _with_budget(self, run: _Run) -> AnswerCheck | None:
        if self.within is None:
            return await self._llm(run)
        try:
            return await self.within(self._llm(run), self.llm_budget_s, "the LLM path")
        except LlmBackendError as exc:
            run.event("backend_error", str(exc))
            return None

    # -- the pipeline ------------------------------------------------------------------
    async def _run(self, task: TaskRequest, group: GroupProfile, context: PerceptionContext,
                   offload: Offload, llm: Callable[[_Run], Awaitable[AnswerCheck | None]]
                   | None = None) -> GenerationResult:
        started = time.perf_counter()
        run = _Run(task, group, context)
        uses_llm = bool(getattr(self.reasoner, "uses_llm", False))
        if self.use_rag or not uses_llm:
            await self._retrieve(run, offload)
        if uses_llm:
            check = await (llm or self._llm)(run)
            if check is None or not check.ok:
                run.event("fallback", f"LLM {self.reasoner.name!r} gave no valid answer; "
                                      f"using {self.fallback.name}")
                if not run.hits:
                    await self._retrieve(run, offload)
                check = self._offline(run, self.fallback)
                run.used_llm = False
            else:
                run.used_llm = True
        else:
            check = self._offline(run, self.reasoner)
        for error in check.errors:
            run.event("dropped_scheme", error)
        if not check.schemes:
            run.event("no_feasible_scheme", f"group {group.group_id!r} has no valid scheme for "
                                            f"task {task.task_id!r}")
        run.timings["total"] = time.perf_counter() - started
        reasoner_name = self.reasoner.name if run.used_llm else (
            self.fallback.name if uses_llm else self.reasoner.name)
        result = GenerationResult(run.task.task_id, tuple(check.schemes), tuple(run.events),
                                  dict(run.timings), run.used_llm, reasoner_name,
                                  tuple(run.hits), run.attempts, dict(run.outputs))
        _log.info("schemes_generated", task=task.task_id, group=group.group_id,
                  schemes=len(result.schemes), used_llm=result.used_llm,
                  reasoner=reasoner_name, attempts=run.attempts)
        return result

    async def _retrieve(self, run: _Run, offload: Offload) -> None:
        query = run.task.description or (run.task.task_type or "").replace("_", " ")
        with run.timed("retrieval"):
            try:
                run.hits = list(await offload(self.retriever.search, query, self.top_k))
            except EmbeddingModelError as exc:
                run.event("retrieval_fallback", f"{exc}; using word-overlap retrieval")
                self.retriever = KeywordRetriever(self.domain.plans)
                run.hits = self.retriever.search(query, self.top_k)
        if run.hits:
            top = run.hits[0]
            run.event("retrieval", f"{self.retriever.name}: top plan {top.plan_id!r} "
                                   f"(score {top.score:.3f}) for {query!r}")
        canonical = self.domain.canonical_feature(run.task.task_type or "")
        if run.task.task_type and canonical is None:
            run.event("unknown_task_type", f"task type {run.task.task_type!r} is not in the "
                                           f"domain; inferring it from retrieval")
        if canonical and self.domain.feature_types[canonical].kind == "task":
            run.task = dataclasses.replace(run.task, task_type=canonical)
        elif run.hits:
            run.task = dataclasses.replace(run.task, task_type=run.hits[0].task_type)
            run.event("task_type_inferred", f"task type {run.hits[0].task_type!r} inferred "
                                            f"from the top retrieved plan")

    def _plan(self, run: _Run) -> PlanEntry | None:
        by_id = {p.id: p for p in self.domain.plans}
        of_type = [h for h in run.hits if h.task_type == run.task.task_type]
        if of_type:
            return by_id.get(of_type[0].plan_id)
        own = self.domain.plans_for(run.task.task_type or "")
        if own:
            return own[0]
        return by_id.get(run.hits[0].plan_id) if run.hits else None

    def _offline(self, run: _Run, reasoner: OfflineReasoner) -> AnswerCheck:
        plan = self._plan(run)
        with run.timed("offline"):
            answer, notes = reasoner.propose(plan, run.task.task_type, self.domain)
        origin = Origin(reasoner.name, False, plan.id if plan else None, tuple(notes))
        with run.timed("validation"):
            return validate_answer(answer, run.task, run.group, run.context, self.domain, origin)

    async def _llm(self, run: _Run) -> AnswerCheck | None:
        ctx = prompts.PromptContext(
            run.task, run.task.task_type,
            tuple(h.text for h in run.hits) if self.use_rag else (), run.group, run.context,
            self.domain)
        plan = self._plan(run) if self.use_rag else None
        origin = Origin(self.reasoner.name, True, plan.id if plan else None)
        try:
            analysis = guide = ""
            if not self.single_stage:
                analysis = await self._stage(run, "analysis", prompts.analysis_messages(ctx),
                                             prompts.ANALYSIS_SCHEMA,
                                             "related_knowledge_analysis")
                guide = await self._stage(run, "guide", prompts.guide_messages(ctx, analysis),
                                          prompts.GUIDE_SCHEMA, "schemes_draft")
            feedback: tuple[str, ...] = ()
            previous = ""
            check: AnswerCheck | None = None
            for attempt in range(1 + self.max_repairs):
                if attempt:
                    run.event("repair_request", f"asking again ({attempt}/{self.max_repairs}) "
                                                f"with {len(feedback)} reason(s)")
                messages = (prompts.single_stage_messages(ctx, feedback, previous)
                            if self.single_stage else
                            prompts.sequencing_messages(ctx, analysis, guide, feedback, previous))
                schema = (prompts.SINGLE_STAGE_SCHEMA if self.single_stage
                          else prompts.SCHEMES_SCHEMA)
                run.attempts += 1
                with run.timed("sequencing"):
                    content = await self.reasoner.chat(messages, schema)
                run.outputs[f"answer_{attempt + 1}"] = content
                with run.timed("validation"):
                    check = self._check(content, run, origin)
                if check.ok:
                    return check
                run.event("invalid_answer", "; ".join(check.errors))
                feedback, previous = tuple(check.errors), content
            return check
        except LlmBackendError as exc:
            run.event("backend_error", str(exc))
            return None

    def _check(self, content: str, run: _Run, origin: Origin) -> AnswerCheck:
        try:
            answer, notes = parse_json_answer(content)
        except MalformedAnswer as exc:
            return AnswerCheck(errors=[str(exc)])
        origin = dataclasses.replace(origin, notes=origin.notes + tuple(notes))
        return validate_answer(answer, run.task, run.group, run.context, self.domain, origin)

    async def _stage(self, run: _Run, stage: str, messages: list[dict[str, str]],
                     schema: dict[str, Any], key: str) -> str:
        with run.timed(stage):
            content = await self.reasoner.chat(messages, schema)
        run.outputs[stage] = content
        try:
            answer, _ = parse_json_answer(content)
            value = answer.get(key)
            if isinstance(value, str) and value.strip():
                run.outputs[stage] = value
                return value
            run.event("stage_answer_unusual", f"{stage}: no string {key!r}; using the raw "
                                              f"JSON as text")
            return content
        except MalformedAnswer as exc:
            run.event("stage_answer_unusual", f"{stage}: {exc}; using the raw text")
            return content


class _Run:
    """Mutable state of one generation (events, timings, hits)."""

    def __init__(self, task: TaskRequest, group: GroupProfile,
                 context: PerceptionContext) -> None:
        self.task, self.group, self.context = task, group, context
        self.events: list[GenerationEvent] = []
        self.timings: dict[str, float] = {}
        self.hits: list[RetrievalHit] = []
        self.attempts = 0
        self.used_llm = False
        self.outputs: dict[str, str] = {}

    def event(self, kind: str, detail: str) -> None:
        self.events.append(GenerationEvent(kind, detail))

    def timed(self, stage: str) -> _Timer:
        return _Timer(self.timings, stage)


class _Timer:
    def __init__(self, timings: dict[str, float], stage: str) -> None:
        self.timings, self.stage = timings, stage

    def __enter__(self) -> None:
        self.started = time.perf_counter()

    def __exit__(self, *exc: object) -> None:
        elapsed = time.perf_counter() - self.started
        self.timings[self.stage] = self.timings.get(self.stage, 0.0) + elapsed
