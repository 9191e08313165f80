"""HTTP backends against the scripted fake server: repair loop, fallback, retries, timeouts."""

from __future__ import annotations

import json

import pytest

from ltlswarm.drivers.llm import OllamaChat, OpenAIChat, scheme_generator
from ltlswarm.drivers.llm.fake_server import (
    FakeLlmServer,
    FakeReply,
    by_stage,
    scripted,
)
from ltlswarm.planners.subtasks.llm_protocol import LlmBackendError
from ltlswarm.planners.subtasks.models import PerceptionContext, ResourceSighting, TaskRequest
from ltlswarm.planners.subtasks.offline import OFFLINE_REASONER_NAME

TASK = TaskRequest("fire1", "alkane gas flame near a pipe", "alkane_gas_flame", (1.0, 2.0))
CONTEXT = PerceptionContext(resources=(ResourceSighting("water", (4.0, 4.0)),),
                            candidate_locations={"*": ((9.0, 9.0),)})
APIS = {"ollama": OllamaChat, "openai": OpenAIChat}


def _answer(*steps) -> str:
    return json.dumps({"schemes": [{"name": "s", "steps": list(steps)}]})


def _step(i, skill, resource="", deps=()):
    return {"id": f"step_{i}", "required_skill": skill, "resource": resource,
            "dependency": list(deps)}


VALID = _answer(_step(1, "inspection"), _step(2, "liquid_spray", "water", ["step_1"]),
                _step(3, "monitoring", "", ["step_2"]))
MALFORMED = '{"schemes": [{"steps": [ {"id": "step_1", "required_skill": '
UNKNOWN_SKILL = _answer(_step(1, "teleport"))
CYCLIC = _answer(_step(1, "inspection", "", ["step_2"]), _step(2, "monitoring", "", ["step_1"]))
UNKNOWN_RESOURCE = _answer(_step(1, "liquid_spray", "unicorn_tears"))
BAD = {"malformed": (MALFORMED, "not valid JSON"),
       "unknown_skill": (UNKNOWN_SKILL, "unknown skill 'teleport'"),
       "cyclic": (CYCLIC, "dependency cycle"),
       "unknown_resource": (UNKNOWN_RESOURCE, "unknown resource 'unicorn_tears'")}


def _generator(domain, chat, **kw):
    return scheme_generator(domain, reasoner=chat, **kw)


@pytest.mark.parametrize("api", sorted(APIS))
async def test_valid_answer_three_stages(api, domain, alpha, assert_sound):
    """A valid stage-3 answer comes out as an LLM scheme after three stage requests."""
    responder = by_stage("analysis text", "guide text", [FakeReply(content=VALID)])
    async with FakeLlmServer(responder) as server:
        chat = APIS[api](server.url, "fake-model", timeout_s=5)
        result = await _generator(domain, chat).generate_async(TASK, alpha, CONTEXT)
    assert result.used_llm and result.attempts == 1
    assert result.reasoner == f"{api}:fake-model"
    assert len(server.requests) == 3
    assert "analysis text" in server.requests[1].user_text
    assert "guide text" in server.requests[2].user_text
    assert "Related Knowledge" in server.requests[0].user_text
    assert {"analysis", "guide", "sequencing", "retrieval"} <= set(result.timings)
    assert result.stage_outputs["analysis"] == "analysis text"
    assert result.stage_outputs["guide"] == "guide text"
    assert result.stage_outputs["answer_1"] == VALID
    (scheme,) = result.schemes
    assert scheme.used_llm and [s.skill for s in scheme.steps] == [
        "inspection", "liquid_spray", "monitoring"]
    assert_sound(scheme, domain, alpha, CONTEXT)
    path = "/api/chat" if api == "ollama" else "/v1/chat/completions"
    assert all(r.path == path for r in server.requests)
    if api == "ollama":
        assert server.requests[2].payload["format"]["required"] == ["schemes"]
    else:
        schema = server.requests[2].payload["response_format"]["json_schema"]["schema"]
        assert schema["required"] == ["schemes"]


@pytest.mark.parametrize("api", sorted(APIS))
@pytest.mark.parametrize("kind", sorted(BAD))
async def test_bad_answer_repaired(api, kind, domain, alpha, assert_sound):
    """A bad answer goes back with its reason; the corrected answer is used."""
    bad, reason = BAD[kind]
    responder = by_stage("a", "g", [FakeReply(content=bad), FakeReply(content=VALID)])
    async with FakeLlmServer(responder) as server:
        chat = APIS[api](server.url, "m", timeout_s=5)
        result = await _generator(domain, chat).generate_async(TASK, alpha, CONTEXT)
    assert result.used_llm and result.attempts == 2
    kinds = [e.kind for e in result.events]
    assert "invalid_answer" in kinds and "repair_request" in kinds
    invalid = next(e for e in result.events if e.kind == "invalid_answer")
    assert reason in invalid.detail
    repair_prompt = server.requests[-1].user_text
    assert "previous answer was rejected" in repair_prompt and reason in repair_prompt
    assert bad[:40] in repair_prompt  # the rejected answer is shown back to the model
    for scheme in result.schemes:
        assert_sound(scheme, domain, alpha, CONTEXT)


@pytest.mark.parametrize("api", sorted(APIS))
@pytest.mark.parametrize("kind", sorted(BAD))
async def test_persistently_bad_answer_falls_back(api, kind, domain, alpha, assert_sound):
    """After N repairs the task falls back to the offline reasoner, recorded as an event."""
    bad, reason = BAD[kind]
    responder = by_stage("a", "g", [FakeReply(content=bad)] * 3)
    async with FakeLlmServer(responder) as server:
        chat = APIS[api](server.url, "m", timeout_s=5)
        result = await _generator(domain, chat, max_repairs=2).generate_async(
            TASK, alpha, CONTEXT)
    assert result.attempts == 3 and len(server.requests) == 5
    assert not result.used_llm and result.reasoner == OFFLINE_REASONER_NAME
    assert [e.kind for e in result.events].count("invalid_answer") == 3
    assert any(e.kind == "fallback" for e in result.events)
    assert result.schemes, "the offline reasoner handles an alkane flame"
    for scheme in result.schemes:
        assert not scheme.used_llm and "no LLM" in scheme.reasoner
        assert_sound(scheme, domain, alpha, CONTEXT)
        assert all(reason not in n for n in scheme.notes)


@pytest.mark.parametrize("api", sorted(APIS))
async def test_timeout_retried_then_fallback(api, domain, alpha):
    """A server slower than the timeout is retried a bounded number of times, then fallback."""
    responder = scripted([FakeReply(content=VALID, delay_s=1.0)] * 3)
    async with FakeLlmServer(responder) as server:
        chat = APIS[api](server.url, "m", timeout_s=0.2, retries=1, backoff_s=0.01)
        result = await _generator(domain, chat).generate_async(TASK, alpha, CONTEXT)
    assert chat.requests_sent == 2
    error = next(e for e in result.events if e.kind == "backend_error")
    assert "timed out after 0.2 s" in error.detail and "after 2 attempts" in error.detail
    assert not result.used_llm and result.schemes


@pytest.mark.parametrize("api", sorted(APIS))
async def test_http_500_retried_and_recovers(api, domain, alpha):
    """HTTP 500 is retried; the retry's answer is used."""
    replies = [FakeReply(status=500, body="boom"),
               FakeReply(content='{"related_knowledge_analysis": "x"}'),
               FakeReply(content='{"schemes_draft": "y"}'), FakeReply(content=VALID)]
    async with FakeLlmServer(scripted(replies)) as server:
        chat = APIS[api](server.url, "m", timeout_s=5, retries=2, backoff_s=0.01)
        result = await _generator(domain, chat).generate_async(TASK, alpha, CONTEXT)
    assert result.used_llm and chat.requests_sent == 4


async def test_http_500_exhausts_retries(domain, alpha):
    """Persistent HTTP 500s end in LlmBackendError naming the status."""
    async with FakeLlmServer(scripted([FakeReply(status=500, body="down")] * 5)) as server:
        chat = OllamaChat(server.url, "m", timeout_s=5, retries=2, backoff_s=0.01)
        with pytest.raises(LlmBackendError, match=r"HTTP 500.*after 3 attempts"):
            await chat.chat([{"role": "user", "content": "hi"}], {})
        result = await _generator(domain, chat).generate_async(TASK, alpha, CONTEXT)
    assert any(e.kind == "fallback" for e in result.events) and not result.used_llm


async def test_http_400_not_retried_and_bad_envelope(domain):
    """Client errors are not retried; an envelope of the wrong shape is an error."""
    async with FakeLlmServer(scripted([FakeReply(status=400, body="bad model"),
                                       FakeReply(body='{"unexpected": 1}')])) as server:
        chat = OpenAIChat(server.url, "m", timeout_s=5, retries=3, backoff_s=0.01)
        with pytest.raises(LlmBackendError, match="HTTP 400"):
            await chat.chat([], {})
        assert chat.requests_sent == 1
        with pytest.raises(LlmBackendError, match="envelope"):
            await chat.chat([], {})


async def test_connection_refused_is_backend_error():
    """Nothing listening: a connection error after bounded retries."""
    async with FakeLlmServer(scripted([])) as server:
        url = server.url
    chat = OllamaChat(url, "m", timeout_s=1, retries=1, backoff_s=0.01)
    with pytest.raises(LlmBackendError, match="connection failed"):
        await chat.chat([], {})


async def test_single_stage_and_no_rag(domain, alpha):
    """--single-stage sends one prompt per attempt; --no-rag leaves retrieval out."""
    async with FakeLlmServer(scripted([FakeReply(content=VALID)])) as server:
        chat = OllamaChat(server.url, "m", timeout_s=5)
        gen = _generator(domain, chat, single_stage=True, use_rag=False)
        result = await gen.generate_async(TASK, alpha, CONTEXT)
    assert result.used_llm and len(server.requests) == 1
    assert "Related Knowledge" not in server.requests[0].user_text
    assert "retrieval" not in result.timings
    assert server.requests[0].payload["format"]["required"] == [
        "related_knowledge_analysis", "schemes_draft", "schemes"]


async def test_fenced_and_thinking_answers_accepted(domain, alpha):
    """A <think> block or a code fence around the JSON is removed and noted."""
    content = "<think>hmm</think>\n```json\n" + VALID + "\n```"
    async with FakeLlmServer(by_stage("a", "g", [FakeReply(content=content)])) as server:
        chat = OllamaChat(server.url, "m", timeout_s=5)
        result = await _generator(domain, chat).generate_async(TASK, alpha, CONTEXT)
    assert result.used_llm
    assert any("code fence" in n for n in result.schemes[0].notes)


def test_sync_generate_refuses_io_reasoner(domain, alpha):
    """The synchronous entry point refuses a reasoner that needs the event loop."""
    chat = OllamaChat("http://127.0.0.1:9", "m", timeout_s=0.1, retries=0)
    with pytest.raises(RuntimeError, match="generate_async"):
        _generator(domain, chat).generate(TASK, alpha, CONTEXT)


def test_fake_server_in_thread(domain, alpha):
    """The fake server also runs in a thread for synchronous callers."""
    import asyncio

    with FakeLlmServer(by_stage("a", "g", [FakeReply(content=VALID)])).in_thread() as server:
        chat = OpenAIChat(server.url + "/v1", "m", timeout_s=5)
        result = asyncio.run(_generator(domain, chat).generate_async(TASK, alpha, CONTEXT))
    assert result.used_llm and server.requests[0].path == "/v1/chat/completions"


async def test_llm_budget_bounds_the_whole_path(domain, alpha):
    """A slow model over the generator's LLM budget falls back in bounded time."""
    async with FakeLlmServer(scripted([FakeReply(content=VALID, delay_s=2.0)] * 3)) as server:
        chat = OllamaChat(server.url, "m", timeout_s=10, retries=0)
        generator = _generator(domain, chat, llm_budget_s=0.3)
        result = await generator.generate_async(TASK, alpha, CONTEXT)
    error = next(e for e in result.events if e.kind == "backend_error")
    assert "budget of 0.3 s" in error.detail
    assert not result.used_llm and result.schemes


async def test_plain_generator_needs_injected_helpers_for_a_budget(domain, alpha):
    """planners' SchemeGenerator imports no event loop: a budget needs an injected `within`,
    and without helpers generate_async still works (retrieval inline)."""
    from ltlswarm.planners.subtasks.generator import SchemeGenerator

    with pytest.raises(ValueError, match="needs a `within` helper"):
        SchemeGenerator(domain, llm_budget_s=1.0)
    result = await SchemeGenerator(domain).generate_async(TASK, alpha, CONTEXT)
    assert result.schemes and not result.used_llm


def test_settings_from_env_and_factory():
    """LTLSWARM_LLM_* select the backend; the API is inferred from the endpoint."""
    from ltlswarm.drivers.llm import LlmSettings, make_chat_model

    assert make_chat_model(LlmSettings.from_env({})) is None
    ollama = make_chat_model(LlmSettings.from_env({
        "LTLSWARM_LLM_ENDPOINT": "http://127.0.0.1:11434", "LTLSWARM_LLM_MODEL": "qwen3:8b",
        "LTLSWARM_LLM_TIMEOUT": "12.5", "LTLSWARM_LLM_RETRIES": "1"}))
    assert isinstance(ollama, OllamaChat) and ollama.timeout_s == 12.5 and ollama.retries == 1
    assert ollama.url() == "http://127.0.0.1:11434/api/chat"
    openai = make_chat_model(LlmSettings.from_env({
        "LTLSWARM_LLM_ENDPOINT": "http://h:8000/v1", "LTLSWARM_LLM_MODEL": "m",
        "LTLSWARM_LLM_API_KEY": "k"}))
    assert isinstance(openai, OpenAIChat) and openai.url() == "http://h:8000/v1/chat/completions"
    assert openai.headers() == {"Authorization": "Bearer k"}
    forced = LlmSettings.from_mapping({"backend": "openai", "endpoint": "http://h:1",
                                       "model": "m"})
    assert make_chat_model(forced).url() == "http://h:1/v1/chat/completions"
    with pytest.raises(ValueError, match="needs an endpoint and a model"):
        make_chat_model(LlmSettings(backend="ollama"))
    with pytest.raises(ValueError, match="unknown LLM backend"):
        make_chat_model(LlmSettings(backend="gpt", endpoint="x", model="m"))
    with pytest.raises(ValueError, match="unknown LLM settings"):
        LlmSettings.from_mapping({"temprature": 1})
    with pytest.raises(ValueError, match="bad LLM setting"):
        LlmSettings.from_env({"LTLSWARM_LLM_TIMEOUT": "soon"})


def test_bench_llm_against_an_endpoint(tmp_path, domain, monkeypatch):
    """With --endpoint the bench measures that server (here the expert-answering fake)."""
    from ltlswarm.drivers.llm.fake_server import expert_responder
    from ltlswarm.tools.cli import main

    monkeypatch.delenv("LTLSWARM_LLM_ENDPOINT", raising=False)
    out = tmp_path / "bench.json"
    with FakeLlmServer(expert_responder(domain.expert_schemes)).in_thread() as server:
        rc = main(["bench", "llm", "--endpoint", server.url, "--model", "expert",
                   "--retriever", "keyword", "--tasks", "alkane_gas_flame,damaged_tank",
                   "--repeats", "2", "--json", str(out)])
    assert rc == 0
    row = json.loads(out.read_text())["rows"][1]
    assert row["config"] == "ollama:expert" and row["runs"] == 4
    assert row["first_answer_valid"] == 1.0 and row["quality_0_10"] == 10.0
    assert len(server.requests) == 4 * 3


async def test_openai_server_without_json_schema_is_asked_with_json_object():
    """HTTP 400 about response_format downgrades json_schema to json_object once."""
    replies = [FakeReply(status=400, body='{"error": "response_format json_schema unsupported"}'),
               FakeReply(content='{"ok": true}'), FakeReply(content='{"ok": 2}')]
    async with FakeLlmServer(scripted(replies)) as server:
        chat = OpenAIChat(server.url, "m", timeout_s=5, retries=0)
        assert await chat.chat([], {"type": "object"}) == '{"ok": true}'
        assert await chat.chat([], {"type": "object"}) == '{"ok": 2}'
    formats = [r.payload["response_format"]["type"] for r in server.requests]
    assert formats == ["json_schema", "json_object", "json_object"]


async def test_make_generator_from_settings(domain, alpha):
    """make_generator wires domain, retriever and the configured backend."""
    from ltlswarm.drivers.llm import LlmSettings, make_generator

    offline = make_generator(domain, LlmSettings(), retriever="keyword")
    assert offline.generate(TASK, alpha, CONTEXT).schemes
    async with FakeLlmServer(by_stage("a", "g", [FakeReply(content=VALID)])) as server:
        online = make_generator(domain, LlmSettings(endpoint=server.url, model="m"),
                                retriever="keyword", max_repairs=0)
        result = await online.generate_async(TASK, alpha, CONTEXT)
    assert result.used_llm and online.max_repairs == 0
    with pytest.raises(ValueError, match="retriever must be"):
        make_generator(domain, LlmSettings(), retriever="magic")
