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


def test_collect_refuses_a_file_it_cannot_append_to_and_says_what_to_do(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    notes = tmp_path / "notes.txt"
    notes.write_text("mine")
    argv = ["collect", "--out", str(notes), "--pairs", "1", "--workers", "1", "--families", "articulated"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "not a readable HDF5 file" in err and "give another --out path" in err and "--data" not in err
    assert notes.read_text() == "mine"


def test_warnings_print_as_one_line(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    import warnings

    from safemimic.cli.main import _plain_warnings

    before = warnings.showwarning
    with _plain_warnings("collect"):
        warnings.warn("an interrupted write was dropped", stacklevel=1)
    assert warnings.showwarning is before
    assert capsys.readouterr().err == "safemimic collect: warning: an interrupted write was dropped\n"


def test_a_closed_pipe_ends_quietly() -> None:
    """``safemimic info --json | head -c 10``: the reader gone before the output is written gives no
    traceback, and the exit status a shell tool killed by the broken pipe gives."""
    import subprocess
    import sys

    p = subprocess.Popen(
        [sys.executable, "-m", "safemimic.cli.main", "info", "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert p.stdout is not None and p.stderr is not None
    p.stdout.close()  # before the child has imported anything, so its first write meets a closed pipe
    err = p.stderr.read().decode()
    assert p.wait(timeout=120) == 141
    assert "Traceback" not in err and "BrokenPipeError" not in err


def test_help_lists_every_registered_method() -> None:
    from safemimic.cli.options import METHOD_NAMES
    from safemimic.evaluation.methods import METHODS

    assert tuple(METHODS) == METHOD_NAMES


def test_record_demo_keeps_an_existing_file_and_refuses_bad_numbers(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    import pytest

    mine = tmp_path / "existing.h5"
    mine.write_text("precious")
    assert main(["record-demo", "--task", "boxing", "--out", str(mine)]) == 2
    assert "--overwrite" in capsys.readouterr().err and mine.read_text() == "precious"
    assert main(["record-demo", "--task", "boxing", "--out", str(tmp_path)]) == 2
    assert "is a folder" in capsys.readouterr().err
    assert (
        main(["record-demo", "--task", "boxing", "--out", str(tmp_path / "k.h5"), "--keyframes", "-1"]) == 2
    )
    with pytest.raises(SystemExit) as exc:  # argparse: the usage and the reason, exit 2
        main(["record-demo", "--task", "boxing", "--out", str(tmp_path / "x.h5"), "--seed", "-1"])
    assert exc.value.code == 2 and "seeds are >= 0" in capsys.readouterr().err


def test_output_paths_are_checked_before_the_work(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    afile = tmp_path / "afile"
    afile.write_text("x")
    bench = ["benchmark", "--tasks", "boxing", "--methods", "direct_no_sqf", "--trials", "1"]
    assert main([*bench, "--out", str(afile)]) == 2
    assert "is a file" in capsys.readouterr().err and afile.read_text() == "x"
    assert (
        main(["benchmark", "--tasks", ",", "--methods", "direct_no_sqf", "--out", str(tmp_path / "b")]) == 2
    )
    assert "at least one name" in capsys.readouterr().err
    run = ["run", "--task", "boxing", "--method", "direct_no_sqf"]
    assert main([*run, "--trace", str(tmp_path)]) == 2
    assert "--trace" in capsys.readouterr().err
    assert main([*run, "--rerun", str(afile / "x.rrd")]) == 2
    assert "--rerun" in capsys.readouterr().err
    assert main(["demo", "--out", str(afile)]) == 2
    assert "is a file" in capsys.readouterr().err


def test_an_unforeseen_os_error_is_one_line_not_a_traceback(monkeypatch, capsys) -> None:  # type: ignore[no-untyped-def]
    from safemimic.cli import info

    def boom(args):  # type: ignore[no-untyped-def]
        raise PermissionError(13, "Permission denied", "/root/x")

    monkeypatch.setattr(info, "run", boom)
    monkeypatch.delenv("SAFEMIMIC_TRACEBACK", raising=False)
    assert main(["info"]) == 1
    assert capsys.readouterr().err.strip() == "safemimic info: error: /root/x: Permission denied"

    def nameless(args):  # type: ignore[no-untyped-def]
        raise FileNotFoundError("missing IL checkpoint(s) in runs/il: train them first")

    monkeypatch.setattr(info, "run", nameless)
    assert main(["info"]) == 1
    assert capsys.readouterr().err.strip() == (
        "safemimic info: error: missing IL checkpoint(s) in runs/il: train them first"
    )


def test_json_overrides_of_the_wrong_kind_are_refused_up_front() -> None:
    import pytest

    from safemimic.cli.options import dataclass_overrides
    from safemimic.safety.model import SafetyModelConfig
    from safemimic.safety.planner import PlannerConfig

    with pytest.raises(ValueError, match="pull_off_axis must be a number"):
        dataclass_overrides(PlannerConfig, '{"pull_off_axis": "abc"}', "--planner")
    with pytest.raises(ValueError, match="sa1_centroids must be a number"):
        dataclass_overrides(SafetyModelConfig, '{"sa1_centroids": "abc"}', "--model-config")
    assert (
        dataclass_overrides(SafetyModelConfig, '{"sa1_centroids": 64}', "--model-config").sa1_centroids == 64
    )


def test_a_folder_where_a_file_is_read_is_called_a_folder(tmp_path) -> None:  # type: ignore[no-untyped-def]
    import pytest

    from safemimic.safety.checkpoint import CheckpointError, load_checkpoint
    from safemimic.video.track import HumanTrack, TrackFormatError

    with pytest.raises(CheckpointError, match="is a folder"):
        load_checkpoint(tmp_path)
    with pytest.raises(TrackFormatError, match="is a folder"):
        HumanTrack.load(tmp_path)
