"""The all-MiniLM-L6-v2 text embedding loads offline (loaded once for this module)."""

import os

import numpy as np
import pytest

from safemimic.memory.model import MiniLMEncoder, TextEmbedder


@pytest.fixture(scope="module")
def embedder() -> TextEmbedder:
    os.environ["HF_HUB_OFFLINE"] = "1"
    return TextEmbedder(MiniLMEncoder("cpu"))


def test_minilm_embeds_offline_and_caches(embedder: TextEmbedder) -> None:
    texts = [
        "boxing: reach_for_and_grasp(package)",
        "shelving: reach_for_and_grasp(item)",
        "store: open(drawer)",
    ]
    e = embedder(texts)
    assert e.shape == (3, 384) and e.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(e, axis=1), 1.0, atol=1e-5)
    assert set(embedder.cache) == set(texts)
    np.testing.assert_array_equal(embedder(texts[:1])[0], e[0])  # from the cache
    assert e[0] @ e[1] > e[0] @ e[2]  # the two grasps are closer than a grasp and an opening
