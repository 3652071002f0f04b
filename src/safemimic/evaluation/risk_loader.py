"""Where the safety Q-functions come from: a checkpoint path, or the default one shipped with the package."""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

DEFAULT_CHECKPOINT = "sqf_default.pt"


def default_checkpoint_path() -> Path:
    """The shipped default checkpoint (see docs/safety.md for the command and seed that made it)."""
    return Path(str(resources.files("safemimic.safety").joinpath("checkpoints", DEFAULT_CHECKPOINT)))


CALIBRATIONS = ("raw", "prior", "capped")  # how the SQF's outputs are read (see load_risk)
CAPPED_ODDS = 5.0  # the odds ratio ``capped`` reads every mode at, at most (see safety/calibration.py)


def calibration_error(calibration: str, cap: float | None) -> str | None:
    """Why ``calibration`` and ``cap`` cannot be read (None: they can); ``load_risk`` raises it, the CLI
    checks it before any work."""
    from safemimic.safety.calibration import odds_cap_error  # noqa: PLC0415

    if calibration not in CALIBRATIONS:
        return f"calibration must be one of {', '.join(CALIBRATIONS)}, got {calibration!r}"
    if cap is None:
        return None
    if calibration != "capped":
        return (
            f"an odds cap (--sqf-odds-cap) is read only by calibration 'capped', not {calibration!r}: "
            "drop the cap or add --sqf-calibration capped"
        )
    return odds_cap_error(cap)


def load_risk(
    path: str | Path | None = None,
    threads: int = 2,
    calibration: str = "raw",
    cap: float | None = None,
) -> Any:
    """A ``SafetyEnsemble`` (``.risks(obs, actions) -> (m, K)``) from ``path`` or the default checkpoint.

    ``calibration``: ``raw`` (the class-weighted network's probabilities: conservative), ``prior``
    (the class weighting's prior shift undone) or ``capped`` (read as if each mode had been trained with
    its odds ratio capped at ``cap``, default ``CAPPED_ODDS``: the rare modes' extreme weights undone, the
    others raw); see ``safety/calibration.py``. ``cap`` is refused with the other two readings, which
    would ignore it.

    Raises ``CheckpointError`` (from ``safemimic.safety.checkpoint``) with what to do when missing/corrupt.
    """
    import torch  # noqa: PLC0415

    from safemimic.safety.checkpoint import CheckpointError, load_checkpoint  # noqa: PLC0415

    torch.set_num_threads(threads)
    p = Path(path) if path is not None else default_checkpoint_path()
    if not p.is_file():
        raise CheckpointError(
            f"no safety checkpoint at {p}: train one with `safemimic collect --out data.h5` then "
            "`safemimic train-sqf --data data.h5 --out sqf.pt`, and pass --ckpt sqf.pt"
        )
    bad = calibration_error(calibration, cap)
    if bad:
        raise ValueError(bad)
    ckpt = load_checkpoint(p)
    if calibration == "raw":
        return ckpt.ensemble
    from safemimic.safety.calibration import PriorCorrected  # noqa: PLC0415

    weights = ckpt.metadata.get("class_weights")
    if weights is None:
        raise CheckpointError(
            f"{p} stores no class weights: it cannot be recalibrated; use calibration='raw'"
        )
    odds_cap = 1.0 if calibration == "prior" else (CAPPED_ODDS if cap is None else cap)
    return PriorCorrected(ckpt.ensemble, weights, cap=odds_cap)
