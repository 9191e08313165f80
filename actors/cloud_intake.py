"""What the mission cloud does with new input: tasks, type approvals, resources, missions.

Part of `ltlswarm.actors.mission_cloud` (see its docstring): a new task is named and either waits
for the next batch or, for a type new to the run, is held while the operator is asked;
approved types re-derive the template's R-poset; resource reports are stored; operator
missions are checked and monitored. Lifecycle and batches: `ltlswarm.actors.cloud_flow`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import structlog

from ltlswarm.actors.cloud_flow import persist
from ltlswarm.actors.cloud_state import CloudTask, MissionRun
from ltlswarm.actors.missions_builder import type_precedence
from ltlswarm.actors.store import ResourceRecord
from ltlswarm.planners.ltl import MissionAutomata, rposet
from ltlswarm.protocols.messages import MissionSpec, OperatorResponse, TaskInstance
from ltlswarm.protocols.mission import MissionStatus, ResourceReport
from ltlswarm.protocols.operator_flow import (
    KIND_SPECS,
    OperatorFlowError,
    RequestKind,
    Resolution,
    choice_for_decision,
)

if TYPE_CHECKING:
    from ltlswarm.actors.mission_cloud import MissionCloud

log = structlog.get_logger("ltlswarm.cloud")
APPROVING = frozenset({"approve", "edit"})


# ---------------------------------------------------------------- new tasks and types
async def on_task_instance(cloud: MissionCloud, msg: TaskInstance) -> None:
    """A confirmed task from an edge: name it, then queue it or ask about its new type."""
    if msg.task_id in cloud.tasks:
        return  # a repeat of a report already known
    now = max(0.0, cloud.now())
    task_type, category, abbreviation, skills, duration = cloud.facts_of(msg)
    group = cloud.group_of_robot(msg.detected_by) or msg.attributes.get("group", "")
    task = CloudTask(
        task_id=msg.task_id,
        task_type=task_type,
        category=category,
        abbreviation=abbreviation,
        proposition=cloud._namer.name(abbreviation, msg.proposition),
        site=(msg.position.x, msg.position.y),
        skills=skills,
        duration=duration,
        detected_at=msg.detected_at,
        source_group=group,
        feature_id=msg.attributes.get("feature_id"),
        updated_at=now,
    )
    cloud.tasks[task.task_id] = task
    if abbreviation in cloud.known_types:
        cloud.raise_event("new_task_instance", task.task_id, f"{task_type} as {task.proposition}",
                          group)
    elif abbreviation in cloud.requests.values():
        task.held = True  # the operator is already asked about this type
    else:
        cloud.raise_event("new_task_type", task.task_id,
                          f"first {task_type} ({abbreviation}) of the run", group)
        if cloud.settings.ask_operator_new_types:
            task.held = True
            cloud.ask_operator(
                group or cloud.default_group(), task.task_id, abbreviation,
                f"New task type {task_type} ({task.proposition}) at "
                f"({task.site[0]:.0f}, {task.site[1]:.0f}): add it to the missions?",
            )
        else:
            await approve_type(cloud, abbreviation, category)
    await persist(cloud, "task_instance", [task])


async def approve_type(cloud: MissionCloud, abbreviation: str, category: str) -> None:
    """A type joins the mission template: re-derive the type-level R-poset."""
    types = {**cloud.known_types, abbreviation: category}
    cloud.precedence = await cloud.timed("task_comprehension", "new_task_type",
                                         type_precedence, types)
    cloud.known_types = types
    cloud._fresh_types.add(abbreviation)
    if cloud.store is not None:
        cloud.store.put_meta("known_types", types)
    released = [t for t in cloud.tasks.values() if t.held and t.abbreviation == abbreviation]
    for task in released:
        task.held = False
    if released:
        await persist(cloud, "new_task_type", released)


async def apply_resolution(cloud: MissionCloud, resolution: Resolution) -> None:
    """An answered or defaulted new_task_type request takes effect."""
    abbreviation = cloud.requests.pop(resolution.request_id, None)
    if abbreviation is None:
        return
    log.info("cloud.operator_resolution", type=abbreviation, choice=resolution.choice,
             by=resolution.by)
    held = [t for t in cloud.tasks.values() if t.held and t.abbreviation == abbreviation]
    if resolution.choice in APPROVING:
        await approve_type(cloud, abbreviation, held[0].category if held else "other")
        return
    for task in held:
        task.held, task.state = False, "cancelled"
        task.cause = f"operator rejected the new task type {task.task_type}"
        cloud.publish_status(task, "cancelled", task.cause)
    await persist(cloud, "operator_reject", held)


async def on_operator_response(cloud: MissionCloud, msg: OperatorResponse) -> None:
    """An answer to one of the cloud's requests (others belong to the edges)."""
    if msg.request_id not in cloud.requests:
        return
    options = KIND_SPECS[RequestKind.NEW_TASK_TYPE].options
    choice = msg.choice if msg.choice in options else choice_for_decision(
        "new_task_type", msg.decision)
    try:
        outcome = cloud.flow.answer(msg.request_id, choice, max(0.0, cloud.now()))
    except OperatorFlowError as error:
        log.warning("cloud.bad_operator_answer", request=msg.request_id, error=str(error))
        return
    if outcome.applied_default is not None:
        await apply_resolution(cloud, outcome.applied_default)
    elif outcome.accepted and outcome.resolution is not None:
        await apply_resolution(cloud, outcome.resolution)


# ---------------------------------------------------------------- resources and missions
async def on_resource(cloud: MissionCloud, msg: ResourceReport) -> None:
    """Store a resource report (the repository other groups and restarts read)."""
    store = cloud.store
    if store is None:
        return
    record = ResourceRecord(
        resource_id=msg.resource_id,
        type=msg.resource_type,
        state="available" if msg.available else "used_up",
        position=(msg.position.x, msg.position.y),
        found_at=msg.time,
        group=msg.group_id,
        data={"reported_by": msg.reported_by, "quantity": msg.quantity,
              "confidence": msg.confidence},
    )
    await cloud.timed("data_management", "resource_report", store.upsert_resource, record)


async def on_mission_spec(cloud: MissionCloud, msg: MissionSpec) -> None:
    """An operator's mission over known tasks: monitor it and add its precedence."""
    if msg.mission_id in cloud.missions:
        return

    def comprehend():
        automata = MissionAutomata.from_formula(msg.formula)
        return automata, rposet(automata)

    try:
        automata, poset = await cloud.timed("task_comprehension", "mission_spec", comprehend)
    except (ValueError, RecursionError) as error:
        _reject(cloud, msg, f"rejected: {type(error).__name__}: {error}")
        return
    by_proposition = {t.proposition: t for t in cloud.tasks.values()}
    undefined = automata.undefined_propositions(by_proposition)
    if undefined:
        _reject(cloud, msg, f"rejected: undefined propositions {', '.join(sorted(undefined))}")
        return
    done = sorted((t for t in by_proposition.values() if t.state == "completed"),
                  key=lambda t: t.updated_at)
    trace = [t.proposition for t in done if t.proposition in automata.propositions]
    now = max(0.0, cloud.now())
    run = MissionRun(msg.mission_id, msg.formula, automata, automata.run(trace), trace=trace,
                     kind="operator", updated_at=now)
    cloud.missions[run.mission_id] = run
    changed: set[str] = set()
    touched = []
    for before, after in poset.precedence:
        first, second = by_proposition[before], by_proposition[after]
        if second.open and not first.final and first.task_id not in second.after:
            second.after = (*second.after, first.task_id)
            touched.append(second)
            changed.add(second.group or "")
    await persist(cloud, "mission_spec", touched, [run])
    cloud.publish_plans({g for g in changed if g})
    cloud.publish_mission(run, f"accepted from {msg.operator_id}")


def _reject(cloud: MissionCloud, msg: MissionSpec, detail: str) -> None:
    log.warning("cloud.mission_rejected", mission=msg.mission_id, detail=detail)
    cloud.publish(
        cloud.keys.mission_status(),
        MissionStatus(mission_id=msg.mission_id, status="pending",
                      time=max(0.0, cloud.now()), distance=None,
                      detail=detail[:2000]),
    )
