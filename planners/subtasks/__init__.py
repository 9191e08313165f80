"""Edge subtask generation: plan library, retrieval, three-stage reasoning, validation.

Public API (see docs/subtasks.md):

    domain = load_domain()                                   # configs/domain/chemical_plant
    generator = SchemeGenerator(domain, KeywordRetriever(domain.plans), reasoner=None)
    result = generator.generate(TaskRequest(...), GroupProfile(...), PerceptionContext(...))
    subtasks = to_assignment_subtasks(result.schemes[0], task, context)

Everything here is pure. `reasoner=None` is the offline reasoner (no LLM). The I/O parts
live in `ltlswarm.drivers.llm`: the HTTP LLM backends (`make_chat_model(LlmSettings.
from_env())`), the sentence-transformers `EmbeddingRetriever`, and `scheme_generator(...)`
/ `make_generator()`, generators wired for an event loop (`await generator.generate_async
(...)`, the edge actor's path).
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
    EmbeddingModelError,
    KeywordRetriever,
    Retriever,
)
from ltlswarm.planners.subtasks.similarity import scheme_similarity, set_quality
from ltlswarm.planners.subtasks.validation import validate_answer

__all__ = [
    "DEFAULT_DOMAIN_DIR",
    "OFFLINE_REASONER_NAME",
    "ChatModel",
    "Domain",
    "DomainError",
    "EmbeddingModelError",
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
    "load_paraphrases",
    "resolve_group",
    "scheme_similarity",
    "set_quality",
    "to_assignment_subtasks",
    "validate_answer",
]
