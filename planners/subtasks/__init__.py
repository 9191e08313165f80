"""Edge subtask generation: plan library, retrieval, three-stage reasoning, validation.

Domain data: `load_domain()` (configs/domain/). The generator API is added in
`planners.subtasks.generator`.
"""

from planners.subtasks.domain import DEFAULT_DOMAIN_DIR, DomainError, build_domain, load_domain
from planners.subtasks.domain_model import (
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

__all__ = [
    "DEFAULT_DOMAIN_DIR",
    "Domain",
    "DomainError",
    "ExpertScheme",
    "ExpertStep",
    "FeatureType",
    "GroupSpec",
    "PlanEntry",
    "Resource",
    "RobotSpec",
    "RobotType",
    "Skill",
    "build_domain",
    "load_domain",
]
