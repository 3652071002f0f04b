"""Success detectors: simulator predicates, and the VLM one against a local chat-completions server."""

import numpy as np
import pytest

from safemimic.exploration.success import PredicateSuccess, VLMSuccessDetector
from safemimic.video.vlm import VLMError
from tests.video.test_vlm import FakeVLM


def frame(_robot: object) -> np.ndarray:
    return np.zeros((8, 8, 3), dtype=np.uint8)


def test_predicate_success_and_unknown_goal() -> None:
    s = PredicateSuccess({"a": lambda: True})
    assert s.check("a", None)
    with pytest.raises(KeyError, match="no success predicate"):
        s.check("b", None)


def test_vlm_success_yes_no_and_malformed() -> None:
    answers = iter(['{"success": true}', '{"success": false}'])
    with FakeVLM(lambda body: (0.0, 200, next(answers))) as vlm:
        det = VLMSuccessDetector(frame, vlm.config())
        assert det.check("place(item, box)", None) is True
        assert det.check("place(item, box)", None) is False
        assert any(part.get("type") == "image_url" for part in vlm.requests[0]["messages"][-1]["content"])
    with FakeVLM(lambda body: (0.0, 200, "maybe?")) as vlm:
        det = VLMSuccessDetector(frame, vlm.config(max_retries=1))
        with pytest.raises(VLMError):
            det.check("open(drawer)", None)
