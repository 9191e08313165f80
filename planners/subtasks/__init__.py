"""Edge subtask generation: plan library, retrieval, three-stage reasoning, validation.

Public API (see docs/subtasks.md):

    domain = load_domain()                                   # configs/domain/chemical_plant
    generator = SchemeGenerator(domain, EmbeddingRetriever(domain.plans), reasoner=None)
    result = generator.generate(TaskRequest(...), GroupProfile(...), PerceptionContext(...))
    result = await generator.generate_async(...)            # the edge actor's path
    subtasks = to_assignment_subtasks(result.schemes[0], task, context)

`reasoner=None` is the offline reasoner (no LLM); an LLM backend comes from
`ltlswarm.planners.subtasks.backends.make_chat_model(LlmSettings.from_env())`.
"""

from ltlswarm.planners.subtasks.domain import (
    DEFAULT_DOMAIN_DIR,
    DomainError,
    build_domain,
    load_domain,
    load_paraphrases,
)
from ltlswarm.planners.subtasks.domain_model import (
    Domain,
    ExpertScheme,
    ExpertStep,
    FeatureType,
    GroupSpec,
    PlanEntry,
    Resource,
    RobotSpec,
    RobotType,
    Skill,
)
from ltlswarm.planners.subtasks.generator import SchemeGenerator
from ltlswarm.planners.subtasks.groups import resolve_group
from ltlswarm.planners.subtasks.llm_protocol import ChatModel, LlmBackendError
from ltlswarm.planners.subtasks.models import (
    GenerationEvent,
    GenerationResult,
    GroupProfile,
    PerceptionContext,
    ResourceSighting,
    RetrievalHit,
    RobotProfile,
    Scheme,
    Step,
    TaskRequest,
    to_assignment_subtasks,
)
from ltlswarm.planners.subtasks.offline import OFFLINE_REASONER_NAME, OfflineReasoner
from ltlswarm.planners.subtasks.retrieval import (
    DEFAULT_MODEL,
    EmbeddingModelError,
    EmbeddingRetriever,
    KeywordRetriever,
    Retriever,
    load_model,
)
from ltlswarm.planners.subtasks.similarity import scheme_similarity, set_quality
from ltlswarm.planners.subtasks.validation import validate_answer

__all__ = [
    "DEFAULT_DOMAIN_DIR",
    "DEFAULT_MODEL",
    "OFFLINE_REASONER_NAME",
    "ChatModel",
    "Domain",
    "DomainError",
    "EmbeddingModelError",
    "EmbeddingRetriever",
    "ExpertScheme",
    "ExpertStep",
    "FeatureType",
    "GenerationEvent",
    "GenerationResult",
    "GroupProfile",
    "GroupSpec",
    "KeywordRetriever",
    "LlmBackendError",
    "OfflineReasoner",
    "PerceptionContext",
    "PlanEntry",
    "Resource",
    "ResourceSighting",
    "RetrievalHit",
    "Retriever",
    "RobotProfile",
    "RobotSpec",
    "RobotType",
    "Scheme",
    "SchemeGenerator",
    "Skill",
    "Step",
    "TaskRequest",
    "build_domain",
    "load_domain",
    "load_model",
    "load_paraphrases",
    "resolve_group",
    "scheme_similarity",
    "set_quality",
    "to_assignment_subtasks",
    "validate_answer",
]
