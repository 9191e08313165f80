"""Message types and the msgpack codec: round trips, and rejection of bad payloads by field."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
from typing import Any

import msgpack
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ltlswarm import protocols
from ltlswarm.protocols import (
    MESSAGE_TYPES,
    SCHEMA_VERSION,
    MessageError,
    Position,
    RobotState,
    Subtask,
    SubtaskScheme,
    decode,
    encode,
)
from ltlswarm.protocols.samples import sample_messages

SAMPLES: dict[str, Any] = sample_messages()  # dataclasses.fields() wants concrete types
TAGS = sorted(MESSAGE_TYPES)


def _envelope(msg: protocols.Message) -> dict:
    return {"v": SCHEMA_VERSION, "type": msg.TAG, "body": msg.to_plain()}


def test_every_registered_type_has_a_sample() -> None:
    """The shipped samples cover every message type the protocol registers."""
    assert set(SAMPLES) == set(MESSAGE_TYPES)


def test_design_levels_are_all_present() -> None:
    """Every level of the design's data flow has its own message type."""
    needed = {
        "mission_spec",
        "task_instance",
        "group_plan",
        "subtask",
        "dispatch",
        "robot_state",
        "observation",
        "progress",
        "adaptation_event",
        "operator_request",
        "operator_response",
        "heartbeat",
    }
    assert needed <= set(MESSAGE_TYPES)


@pytest.mark.parametrize("tag", TAGS)
def test_round_trip(tag: str) -> None:
    """Encoding then decoding gives back an equal message of the same type."""
    msg = SAMPLES[tag]
    again = decode(encode(msg))
    assert type(again) is type(msg)
    assert again == msg
    assert encode(again) == encode(msg)


@pytest.mark.parametrize("tag", TAGS)
def test_messages_are_immutable(tag: str) -> None:
    """A message cannot be changed after construction."""
    msg = SAMPLES[tag]
    first = dataclasses.fields(msg)[0].name
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(msg, first, "changed")


@pytest.mark.parametrize("tag", TAGS)
def test_truncated_payloads_are_rejected(tag: str) -> None:
    """Every strict prefix of a valid payload is rejected with MessageError, never another error."""
    payload = encode(SAMPLES[tag])
    for length in range(len(payload)):
        with pytest.raises(MessageError) as caught:
            decode(payload[:length])
        field = caught.value.field
        assert field in {"payload", "v", "type"} or field.startswith("body")


@pytest.mark.parametrize("tag", TAGS)
def test_wrong_type_in_any_field_names_that_field(tag: str) -> None:
    """Replacing any field's value with bytes (no field takes bytes) names that field."""
    msg = SAMPLES[tag]
    for field in dataclasses.fields(msg):
        envelope = _envelope(msg)
        envelope["body"][field.name] = b"\xff"
        with pytest.raises(MessageError) as caught:
            decode(msgpack.packb(envelope))
        assert caught.value.field == f"body.{field.name}", str(caught.value)
        assert caught.value.reason == "bad_field"


@pytest.mark.parametrize("tag", TAGS)
def test_missing_required_field_is_named(tag: str) -> None:
    """Dropping a required field names it as missing."""
    msg = SAMPLES[tag]
    required = [
        f.name
        for f in dataclasses.fields(msg)
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    ]
    for name in required:
        envelope = _envelope(msg)
        del envelope["body"][name]
        with pytest.raises(MessageError, match="missing") as caught:
            decode(msgpack.packb(envelope))
        assert caught.value.field == f"body.{name}"


def test_wrong_version_is_rejected() -> None:
    """A payload of another schema version is rejected on the version field."""
    envelope = _envelope(SAMPLES["heartbeat"])
    for version in (0, SCHEMA_VERSION + 1, "1", None, 1.0):
        envelope["v"] = version
        with pytest.raises(MessageError) as caught:
            decode(msgpack.packb(envelope))
        assert (caught.value.field, caught.value.reason) == ("v", "bad_version")


def test_unknown_type_and_bad_envelopes() -> None:
    """Unknown tags, non-map payloads, extra envelope keys and garbage are each rejected."""
    cases = {
        msgpack.packb({"v": SCHEMA_VERSION, "type": "nope", "body": {}}): ("type", "unknown_type"),
        msgpack.packb([1, 2, 3]): ("payload", "not_envelope"),
        msgpack.packb({"v": 1, "type": "ping", "body": {"nonce": 1}, "x": 1}): (
            "x",
            "not_envelope",
        ),
        msgpack.packb({"v": 1, "type": "ping"}): ("body", "not_envelope"),
        msgpack.packb({"v": 1, "type": "ping", "body": [1]}): ("body", "bad_field"),
        b"\xc1": ("payload", "not_msgpack"),
        b"": ("payload", "not_msgpack"),
        encode(SAMPLES["ping"]) + b"\x00": ("payload", "not_msgpack"),
        b"\x00" * (protocols.codec.MAX_PAYLOAD_BYTES + 1): ("payload", "too_large"),
        msgpack.packb({1: 2}): ("payload", "not_msgpack"),  # non-string map key
    }
    for payload, (field, reason) in cases.items():
        with pytest.raises(MessageError) as caught:
            decode(payload)
        assert (caught.value.field, caught.value.reason) == (field, reason), payload[:20]


def test_unknown_field_is_named() -> None:
    """A field the type does not have is rejected by name."""
    envelope = _envelope(SAMPLES["ping"])
    envelope["body"]["colour"] = "red"
    with pytest.raises(MessageError) as caught:
        decode(msgpack.packb(envelope))
    assert caught.value.field == "body.colour"


def test_nested_field_path_is_named() -> None:
    """A bad value deep inside a nested record names its full path."""
    envelope = _envelope(SAMPLES["subtask_scheme"])
    envelope["body"]["subtasks"][1]["success_probability"] = 1.5
    with pytest.raises(MessageError) as caught:
        decode(msgpack.packb(envelope))
    assert caught.value.field == "body.subtasks[1].success_probability"
    envelope = _envelope(SAMPLES["robot_state"])
    envelope["body"]["position"]["y"] = "north"
    with pytest.raises(MessageError) as caught:
        decode(msgpack.packb(envelope))
    assert caught.value.field == "body.position.y"


def test_semantic_constraints() -> None:
    """Ranges, ids, literals, DAG references and finite numbers are enforced on construction."""
    here = Position(x=0, y=0)
    with pytest.raises(MessageError, match="robot_id"):
        RobotState(robot_id="a/b", group_id="g", robot_type="uav", position=here, time=0)
    with pytest.raises(MessageError, match="battery"):
        RobotState(robot_id="a", group_id="g", robot_type="uav", position=here, time=0, battery=2)
    with pytest.raises(MessageError, match="mode"):
        RobotState(
            robot_id="a", group_id="g", robot_type="uav", position=here, time=0,
            mode="dancing",  # type: ignore[arg-type]
        )
    with pytest.raises(MessageError, match="time"):
        RobotState(robot_id="a", group_id="g", robot_type="uav", position=here, time=-1)
    with pytest.raises(MessageError, match="x"):
        Position(x=math.nan, y=0)
    with pytest.raises(MessageError, match="robot_count"):
        Subtask(subtask_id="s", task_id="t", skill="k", robot_count=0)
    with pytest.raises(MessageError, match="depends_on"):
        Subtask(subtask_id="s", task_id="t", skill="k", depends_on=("s",))
    with pytest.raises(MessageError, match=r"subtasks\[0\].depends_on"):
        SubtaskScheme(
            scheme_id="x",
            task_id="t",
            group_id="g",
            subtasks=(Subtask(subtask_id="s", task_id="t", skill="k", depends_on=("ghost",)),),
        )
    with pytest.raises(MessageError, match=r"subtasks\[1\].subtask_id"):
        SubtaskScheme(
            scheme_id="x",
            task_id="t",
            group_id="g",
            subtasks=(
                Subtask(subtask_id="s", task_id="t", skill="k"),
                Subtask(subtask_id="s", task_id="t", skill="k"),
            ),
        )
    with pytest.raises(MessageError, match="edits"):
        protocols.OperatorResponse(request_id="r", operator_id="o", decision="edit", time=0)


def test_bools_are_not_numbers_and_ints_widen_to_float() -> None:
    """True is not accepted as a number; an integer for a float field becomes a float."""
    with pytest.raises(MessageError, match="nonce"):
        protocols.Ping(nonce=True)
    assert isinstance(Position(x=1, y=2).x, float)


def test_decode_expected_type() -> None:
    """decode(payload, expected) rejects a valid message of another type."""
    payload = encode(SAMPLES["ping"])
    assert decode(payload, protocols.Ping).nonce == 7
    with pytest.raises(MessageError) as caught:
        decode(payload, RobotState)
    assert caught.value.reason == "wrong_message"


def test_json_line_and_invalid_description() -> None:
    """to_json gives one JSON line with the tag; describe_payload reports invalid payloads."""
    line = protocols.to_json(SAMPLES["robot_state"])
    assert "\n" not in line and json.loads(line)["type"] == "robot_state"
    report = json.loads(protocols.describe_payload(b"\x93\x01"))
    assert report["type"] == "invalid" and report["field"] == "payload"


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=200))
def test_random_bytes_never_raise_anything_but_message_error(payload: bytes) -> None:
    """Arbitrary bytes either decode to a valid message or raise MessageError."""
    with contextlib.suppress(MessageError):
        decode(payload)


_plain_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**63), 2**64 - 1)
    | st.floats()
    | st.text(max_size=20)
    | st.binary(max_size=10),
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=8), children, max_size=4)
    ),
    max_leaves=20,
)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(TAGS), st.data())
def test_random_field_values_never_raise_anything_but_message_error(tag: str, data) -> None:
    """A well-formed envelope with random values in random fields decodes or raises MessageError."""
    envelope = _envelope(SAMPLES[tag])
    names = [f.name for f in dataclasses.fields(SAMPLES[tag])]
    for name in data.draw(st.lists(st.sampled_from(names), max_size=3)):
        envelope["body"][name] = data.draw(_plain_values)
    try:
        decoded = decode(msgpack.packb(envelope))
    except MessageError:
        return
    assert decode(encode(decoded)) == decoded


def test_a_task_category_is_the_domains_word_not_a_fixed_list() -> None:
    """Another domain's category travels (an edge once crashed on one); a category that
    is not an identifier is refused like any bad id."""
    from ltlswarm.protocols import MessageError, decode, encode
    from ltlswarm.protocols.messages import Position, TaskInstance

    flood = TaskInstance(task_id="w1", task_type="stranded_car", category="flood_rescue",
                         site="town", position=Position(x=1.0, y=2.0), proposition="car_1",
                         detected_by="boat1", detected_at=3.0)
    assert decode(encode(flood), TaskInstance).category == "flood_rescue"
    with pytest.raises(MessageError, match="category"):
        TaskInstance(task_id="w2", task_type="x", category="two words", site="town",
                     position=Position(x=1.0, y=2.0), proposition="x_1", detected_by="b",
                     detected_at=3.0)
