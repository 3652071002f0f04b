from __future__ import annotations

import json
from pathlib import Path

import pytest

from safemimic.cli.main import main
from safemimic.video.synthetic import generate_demo


def test_parse_json_on_a_synthetic_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = generate_demo("shelving", "steady", seed=1).save(tmp_path / "demo.h5")
    assert main(["parse", str(path), "--json", "--score"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [s["verb"] for s in out["segments"]] == [
        "navigate_to",
        "reach_for_and_grasp",
        "pick",
        "navigate_with",
        "place",
    ]
    first = out["segments"][0]
    assert {"type", "verb", "objects", "start_frame", "end_frame", "num_actions"} <= set(first)
    assert all(s["num_actions"] > 0 for s in out["segments"])
    assert out["score"]["correct"] == out["score"]["segments"] == 5
    assert main(["parse", str(path)]) == 0
    assert "navigate_with [cup] to [shelf]" in capsys.readouterr().out


def test_parse_corrupt_file_fails_with_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"\x00garbage")
    assert main(["parse", str(bad), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    err = captured.err.strip()
    assert err.count("\n") == 0 and err.startswith("safemimic parse: error:") and "HDF5" in err
    assert main(["parse", str(tmp_path / "missing.h5")]) == 2
    assert "no such file" in capsys.readouterr().err
