"""The thin CLI: help lists the verbs, info prints the robot."""

import json

from safemimic.cli.main import VERBS, main


def test_help_lists_verbs(capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for verb in VERBS:
        assert verb in out


def test_unknown_verb(capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["frobnicate"]) == 2
    assert "unknown verb" in capsys.readouterr().err


def test_info_json(capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["info", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    names = {j["name"]: j for j in info["joints"]}
    assert names["arm_right_4_joint"]["range"] == [-0.392699, 2.35619]
    assert len(info["failure_modes"]) == 6
    assert info["sensors"]["head_camera"]["fov_deg"] == [60.0, 49.5]
