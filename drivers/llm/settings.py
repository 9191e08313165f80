"""LLM backend settings from config or environment, and the factory that builds a backend.

Environment (each overridable by config or command-line values):

    LTLSWARM_LLM_BACKEND   offline | ollama | openai   (default: offline without an endpoint;
                           with one, ollama unless the endpoint path ends in /v1)
    LTLSWARM_LLM_ENDPOINT  e.g. http://127.0.0.1:11434 (Ollama) or http://host:8000/v1
    LTLSWARM_LLM_MODEL     e.g. qwen3:8b
    LTLSWARM_LLM_API_KEY   bearer token for hosted OpenAI-compatible APIs
    LTLSWARM_LLM_TIMEOUT   seconds per request (default 60)
    LTLSWARM_LLM_RETRIES   extra attempts on timeouts, 429 and 5xx (default 2)
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

from ltlswarm.drivers.llm.http_chat import OllamaChat, OpenAIChat

BACKENDS = ("offline", "ollama", "openai")


@dataclass(frozen=True)
class LlmSettings:
    """Which LLM to use, where, and how patiently."""

    backend: str | None = None  # None: inferred (see module docstring)
    endpoint: str | None = None
    model: str | None = None
    api_key: str | None = None
    timeout_s: float = 60.0
    retries: int = 2
    temperature: float = 0.0
    response_format: str = "json_schema"  # OpenAI-compatible servers only

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None) -> LlmSettings:
        """Settings from LTLSWARM_LLM_* environment variables."""
        env = os.environ if env is None else env
        return cls.from_mapping({
            "backend": env.get("LTLSWARM_LLM_BACKEND"),
            "endpoint": env.get("LTLSWARM_LLM_ENDPOINT"),
            "model": env.get("LTLSWARM_LLM_MODEL"),
            "api_key": env.get("LTLSWARM_LLM_API_KEY"),
            "timeout_s": env.get("LTLSWARM_LLM_TIMEOUT"),
            "retries": env.get("LTLSWARM_LLM_RETRIES"),
        })

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> LlmSettings:
        """Settings from a config table (keys as the field names; None/absent = default)."""
        base = cls()
        values = {k: v for k, v in data.items() if v not in (None, "")}
        unknown = set(values) - set(base.__dataclass_fields__)
        if unknown:
            raise ValueError(f"unknown LLM settings {sorted(unknown)}")
        try:
            if "timeout_s" in values:
                values["timeout_s"] = float(values["timeout_s"])
            if "retries" in values:
                values["retries"] = int(values["retries"])
            if "temperature" in values:
                values["temperature"] = float(values["temperature"])
        except ValueError as exc:
            raise ValueError(f"bad LLM setting: {exc}") from exc
        return replace(base, **values)

    def merged(self, **overrides: Any) -> LlmSettings:
        """These settings with the non-empty `overrides` applied."""
        return replace(self, **{k: v for k, v in overrides.items() if v not in (None, "")})

    def resolved_backend(self) -> str:
        """The backend to use: the configured one, or inferred from the endpoint."""
        if self.backend:
            if self.backend not in BACKENDS:
                raise ValueError(f"unknown LLM backend {self.backend!r}; use one of {BACKENDS}")
            return self.backend
        if not self.endpoint:
            return "offline"
        return "openai" if self.endpoint.rstrip("/").endswith("/v1") else "ollama"


def make_chat_model(settings: LlmSettings) -> OllamaChat | OpenAIChat | None:
    """The HTTP backend the settings describe, or None for the offline reasoner."""
    backend = settings.resolved_backend()
    if backend == "offline":
        return None
    if not settings.endpoint or not settings.model:
        raise ValueError(f"the {backend} backend needs an endpoint and a model "
                         f"(LTLSWARM_LLM_ENDPOINT, LTLSWARM_LLM_MODEL)")
    common: dict[str, Any] = {"api_key": settings.api_key, "timeout_s": settings.timeout_s,
                              "retries": settings.retries, "temperature": settings.temperature}
    if backend == "ollama":
        return OllamaChat(settings.endpoint, settings.model, **common)
    return OpenAIChat(settings.endpoint, settings.model,
                      response_format=settings.response_format, **common)
