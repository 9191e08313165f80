"""What the cloud does with new input: tasks, type approvals, resources, operator missions.

A new task is named (`<abbreviation>_<n>`) and either waits for the next batch or, for a
type new to the run, is held while the operator is asked (`new_task_type`; at the deadline
the safe default, approve, applies). An approved type re-derives the type order
(module task_comprehension: the type-level order of the declared missions). Every new
task joins the global trace (`found`, module declared) and may make queued tasks of any
group wait. Resource reports are stored; an operator's `MissionSpec` is
checked (every proposition must name a known task) and monitored, and its R-poset adds
`after` edges between open tasks. Functions that compute are processes (generators).
"""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

from ltlswarm.planners.cloud import declared
from ltlswarm.planners.cloud.base import CloudBase, Persist
from ltlswarm.planners.cloud.state import CloudTask, MissionRun
from ltlswarm.planners.ltl import LtlSyntaxError, MissionAutomata, parse, rposet
from ltlswarm.planners.ltl.parametric import type_order, typed_proposition
from ltlswarm.protocols.messages import MissionSpec, OperatorResponse, TaskInstance
from ltlswarm.protocols.mission import ResourceReport
from ltlswarm.protocols.operator_flow import (
    KIND_SPECS,
    OperatorFlowError,
    RequestKind,
    Resolution,
    choice_for_decision,
)
from ltlswarm.protocols.records import ResourceRecord

APPROVING = frozenset({"approve", "edit"})
Flow = Generator[Any, Any, None]


def on_task_instance(cloud: CloudBase, msg: TaskInstance) -> Flow:
    """A confirmed task from an edge: name it, then queue it or ask about its new type."""
    if msg.task_id in cloud.tasks:
        return  # a repeat of a report already known
    now = max(0.0, cloud.now)
    task_type, category, abbreviation, skills, duration = cloud.facts_of(msg)
    group = cloud.roster.group_of_robot(msg.detected_by) or msg.attributes.get("group", "")
    task = CloudTask(
        task_id=msg.task_id, task_type=task_type, category=category,
        abbreviation=abbreviation, proposition=cloud.namer.name(abbreviation, msg.proposition),
        site=(msg.position.x, msg.position.y), skills=skills, duration=duration,
        detected_at=msg.detected_at, source_group=group,
        feature_id=msg.attributes.get("feature_id"), updated_at=now,
    )
    cloud.tasks[task.task_id] = task
    declared.record(cloud, task, "found", now)
    declared.hold_back(cloud, task)
    if abbreviation in cloud.known_types:
        cloud.raise_event("new_task_instance", task.task_id,
                          f"{task_type} as {task.proposition}", group)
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
            yield from approve_type(cloud, abbreviation, category)
    cloud.persist("task_instance", [task])


def approve_type(cloud: CloudBase, abbreviation: str, category: str) -> Flow:
    """A type joins the run: re-derive the type-level order of the declared missions."""
    types = {**cloud.known_types, abbreviation: category}
    cloud.precedence = yield from cloud.compute(
        "task_comprehension", "new_task_type", type_order,
        tuple(cloud.monitor.missions.values()), tuple(types))
    cloud.known_types = types
    cloud.fresh_types.add(abbreviation)
    cloud.remember("known_types", types)
    released = [t for t in cloud.tasks.values() if t.held and t.abbreviation == abbreviation]
    for task in released:
        task.held = False
    if released:
        cloud.persist("new_task_type", released)


def apply_resolution(cloud: CloudBase, resolution: Resolution) -> Flow:
    """An answered or defaulted new_task_type request takes effect."""
    abbreviation = cloud.requests.pop(resolution.request_id, None)
    if abbreviation is None:
        return
    cloud.log("info", "cloud.operator_resolution", type=abbreviation, choice=resolution.choice,
              by=resolution.by)
    held = [t for t in cloud.tasks.values() if t.held and t.abbreviation == abbreviation]
    if resolution.choice in APPROVING:
        yield from approve_type(cloud, abbreviation, held[0].category if held else "other")
        return
    for task in held:
        task.held, task.state = False, "cancelled"
        task.cause = f"operator rejected the new task type {task.task_type}"
        cloud.publish_status(task, "cancelled", task.cause)
        declared.record(cloud, task, "ended", cloud.now)
    cloud.persist("operator_reject", held)


def on_operator_response(cloud: CloudBase, msg: OperatorResponse) -> Flow:
    """An answer to one of the cloud's requests (others belong to the edges)."""
    if msg.request_id not in cloud.requests:
        return
    options = KIND_SPECS[RequestKind.NEW_TASK_TYPE].options
    choice = msg.choice if msg.choice in options else choice_for_decision(
        "new_task_type", msg.decision)
    try:
        outcome = cloud.flow.answer(msg.request_id, choice, max(0.0, cloud.now))
    except OperatorFlowError as error:
        cloud.log("warning", "cloud.bad_operator_answer", request=msg.request_id,
                  error=str(error))
        return
    if outcome.applied_default is not None:
        yield from apply_resolution(cloud, outcome.applied_default)
    elif outcome.accepted and outcome.resolution is not None:
        yield from apply_resolution(cloud, outcome.resolution)


def on_resource(cloud: CloudBase, msg: ResourceReport) -> None:
    """Store a resource report (the repository other groups and restarts read)."""
    record = ResourceRecord(
        resource_id=msg.resource_id, type=msg.resource_type,
        state="available" if msg.available else "used_up",
        position=(msg.position.x, msg.position.y), found_at=msg.time, group=msg.group_id,
        data={"reported_by": msg.reported_by, "quantity": msg.quantity,
              "confidence": msg.confidence},
    )
    cloud.emit(Persist(trigger="resource_report", resources=(record,)))


def _comprehend(formula: str) -> tuple[MissionAutomata, Any]:
    automata = MissionAutomata.from_formula(formula)
    return automata, rposet(automata)


def on_mission_spec(cloud: CloudBase, msg: MissionSpec) -> Flow:
    """An operator's mission: over task types' events, a declared mission
    (`declared.submit`); over known tasks, monitored with its precedence added; or the
    withdrawal of a declared one."""
    if msg.withdraw:
        declared.withdraw_mission(cloud, msg)
        return
    try:
        names = parse(msg.formula).propositions()
    except (LtlSyntaxError, RecursionError) as error:
        declared.refuse(cloud, msg, f"rejected: {error}")
        return
    kind = declared.is_declared(names)
    if kind is None:
        typed = sorted(n for n in names if typed_proposition(n))
        other = sorted(n for n in names if not typed_proposition(n))
        declared.refuse(cloud, msg, f"rejected: it mixes typed events ({', '.join(typed)}) "
                                    f"and other propositions ({', '.join(other)}): a declared "
                                    "mission's propositions are <event>_<type> (events found, "
                                    "start, done, ended)")
        return
    if kind:
        yield from declared.submit(cloud, msg)
        return
    if msg.mission_id in cloud.missions:
        return
    try:
        automata, poset = yield from cloud.compute("task_comprehension", "mission_spec",
                                                   _comprehend, msg.formula)
    except (ValueError, RecursionError) as error:
        declared.refuse(cloud, msg, f"rejected: {type(error).__name__}: {error}")
        return
    by_proposition = {t.proposition: t for t in cloud.tasks.values()}
    undefined = automata.undefined_propositions(by_proposition)
    if undefined:
        declared.refuse(cloud, msg,
                        f"rejected: undefined propositions {', '.join(sorted(undefined))}")
        return
    done = sorted((t for t in by_proposition.values() if t.state == "completed"),
                  key=lambda t: t.updated_at)
    trace = [t.proposition for t in done if t.proposition in automata.propositions]
    run = MissionRun(msg.mission_id, msg.formula, automata, automata.run(trace), trace=trace,
                     kind="operator", updated_at=max(0.0, cloud.now))
    cloud.missions[run.mission_id] = run
    changed: set[str] = set()
    touched = []
    for before, after in poset.precedence:
        first, second = by_proposition[before], by_proposition[after]
        if second.open and not first.final and first.task_id not in second.after:
            second.after = (*second.after, first.task_id)
            touched.append(second)
            changed.add(second.group or "")
    cloud.persist("mission_spec", touched, [run])
    cloud.publish_plans({g for g in changed if g})
    cloud.publish_mission(run, f"accepted from {msg.operator_id}")

