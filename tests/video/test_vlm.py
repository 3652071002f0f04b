"""The VLM client, labeller and consistency pass against a local chat-completions server."""

from __future__ import annotations

import json
import threading
import zlib
from collections.abc import Callable, Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

import numpy as np
import pytest

from safemimic.video.parser import HumanVideoParser
from safemimic.video.segment import Label, SegmentType, Verb
from safemimic.video.synthetic import generate_demo
from safemimic.video.vlm import (
    VLMClient,
    VLMConfig,
    VLMConsistency,
    VLMError,
    VLMLabeler,
    encode_png,
    parse_json_answer,
    validate_label,
)

# A responder gets the request JSON and returns (delay in s, HTTP status, message content).
Responder = Callable[[dict[str, Any]], tuple[float, int, str]]


class FakeVLM:
    """A chat-completions endpoint on 127.0.0.1 (port 0) that answers with a responder function."""

    def __init__(self, responder: Responder) -> None:
        self.responder = responder
        self.requests: list[dict[str, Any]] = []
        self.stopping = threading.Event()
        fake = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self) -> None:  # noqa: N802 - http.server's name
                body = json.loads(self.rfile.read(int(self.headers.get("Content-Length", "0"))))
                fake.requests.append({"path": self.path, **body})
                delay, status, content = fake.responder(body)
                if delay and fake.stopping.wait(delay):
                    return
                payload = {
                    "id": "chatcmpl-test",
                    "object": "chat.completion",
                    "created": 0,
                    "model": body.get("model", "m"),
                    "choices": [
                        {
                            "index": 0,
                            "message": {"role": "assistant", "content": content},
                            "finish_reason": "stop",
                        }
                    ],
                    "usage": {"prompt_tokens": 1, "completion_tokens": 1, "total_tokens": 2},
                }
                data = json.dumps(payload if status == 200 else {"error": {"message": content}}).encode()
                try:
                    self.send_response(status)
                    self.send_header("Content-Type", "application/json")
                    self.send_header("Content-Length", str(len(data)))
                    self.end_headers()
                    self.wfile.write(data)
                except OSError:  # the client gave up (timeout test)
                    pass

            def log_message(self, format: str, *args: Any) -> None:  # noqa: A002
                pass

        class Server(ThreadingHTTPServer):
            daemon_threads = True

            def handle_error(self, request: Any, client_address: Any) -> None:
                pass

        self.server = Server(("127.0.0.1", 0), Handler)
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self.server.server_address[1]}/v1"

    def config(self, **kw: Any) -> VLMConfig:
        base: dict[str, Any] = dict(
            base_url=self.base_url, model="test-vlm", api_key="k", retry_backoff_s=0.0
        )
        base.update(kw)
        return VLMConfig(**base)

    def __enter__(self) -> FakeVLM:
        self.thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stopping.set()
        self.server.shutdown()
        self.server.server_close()
        self.thread.join(timeout=5)


@pytest.fixture(autouse=True)
def _no_proxy(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    for k in ("HTTP_PROXY", "HTTPS_PROXY", "ALL_PROXY", "http_proxy", "https_proxy", "all_proxy"):
        monkeypatch.delenv(k, raising=False)
    monkeypatch.setenv("NO_PROXY", "127.0.0.1,localhost")
    yield


def _text(body: dict[str, Any]) -> str:
    user = next(m for m in body["messages"] if m["role"] == "user")
    content = user["content"]
    return content if isinstance(content, str) else " ".join(c.get("text", "") for c in content)


def test_valid_answer_with_images() -> None:
    answer = json.dumps({"verb": "pick", "objects": ["cup"]})
    with FakeVLM(lambda b: (0.0, 200, answer)) as fake:
        client = VLMClient(fake.config())
        img = np.zeros((4, 5, 3), dtype=np.uint8)
        got = client.ask_json(
            "sys", "hello", [img], validate=lambda a: validate_label(a, SegmentType.MANIPULATION, ["cup"])
        )
        assert got == Label(Verb.PICK, ("cup",))
        req = fake.requests[0]
        assert req["path"] == "/v1/chat/completions" and req["model"] == "test-vlm"
        assert req["response_format"] == {"type": "json_object"}
        parts = next(m for m in req["messages"] if m["role"] == "user")["content"]
        assert parts[1]["image_url"]["url"].startswith("data:image/png;base64,")


def test_malformed_answer_is_retried_then_fails() -> None:
    answers = iter(["sure! the verb is pick", json.dumps({"verb": "pick", "objects": ["cup"]})])
    with FakeVLM(lambda b: (0.0, 200, next(answers))) as fake:
        client = VLMClient(fake.config(max_retries=1))
        got = client.ask_json(
            "s", "t", validate=lambda a: validate_label(a, SegmentType.MANIPULATION, ["cup"])
        )
        assert got == Label(Verb.PICK, ("cup",))
        # the retry shows the model its invalid answer
        assert "invalid" in json.dumps(fake.requests[1]["messages"][-1])
    bad = json.dumps({"verb": "grab", "objects": ["cup"]})
    with FakeVLM(lambda b: (0.0, 200, bad)) as fake:
        client = VLMClient(fake.config(max_retries=2))
        with pytest.raises(VLMError, match="after 3 attempt") as err:
            client.ask_json("s", "t", validate=lambda a: validate_label(a, SegmentType.MANIPULATION, ["cup"]))
        assert "verb 'grab' is not allowed" in str(err.value)
        assert len(fake.requests) == 3


def test_timeout_raises_after_bounded_retries() -> None:
    with FakeVLM(lambda b: (3.0, 200, "{}")) as fake:
        client = VLMClient(fake.config(timeout_s=0.3, max_retries=1))
        with pytest.raises(VLMError, match="timed out"):
            client.ask_json("s", "t")
        assert len(fake.requests) == 2


def test_http_client_error_is_not_retried() -> None:
    with FakeVLM(lambda b: (0.0, 401, "bad key")) as fake:
        with pytest.raises(VLMError, match="HTTP 401"):
            VLMClient(fake.config(max_retries=3)).ask_json("s", "t")
        assert len(fake.requests) == 1


def test_config_from_env_and_checks(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SAFEMIMIC_VLM_BASE_URL", "http://127.0.0.1:9/v1")
    monkeypatch.setenv("SAFEMIMIC_VLM_MODEL", "gpt-4o")
    monkeypatch.delenv("SAFEMIMIC_VLM_API_KEY", raising=False)
    cfg = VLMConfig.from_env(timeout_s=5.0)
    assert cfg.base_url == "http://127.0.0.1:9/v1" and cfg.model == "gpt-4o" and cfg.timeout_s == 5.0
    monkeypatch.delenv("SAFEMIMIC_VLM_MODEL")
    with pytest.raises(VLMError, match="SAFEMIMIC_VLM_MODEL"):
        VLMClient(VLMConfig.from_env())


def test_answer_parsing_and_validation() -> None:
    assert parse_json_answer('```json\n{"verb": "pick"}\n```') == {"verb": "pick"}
    assert parse_json_answer('Here: {"a": 1} done') == {"a": 1}
    for bad in ("", "[1, 2]", "no json"):
        with pytest.raises(ValueError):
            parse_json_answer(bad)
    with pytest.raises(ValueError, match="unknown object"):
        validate_label({"verb": "pick", "objects": ["mug"]}, SegmentType.MANIPULATION, ["cup"])
    with pytest.raises(ValueError, match="not allowed for a navigation"):
        validate_label({"verb": "pick", "objects": ["cup"]}, SegmentType.NAVIGATION, ["cup"])


def test_png_is_decodable() -> None:
    img = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    png = encode_png(img)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    idat = png.index(b"IDAT")
    length = int.from_bytes(png[idat - 4 : idat], "big")
    raw = zlib.decompress(png[idat + 4 : idat + 4 + length])
    rows = np.frombuffer(raw, dtype=np.uint8).reshape(2, 1 + 9)
    np.testing.assert_array_equal(rows[:, 1:].reshape(2, 3, 3), img)


def _segment_answers(body: dict[str, Any]) -> tuple[float, int, str]:
    """Answers by segment type; navigation deliberately names the sink next to the shelf."""
    text = _text(body)
    if text.startswith("These labels"):
        return (
            0.0,
            200,
            json.dumps(
                {
                    "labels": [
                        {"verb": "navigate_to", "objects": ["cup"]},
                        {"verb": "reach_for_and_grasp", "objects": ["cup"]},
                        {"verb": "pick", "objects": ["cup"]},
                        {"verb": "navigate_with", "objects": ["cup", "shelf"]},
                        {"verb": "place", "objects": ["cup", "shelf"]},
                    ]
                }
            ),
        )
    if "segment type: navigation" in text:
        held = "holds or touches: cup" in text
        ans = (
            {"verb": "navigate_with", "objects": ["cup", "sink"]}
            if held
            else {"verb": "navigate_to", "objects": ["sink"]}
        )
    elif "segment type: grasping" in text:
        ans = {"verb": "reach_for_and_grasp", "objects": ["cup"]}
    elif "release at end: True" in text:
        ans = {"verb": "place", "objects": ["cup", "shelf"]}
    else:
        ans = {"verb": "pick", "objects": ["cup"]}
    return 0.0, 200, json.dumps(ans)


def test_vlm_labeller_then_rule_consistency_fixes_the_navigation_targets() -> None:
    track = generate_demo("shelving", "steady", seed=2, keyframe_every_s=1.0)
    assert track.ground_truth is not None
    with FakeVLM(_segment_answers) as fake:
        labeler = VLMLabeler(VLMClient(fake.config()), keyframes_per_segment=2)
        segs = HumanVideoParser(labeler=labeler).parse(track)
        assert [s.label for s in segs] == [g.label for g in track.ground_truth]
        assert segs[0].source == "vlm+consistency"
        assert all("image_url" in json.dumps(r["messages"]) for r in fake.requests)
        raw = HumanVideoParser(labeler=labeler, backward_consistency=False).parse(track)
        assert raw[0].label == Label(Verb.NAVIGATE_TO, ("sink",))


def test_vlm_consistency_pass() -> None:
    track = generate_demo("shelving", "steady", seed=2, keyframe_every_s=1.0)
    assert track.ground_truth is not None
    with FakeVLM(_segment_answers) as fake:
        client = VLMClient(fake.config())
        parser = HumanVideoParser(
            labeler=VLMLabeler(client), consistency=VLMConsistency(client, then_rules=False)
        )
        segs = parser.parse(track)
        assert [s.label for s in segs] == [g.label for g in track.ground_truth]
        assert _text(fake.requests[-1]).startswith("These labels")
