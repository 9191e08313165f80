"""A scripted fake LLM server on loopback speaking Ollama's and the OpenAI chat APIs.

Shipped next to the real clients so tests (ours and the running system's) and the bench
need no model:

    async with FakeLlmServer(scripted([FakeReply(content='{"schemes": []}')])) as server:
        chat = OllamaChat(server.url, "fake")          # or OpenAIChat(server.url, "fake")

It serves POST /api/chat (Ollama envelope) and POST /v1/chat/completions (OpenAI
envelope) on 127.0.0.1 with an ephemeral port. A responder decides each reply: message
content, an HTTP status, a raw (malformed) body, or a delay longer than the client's
timeout. Every request is recorded in `server.requests`. `FakeLlmServer.in_thread()`
runs it on its own loop in a thread for synchronous callers (the CLI bench).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class FakeReply:
    """One scripted reply."""

    content: str | None = None  # message content, wrapped in the API's envelope
    status: int = 200
    body: str | None = None  # raw response body (overrides content and envelope)
    delay_s: float = 0.0  # wait before answering (longer than the timeout = a timeout)


@dataclass
class FakeRequest:
    """A request the fake server received."""

    path: str
    payload: Any

    @property
    def user_text(self) -> str:
        """Concatenated user messages (where the prompt lives)."""
        messages = self.payload.get("messages", []) if isinstance(self.payload, dict) else []
        return "\n".join(m.get("content", "") for m in messages if m.get("role") == "user")


Responder = Callable[[FakeRequest], FakeReply]


def scripted(replies: Sequence[FakeReply]) -> Responder:
    """A responder giving `replies` in order, then HTTP 500 'script exhausted'."""
    queue = list(replies)

    def respond(_: FakeRequest) -> FakeReply:
        return queue.pop(0) if queue else FakeReply(status=500, body="fake script exhausted")

    return respond


def by_stage(analysis: str, guide: str, sequencing: Sequence[FakeReply]) -> Responder:
    """Answers stages 1 and 2 with fixed text and stage 3 (and repairs) from a script."""
    script = scripted(sequencing)

    def respond(request: FakeRequest) -> FakeReply:
        required = _schema(request.payload).get("required", [])
        if required == ["related_knowledge_analysis"]:
            return FakeReply(content=json.dumps({"related_knowledge_analysis": analysis}))
        if required == ["schemes_draft"]:
            return FakeReply(content=json.dumps({"schemes_draft": guide}))
        return script(request)

    return respond


def _schema(payload: Any) -> dict[str, Any]:
    if not isinstance(payload, dict):
        return {}
    if isinstance(payload.get("format"), dict):
        return payload["format"]
    fmt = payload.get("response_format") or {}
    return (fmt.get("json_schema") or {}).get("schema") or {}


@dataclass
class FakeLlmServer:
    """Loopback HTTP server answering chat requests from a responder."""

    responder: Responder
    host: str = "127.0.0.1"
    requests: list[FakeRequest] = field(default_factory=list)
    port: int = 0

    @property
    def url(self) -> str:
        """Base URL (give it to OllamaChat or OpenAIChat as the endpoint)."""
        return f"http://{self.host}:{self.port}"

    async def start(self) -> None:
        self._server = await asyncio.start_server(self._handle, self.host, 0)
        self.port = self._server.sockets[0].getsockname()[1]

    async def stop(self) -> None:
        self._server.close()
        await self._server.wait_closed()

    async def __aenter__(self) -> FakeLlmServer:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.stop()

    @contextlib.contextmanager
    def in_thread(self) -> Iterator[FakeLlmServer]:
        """Run the server on its own event loop in a daemon thread while the block runs."""
        loop = asyncio.new_event_loop()
        ready = threading.Event()

        def serve() -> None:
            asyncio.set_event_loop(loop)
            loop.run_until_complete(self.start())
            ready.set()
            loop.run_forever()

        thread = threading.Thread(target=serve, name="fake-llm-server", daemon=True)
        thread.start()
        ready.wait(10)
        try:
            yield self
        finally:
            asyncio.run_coroutine_threadsafe(self.stop(), loop).result(10)
            loop.call_soon_threadsafe(loop.stop)
            thread.join(10)
            loop.close()

    async def _handle(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            request_line = (await reader.readline()).decode("latin-1").split()
            headers: dict[str, str] = {}
            while (line := await reader.readline()) not in (b"\r\n", b"\n", b""):
                name, _, value = line.decode("latin-1").partition(":")
                headers[name.strip().lower()] = value.strip()
            raw = await reader.readexactly(int(headers.get("content-length", "0")))
            method, path = [*request_line, "", ""][:2]
            status, body = await self._respond(method, path, raw)
            reason = {200: "OK", 404: "Not Found", 400: "Bad Request"}.get(status, "Error")
            writer.write(f"HTTP/1.1 {status} {reason}\r\nContent-Type: application/json\r\n"
                         f"Content-Length: {len(body)}\r\nConnection: close\r\n\r\n".encode()
                         + body)
            await writer.drain()
        except (ConnectionError, asyncio.IncompleteReadError):
            pass  # the client gave up (timeout test)
        finally:
            writer.close()
            with contextlib.suppress(ConnectionError):
                await writer.wait_closed()

    async def _respond(self, method: str, path: str, raw: bytes) -> tuple[int, bytes]:
        if method != "POST" or path not in ("/api/chat", "/v1/chat/completions"):
            return 404, b'{"error": "not found"}'
        try:
            payload = json.loads(raw or b"null")
        except json.JSONDecodeError:
            return 400, b'{"error": "request body is not JSON"}'
        request = FakeRequest(path, payload)
        self.requests.append(request)
        reply = self.responder(request)
        if reply.delay_s:
            await asyncio.sleep(reply.delay_s)
        if reply.body is not None:
            return reply.status, reply.body.encode()
        content = reply.content or ""
        if path == "/api/chat":
            envelope: dict[str, Any] = {"model": payload.get("model"), "done": True,
                                        "message": {"role": "assistant", "content": content}}
        else:
            envelope = {"object": "chat.completion", "model": payload.get("model"),
                        "choices": [{"index": 0, "finish_reason": "stop",
                                     "message": {"role": "assistant", "content": content}}]}
        return reply.status, json.dumps(envelope).encode()


def expert_responder(expert_schemes: Mapping[str, Sequence[Any]],
                     faults: Sequence[str] = (), fault_every: int = 0) -> Responder:
    """A stand-in "LLM" that answers stage 3 with the expert schemes of the prompt's task type.

    It reads `**Task type**: X` from the prompt and returns X's expert schemes in the
    Fig. S6 format. With `fault_every = n`, every n-th first answer is replaced by the next
    of `faults` (raw contents such as malformed JSON) so the repair loop is exercised.
    Stages 1 and 2 get short fixed texts. Used by `ltlswarm bench llm` without an endpoint.
    """
    state = {"first_answers": 0, "faults": 0}

    def respond(request: FakeRequest) -> FakeReply:
        required = _schema(request.payload).get("required", [])
        if required == ["related_knowledge_analysis"]:
            return FakeReply(content=json.dumps({"related_knowledge_analysis": "scripted"}))
        if required == ["schemes_draft"]:
            return FakeReply(content=json.dumps({"schemes_draft": "scripted"}))
        text = request.user_text
        repair = "previous answer was rejected" in text
        if not repair and fault_every and faults:
            state["first_answers"] += 1
            if state["first_answers"] % fault_every == 0:
                state["faults"] += 1
                return FakeReply(content=faults[(state["faults"] - 1) % len(faults)])
        marker = "**Task type**: "
        task_type = text.split(marker, 1)[1].split("\n", 1)[0].strip() if marker in text else ""
        schemes = [{"name": s.name, "steps": [
            {"id": f"step_{x.id}", "required_skill": x.skill, "resource": x.resource or "",
             "dependency": [f"step_{d}" for d in x.depends_on]} for x in s.steps]}
            for s in expert_schemes.get(task_type, ())]
        answer: dict[str, Any] = {"schemes": schemes}
        if "related_knowledge_analysis" in required:
            answer |= {"related_knowledge_analysis": "scripted", "schemes_draft": "scripted"}
        return FakeReply(content=json.dumps(answer))

    return respond
