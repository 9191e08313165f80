"""One valid example of every message type (test help shipped with the code).

`sample_messages()` returns a dict tag -> message with every optional field filled, so
round-trip, fuzz and documentation code can cover the whole protocol without repeating it.
"""

from __future__ import annotations

from protocols.messages import (
    AdaptationEvent,
    Dispatch,
    GroupPlan,
    MissionSpec,
    OperatorRequest,
    OperatorResponse,
    PlannedTask,
    Position,
    Progress,
    Subtask,
    SubtaskScheme,
    TaskInstance,
)
from protocols.schema import Message
from protocols.telemetry import (
    ActorFailure,
    ActorStatus,
    ErrorReply,
    GroupStatus,
    Heartbeat,
    MemberStatus,
    Observation,
    Ping,
    Pong,
    RobotState,
    StatusQuery,
)


def sample_messages() -> dict[str, Message]:
    """A valid, fully populated instance of every registered message type, by tag."""
    here = Position(x=12.5, y=-3.0, z=1.5)
    explore = Subtask(
        subtask_id="st-1",
        task_id="task-7",
        skill="explore_resource",
        resource="water",
        robot_count=1,
        duration=35.0,
        success_probability=0.7,
        layer=0,
        location=here,
    )
    spray = Subtask(
        subtask_id="st-2",
        task_id="task-7",
        skill="spray_water",
        resource="water",
        robot_count=2,
        duration=30.0,
        success_probability=0.95,
        depends_on=("st-1",),
        layer=1,
    )
    samples: list[Message] = [
        MissionSpec(
            mission_id="m-1",
            formula="F fire_7 & G(casualty -> F rescued)",
            description="put out the fire, rescue anyone found",
            operator_id="op-1",
            priority=2,
            issued_at=0.0,
        ),
        TaskInstance(
            task_id="task-7",
            task_type="gas_fire_high_temperature",
            category="fire_suppression",
            site="tank_farm_b",
            position=here,
            proposition="fire_7",
            detected_by="uav-3",
            detected_at=25.0,
            confidence=0.92,
            attributes={"temperature": "high"},
        ),
        GroupPlan(
            plan_id="plan-1",
            group_id="alpha",
            mission_id="m-1",
            issued_at=26.0,
            revision=1,
            tasks=(
                PlannedTask(
                    task_id="task-7",
                    proposition="fire_7",
                    earliest_start=26.0,
                    expected_end=90.0,
                    after=("task-2",),
                ),
            ),
        ),
        spray,
        SubtaskScheme(
            scheme_id="sch-1",
            task_id="task-7",
            group_id="alpha",
            subtasks=(explore, spray),
            source="plan-library",
            created_at=38.0,
        ),
        Dispatch(
            dispatch_id="d-1",
            robot_id="ugv-2",
            group_id="alpha",
            subtask=spray,
            start_at=75.0,
            partners=("ugv-4",),
            issued_at=40.0,
        ),
        Progress(
            robot_id="ugv-2",
            subtask_id="st-2",
            task_id="task-7",
            state="running",
            fraction=0.4,
            time=87.0,
            dispatch_id="d-1",
            detail="spraying",
        ),
        AdaptationEvent(
            event_id="ev-1",
            kind="new_resource_instance",
            source="edge-alpha",
            subject="water_2",
            time=60.0,
            group_id="alpha",
            detail="closer water at B",
        ),
        OperatorRequest(
            request_id="rq-1",
            group_id="alpha",
            kind="review_scheme",
            prompt="Use scheme sch-1 for task-7?",
            subject="sch-1",
            time=39.0,
            options=("sch-1", "sch-2"),
            deadline=60.0,
        ),
        OperatorResponse(
            request_id="rq-1",
            operator_id="op-1",
            decision="edit",
            time=45.0,
            choice="sch-2",
            edits={"st-2.robot_count": "3"},
            comment="use foam",
        ),
        RobotState(
            robot_id="ugv-2",
            group_id="alpha",
            robot_type="ugv",
            position=here,
            time=87.1,
            heading=1.57,
            speed=2.5,
            battery=0.8,
            mode="working",
            current_subtask="st-2",
            seq=871,
        ),
        Observation(
            observation_id="ob-1",
            robot_id="uav-3",
            feature_type="water_source",
            kind="resource",
            position=here,
            time=58.0,
            confidence=0.85,
            attributes={"volume": "large"},
        ),
        Heartbeat(actor_id="edge-alpha", role="edge", time=10.0, seq=10),
        GroupStatus(
            group_id="alpha",
            edge_id="edge-alpha",
            time=10.0,
            members=(
                MemberStatus(
                    robot_id="ugv-2",
                    alive=True,
                    last_seen=9.9,
                    mode="idle",
                    position=here,
                    samples=99,
                ),
                MemberStatus(robot_id="uav-3", alive=False, last_seen=0.0),
            ),
        ),
        ActorFailure(
            actor_id="edge-alpha", error="RuntimeError: boom", time=11.0, restarts=1, gave_up=False
        ),
        StatusQuery(asker="watch", time=1.0),
        ActorStatus(
            actor_id="cloud",
            role="cloud",
            time=12.0,
            received=120,
            sent=14,
            rejected={"not_msgpack": 3},
            alive=("edge-alpha", "ugv-2"),
            detail={"groups": "2"},
        ),
        Ping(nonce=7, sent_at=123.25, payload="x" * 16),
        Pong(nonce=7, sent_at=123.25, responder="ugv-2"),
        ErrorReply(code="unsupported", message="no handler for ping"),
    ]
    return {msg.TAG: msg for msg in samples}
