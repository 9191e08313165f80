"""LLM backends: async HTTP clients (httpx) for Ollama and OpenAI-compatible servers.

The only part of planners/ allowed to import httpx and asyncio. `make_chat_model(settings)`
builds a backend from `LlmSettings` (config or LTLSWARM_LLM_* environment); the scripted
`fake_server.FakeLlmServer` speaks both APIs on loopback for tests and benches;
`make_generator()` builds a ready `SchemeGenerator` (domain, retriever, LLM from env).
"""

from ltlswarm.planners.subtasks.backends.factory import make_generator
from ltlswarm.planners.subtasks.backends.http_chat import OllamaChat, OpenAIChat
from ltlswarm.planners.subtasks.backends.settings import LlmSettings, make_chat_model

__all__ = ["LlmSettings", "OllamaChat", "OpenAIChat", "make_chat_model", "make_generator"]
