"""What the edge makes of its robots' observations: tasks, resources, questions.

Each member `Observation` goes through context analysis (`planners.edge.context`: merge
repeated sightings, task vs resource, module context_analysis). A confident task becomes a
`TaskInstance` for the cloud (task id = the world feature id, proposition `<abbr>_<n>`;
module detection); a doubtful one asks the operator (`low_confidence_detection`, default
confirm). A resource is reported (`ResourceReport`) and raises `new_resource_type` (the
first of its type: waiting tasks get their schemes regenerated) or `new_resource_instance`
(pending searches for it go straight there and the dispatcher re-plans).
"""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

from ltlswarm.planners.assignment import rolling
from ltlswarm.planners.edge.assignment import assign
from ltlswarm.planners.edge.base import EdgeBase
from ltlswarm.planners.edge.context import Finding, proposition_for
from ltlswarm.planners.edge.generation import generate
from ltlswarm.planners.edge.plans import on_instance
from ltlswarm.planners.edge.policy import resource_of, waiting_on
from ltlswarm.protocols.messages import Position, TaskInstance
from ltlswarm.protocols.mission import ResourceReport
from ltlswarm.protocols.telemetry import Observation

Flow = Generator[Any, Any, None]


def on_observation(edge: EdgeBase, obs: Observation) -> Flow:
    """Context analysis of one member observation."""
    started = edge.stopwatch()
    finding = edge.analyzer.analyse(obs)
    if finding.kind == "duplicate":
        return
    edge.timing("context_analysis", "observation", edge.stopwatch() - started)
    yield from on_finding(edge, finding)


def on_finding(edge: EdgeBase, finding: Finding) -> Flow:
    """Act on what context analysis concluded."""
    if finding.kind == "ask":
        edge.start(ask_detection(edge, finding), "low_confidence_detection")
    elif finding.kind == "task":
        publish_task(edge, finding)
    elif finding.kind in ("new_resource_type", "new_resource_instance"):
        yield from on_resource(edge, finding)


def ask_detection(edge: EdgeBase, finding: Finding) -> Flow:
    """A doubtful detection: the operator confirms, reclassifies or rejects it."""
    payload = {"feature_id": finding.feature_id, "type_guess": finding.feature_type,
               "confidence": finding.confidence, "robot_id": finding.robot_id}
    prompt = (f"low confidence detection of feature {finding.feature_id}: "
              f"type={finding.feature_type} confidence={finding.confidence:.2f} "
              f"by {finding.robot_id} at ({finding.position[0]:.0f}, {finding.position[1]:.0f})")
    resolution = yield from edge.ask("low_confidence_detection", finding.feature_id, prompt,
                                     payload)
    started = edge.stopwatch()
    value = resolution.value if isinstance(resolution.value, str) else None
    try:
        resolved = edge.analyzer.resolve(finding.feature_id, resolution.choice, value)
    except KeyError:
        return  # settled meanwhile by a confident sighting
    edge.timing("context_analysis", "operator", edge.stopwatch() - started)
    yield from on_finding(edge, resolved)


def publish_task(edge: EdgeBase, finding: Finding) -> None:
    """A confirmed task goes to the cloud (once: another group may have reported it)."""
    if finding.feature_id in edge.instances or finding.feature_id in edge.published:
        return
    started = edge.stopwatch()
    feature_type = finding.feature_type
    spec = edge.domain.feature_types[feature_type]
    instance = TaskInstance(
        task_id=finding.feature_id, task_type=feature_type,
        category=spec.category or "other", site=f"{edge.group}_area",
        position=Position(x=finding.position[0], y=finding.position[1]),
        proposition=proposition_for(edge.domain, feature_type, finding.feature_id),
        detected_by=finding.robot_id, detected_at=max(0.0, finding.time),
        confidence=finding.confidence,
        attributes={"feature_id": finding.feature_id, "group": edge.group},
    )
    on_instance(edge, instance)  # known here at once: our queued tasks may have to wait
    edge.published.add(instance.task_id)
    edge.send(edge.keys.tasks(), instance, to=edge.roster.cloud_id)
    edge.timing("detection", "observation", edge.stopwatch() - started)


def on_resource(edge: EdgeBase, finding: Finding) -> Flow:
    """Report a resource; regenerate or re-plan what waits for it."""
    kind = finding.kind
    edge.publish(edge.keys.resources(edge.group), ResourceReport(
        resource_id=finding.feature_id, resource_type=finding.feature_type,
        position=Position(x=finding.position[0], y=finding.position[1]), group_id=edge.group,
        reported_by=finding.robot_id, time=max(0.0, edge.now), confidence=finding.confidence))
    edge.raise_event(kind, finding.feature_id,
                     f"{finding.feature_type} seen by {finding.robot_id}")
    if kind == "new_resource_type":
        for task in edge.tasks.values():
            if (task.open and (task.released or task.staged)
                    and waiting_on(edge, task, finding.feature_type)):
                edge.start(generate(edge, task, "new_resource_type"), "regenerate")
        return
    waiting = [sid for sid, spec in edge.dispatcher.subtasks.items()
               if edge.dispatcher.state[sid] == "pending"
               and spec.skill in edge.domain.exploration_skills
               and resource_of(edge, sid) == finding.feature_type]
    if waiting:
        event = rolling.ResourceMoved(max(0.0, edge.now), tuple(waiting), finding.position)
        yield from assign(edge, event, "new_resource_instance")
