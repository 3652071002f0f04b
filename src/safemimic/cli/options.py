"""Arguments several verbs share (one definition, so their names, choices and help stay the same)."""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path
from typing import Any, TypeVar

from safemimic.evaluation.risk_loader import CALIBRATIONS, CAPPED_ODDS

T = TypeVar("T")

# The method names ``evaluation.methods.METHODS`` registers, for help texts (importing it loads torch and
# the whole pipeline, ~2 s; a test keeps the two equal). The IL two need trained policies in ``runs/il``.
METHOD_NAMES = ("safemimic", "direct_no_sqf", "direct_sqf", "explore_no_sqf", "il_all_safe", "il_successful")


def add_safety_arguments(parser: argparse.ArgumentParser, calibration: str = "raw") -> None:
    """``--ckpt`` (the safety checkpoint) and ``--sqf-calibration`` (how its outputs are read)."""
    parser.add_argument(
        "--ckpt", type=Path, default=None, help="safety checkpoint (default: the shipped one)"
    )
    parser.add_argument(
        "--sqf-calibration",
        default=calibration,
        choices=list(CALIBRATIONS),
        help=f"raw: class-weighted probabilities (conservative); prior: class-weight prior shift undone; "
        f"capped: read as if each mode's class-weight odds ratio were capped at --sqf-odds-cap "
        f"(default here: {calibration})",
    )
    parser.add_argument(
        "--sqf-odds-cap",
        type=float,
        default=None,
        metavar="R",
        help=f"the odds ratio (>= 1) --sqf-calibration capped reads every mode at, at most "
        f"(default {CAPPED_ODDS:g}; refused with the other calibrations)",
    )


def dataclass_overrides(cls: type[T], text: str | None, flag: str) -> T:
    """``cls`` (a dataclass) with the fields of the JSON object ``text`` given to ``flag`` (JSON lists become
    tuples); ``cls()`` for no text.

    Raises:
        ValueError: not JSON, not an object, fields ``cls`` does not have (named, with the known ones), or
            a value of another kind than the field's default (a string for a number).
        TypeError: a field value ``cls`` refuses.
    """
    if not text:
        return cls()
    try:
        overrides = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{flag} is not valid JSON ({exc}); give an object, e.g. '{{\"name\": 1}}'") from exc
    if not isinstance(overrides, dict):
        raise ValueError(f"{flag} must be a JSON object of {cls.__name__} fields")
    known = {f.name: f.default for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    if set(overrides) - set(known):
        raise ValueError(
            f"{flag}: unknown fields {sorted(set(overrides) - set(known))}; known: {sorted(known)}"
        )
    for k, v in overrides.items():
        bad = _kind_error(known[k], v)
        if bad:
            raise ValueError(f"{flag}: {k} must be {bad}, got {v!r}")
    fields: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in overrides.items()}
    return cls(**fields)


def _kind_error(default: Any, value: Any) -> str | None:
    """What kind of JSON value a field with ``default`` takes, where ``value`` is not one (None: fine or
    not known). Checked here because the dataclasses compare numbers only later, mid-run."""
    if isinstance(default, bool):
        return None if isinstance(value, bool) else "true or false"
    if isinstance(default, int | float):
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        return None if ok else "a number"
    if isinstance(default, str):
        return None if isinstance(value, str) else "a string"
    if isinstance(default, tuple):
        return None if isinstance(value, list) else "a JSON list"
    return None


def seed_int(text: str) -> int:
    """``type=`` for ``--seed``: an integer >= 0 (NumPy's generators take no negative seeds)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"seeds are >= 0, got {value}")
    return value


def out_file_error(
    path: Path, flag: str = "--out", overwrite: bool = False, inputs: tuple[Path, ...] = ()
) -> str | None:
    """What is wrong with writing the file ``path`` (None: nothing; its folder is then created): a
    folder, one of the run's own ``inputs``, an existing file without ``overwrite``, or a folder that
    cannot be made."""
    if str(path) == "":
        return f"{flag} is empty; give a file name"
    if path.is_dir():
        return f"{flag} {path} is a folder; give a file name inside it"
    if path.exists() and any(path.resolve() == p.resolve() for p in inputs if p.exists()):
        return f"{flag} {path} is also an input of this command; writing it would destroy that input"
    if path.exists() and not overwrite:
        return f"{flag} {path} exists; choose another name, or pass --overwrite to replace it"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return f"cannot create the folder of {flag} {path}: {exc.strerror or exc}"
    return None


def out_dir_error(path: Path, flag: str = "--out") -> str | None:
    """What is wrong with writing into the folder ``path`` (None: nothing; it is then created)."""
    if path.exists() and not path.is_dir():
        return f"{flag} {path} is a file; give a folder (it is created if missing)"
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return f"cannot create {flag} {path}: {exc.strerror or exc}"
    return None
