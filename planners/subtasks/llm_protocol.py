"""What subtask generation needs from an LLM backend, and how its answers are read.

A backend (the HTTP clients are in `ltlswarm.drivers.llm`) is any object with `name`,
`uses_llm = True` and `async chat(messages, schema) -> str` returning the model's message
content, raising `LlmBackendError` when the endpoint fails (timeout, HTTP error, bad
envelope) after its own bounded retries. This module is pure: it only parses what the
backend returned.
"""

from __future__ import annotations

import json
import re
from typing import Any, Protocol


class LlmBackendError(RuntimeError):
    """The LLM endpoint did not produce an answer (after its retries); says why."""


class MalformedAnswer(ValueError):
    """The model's content is not the JSON object asked for; says what is wrong."""


class ChatModel(Protocol):
    """An LLM chat endpoint."""

    name: str
    uses_llm: bool

    async def chat(self, messages: list[dict[str, str]], schema: dict[str, Any]) -> str:
        """The content of the model's reply to `messages`, asked to follow `schema`."""
        ...


MAX_ANSWER_CHARS = 200_000
_THINK = re.compile(r"<think>.*?</think>", re.S | re.I)
_FENCE = re.compile(r"^```(?:json)?\s*(.*?)\s*```$", re.S | re.I)


def parse_json_answer(content: str) -> tuple[dict[str, Any], list[str]]:
    """The JSON object in `content` and notes on leniencies applied; MalformedAnswer if none.

    Accepted around the object: a reasoning model's <think>...</think> block and one
    Markdown code fence (both noted). Anything else that is not one JSON object is
    rejected with the parser's message.
    """
    notes: list[str] = []
    if len(content) > MAX_ANSWER_CHARS:
        raise MalformedAnswer(f"answer is {len(content)} characters long; at most "
                              f"{MAX_ANSWER_CHARS} are read")
    text = content.strip()
    if _THINK.search(text):
        text = _THINK.sub("", text).strip()
        notes.append("removed a <think> block before the JSON")
    fenced = _FENCE.match(text)
    if fenced:
        text = fenced.group(1)
        notes.append("removed a Markdown code fence around the JSON")
    try:
        value = json.loads(text)
    except RecursionError as exc:
        raise MalformedAnswer("answer is nested too deeply to be a scheme list") from exc
    except json.JSONDecodeError as exc:
        preview = text[:80].replace("\n", " ")
        raise MalformedAnswer(f"answer is not valid JSON ({exc.msg} at line {exc.lineno} "
                              f"column {exc.colno}); it began: {preview!r}") from exc
    if not isinstance(value, dict):
        raise MalformedAnswer(f"answer must be a JSON object, got {type(value).__name__}")
    return value, notes
