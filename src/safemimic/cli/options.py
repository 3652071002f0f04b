"""Arguments several verbs share (one definition, so their names, choices and help stay the same)."""

from __future__ import annotations

import argparse
from pathlib import Path

from safemimic.evaluation.risk_loader import CALIBRATIONS


def add_safety_arguments(parser: argparse.ArgumentParser, calibration: str = "raw") -> None:
    """``--ckpt`` (the safety checkpoint) and ``--sqf-calibration`` (how its outputs are read)."""
    parser.add_argument(
        "--ckpt", type=Path, default=None, help="safety checkpoint (default: the shipped one)"
    )
    parser.add_argument(
        "--sqf-calibration",
        default=calibration,
        choices=list(CALIBRATIONS),
        help=f"raw: class-weighted probabilities (conservative); prior: class-weight prior shift undone "
        f"(default here: {calibration})",
    )
