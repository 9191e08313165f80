"""LLM chat backends over HTTP (httpx, async): Ollama's native API and OpenAI-compatible servers.

- `OllamaChat`: POST `{endpoint}/api/chat` with `stream: false` and the JSON schema as
  `format` (Ollama's structured outputs); the reply is `message.content`.
- `OpenAIChat`: POST `{endpoint}/v1/chat/completions` (vLLM, llama.cpp server, LM Studio,
  hosted APIs); `response_format` is `json_schema` (default), `json_object` or omitted;
  the reply is `choices[0].message.content`; an API key goes in `Authorization: Bearer`.
  A server that answers HTTP 400 about `response_format` to `json_schema` is asked again
  with `json_object`, and keeps that setting.

Both time out after `timeout_s` per request and retry timeouts, connection errors, HTTP
429 and 5xx up to `retries` more times with exponential backoff; other HTTP errors and
malformed envelopes fail at once. Failure raises `LlmBackendError` with the reason.
"""

from __future__ import annotations

import asyncio
import json
from typing import Any

import httpx
import structlog

from ltlswarm.planners.subtasks.llm_protocol import LlmBackendError

RETRYABLE_STATUS = frozenset({408, 425, 429, 500, 502, 503, 504})
_log = structlog.get_logger(__name__)


class _HttpChat:
    """Shared request/retry logic; subclasses define the URL, body and envelope."""

    api = "http"
    uses_llm = True

    def __init__(self, endpoint: str, model: str, *, api_key: str | None = None,
                 timeout_s: float = 60.0, retries: int = 2, backoff_s: float = 0.5,
                 temperature: float = 0.0) -> None:
        if not endpoint or not model:
            raise ValueError(f"{type(self).__name__} needs an endpoint and a model")
        if not timeout_s > 0:
            raise ValueError(f"{type(self).__name__}: timeout must be positive, got {timeout_s}")
        self.endpoint = endpoint.rstrip("/")
        self.model, self.api_key = model, api_key
        self.timeout_s, self.retries, self.backoff_s = timeout_s, max(0, retries), backoff_s
        self.temperature = temperature
        self.name = f"{self.api}:{model}"
        self.requests_sent = 0

    def url(self) -> str:
        raise NotImplementedError

    def body(self, messages: list[dict[str, str]], schema: dict[str, Any]) -> dict[str, Any]:
        raise NotImplementedError

    def content(self, envelope: Any) -> str:
        raise NotImplementedError

    def degrade(self, response: httpx.Response) -> bool:
        """Whether a client error means "feature unsupported" and a simpler body may work."""
        return False

    def headers(self) -> dict[str, str]:
        return {"Authorization": f"Bearer {self.api_key}"} if self.api_key else {}

    async def chat(self, messages: list[dict[str, str]], schema: dict[str, Any]) -> str:
        """The model's reply content; LlmBackendError after bounded retries."""
        body, last = self.body(messages, schema), "no attempt made"
        failures = 0
        async with httpx.AsyncClient(timeout=self.timeout_s) as client:
            while failures <= self.retries:
                self.requests_sent += 1
                try:
                    response = await client.post(self.url(), json=body, headers=self.headers())
                except httpx.TimeoutException:
                    last = f"timed out after {self.timeout_s:g} s"
                except httpx.TransportError as exc:
                    last = f"connection failed: {exc!r}"
                else:
                    if response.status_code < 400:
                        return self._read(response)
                    if response.status_code in RETRYABLE_STATUS:
                        last = f"HTTP {response.status_code}: {response.text[:200]!r}"
                    elif self.degrade(response):  # a simpler request; not a failure
                        body = self.body(messages, schema)
                        continue
                    else:
                        raise LlmBackendError(f"{self.name} at {self.url()}: HTTP "
                                              f"{response.status_code} (not retried): "
                                              f"{response.text[:200]!r}")
                failures += 1
                _log.warning("llm_request_failed", backend=self.name, attempt=failures,
                             reason=last)
                if failures <= self.retries:
                    await asyncio.sleep(self.backoff_s * 2 ** (failures - 1))
        raise LlmBackendError(f"{self.name} at {self.url()}: {last} "
                              f"(after {failures} attempts)")

    def _read(self, response: httpx.Response) -> str:
        try:
            text = self.content(response.json())
        except (json.JSONDecodeError, KeyError, IndexError, TypeError) as exc:
            raise LlmBackendError(f"{self.name}: reply envelope is not the {self.api} format "
                                  f"({exc!r}): {response.text[:200]!r}") from exc
        if not isinstance(text, str):
            raise LlmBackendError(f"{self.name}: reply content is not text: {text!r}")
        return text


class OllamaChat(_HttpChat):
    """Ollama's native chat API with a JSON schema as `format`."""

    api = "ollama"

    def __init__(self, endpoint: str, model: str, *, think: bool | None = None,
                 **kwargs: Any) -> None:
        super().__init__(endpoint, model, **kwargs)
        self.think = think

    def url(self) -> str:
        return f"{self.endpoint}/api/chat"

    def body(self, messages: list[dict[str, str]], schema: dict[str, Any]) -> dict[str, Any]:
        body: dict[str, Any] = {"model": self.model, "messages": messages, "stream": False,
                                "format": schema, "options": {"temperature": self.temperature}}
        if self.think is not None:
            body["think"] = self.think
        return body

    def content(self, envelope: Any) -> str:
        return envelope["message"]["content"]


class OpenAIChat(_HttpChat):
    """Any OpenAI-compatible chat-completions server."""

    api = "openai"

    def __init__(self, endpoint: str, model: str, *, response_format: str = "json_schema",
                 **kwargs: Any) -> None:
        super().__init__(endpoint, model, **kwargs)
        if response_format not in ("json_schema", "json_object", "none"):
            raise ValueError("response_format must be json_schema, json_object or none")
        self.response_format = response_format

    def url(self) -> str:
        base = self.endpoint
        return f"{base}/chat/completions" if base.endswith("/v1") else (
            f"{base}/v1/chat/completions")

    def body(self, messages: list[dict[str, str]], schema: dict[str, Any]) -> dict[str, Any]:
        body: dict[str, Any] = {"model": self.model, "messages": messages,
                                "temperature": self.temperature, "stream": False}
        if self.response_format == "json_schema":
            body["response_format"] = {"type": "json_schema", "json_schema": {
                "name": "answer", "schema": schema}}
        elif self.response_format == "json_object":
            body["response_format"] = {"type": "json_object"}
        return body

    def content(self, envelope: Any) -> str:
        return envelope["choices"][0]["message"]["content"]

    def degrade(self, response: httpx.Response) -> bool:
        """A server refusing `json_schema` is asked again with `json_object` (remembered)."""
        if self.response_format == "json_schema" and "response_format" in response.text:
            _log.warning("llm_json_schema_unsupported", backend=self.name,
                         reply=response.text[:200])
            self.response_format = "json_object"
            return True
        return False
