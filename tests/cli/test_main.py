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
