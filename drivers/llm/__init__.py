"""LLM and embedding I/O for subtask generation: the parts of it that talk to the world.

`planners/subtasks/` is the pure pipeline (prompts, validation, the offline reasoner,
`SchemeGenerator` behind the `ChatModel` and `Retriever` protocols); this package holds
what it must not: async HTTP clients (httpx) for Ollama and OpenAI-compatible servers
(`http_chat`), their settings from config or LTLSWARM_LLM_* environment (`settings`), the
sentence-transformers retriever with its on-disk cache (`embedding`), the asyncio helpers
a generator is given to run retrieval in a thread and bound the LLM path (`aio`), the
scripted `fake_server.FakeLlmServer` for tests and benches, and `make_generator()`, a
ready generator (domain, retriever, LLM from env) for an edge actor (`factory`).
"""

from ltlswarm.drivers.llm.aio import scheme_generator
from ltlswarm.drivers.llm.embedding import DEFAULT_MODEL, EmbeddingRetriever, load_model
from ltlswarm.drivers.llm.factory import make_generator
from ltlswarm.drivers.llm.http_chat import OllamaChat, OpenAIChat
from ltlswarm.drivers.llm.settings import LlmSettings, make_chat_model

__all__ = ["DEFAULT_MODEL", "EmbeddingRetriever", "LlmSettings", "OllamaChat", "OpenAIChat",
           "load_model", "make_chat_model", "make_generator", "scheme_generator"]
