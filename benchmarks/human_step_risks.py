"""What a safety checkpoint says about each step of the human's plan, replayed directly in a task.

The plan (parsed demonstration, closest grasp mode) is executed as Direct Execution without SQF does,
nothing skipped; before each arm or base step the checkpoint's per-mode risks of that step are printed
next to what the simulator's failure detectors then saw. A step the human made safely and the network
scores over epsilon is a false positive Algorithm 1 cannot get past (its sample 0 is the human's step).

    .venv/bin/python benchmarks/human_step_risks.py --task store_in_drawer --seed 100 [--segments 3]
        [--ckpt runs/sqf.pt] [--sqf-calibration capped] [--json]
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from safemimic.evaluation.binding import prepare_trial
from safemimic.evaluation.methods import DirectExecutor
from safemimic.evaluation.monitor import HumanMonitor
from safemimic.evaluation.risk_loader import CALIBRATIONS, CAPPED_ODDS, load_risk
from safemimic.safety.dataset import failure_mode_names


class _Scoring:
    """A risk model that records the checkpoint's risks and reports none (so nothing is skipped)."""

    def __init__(self, risk: Any) -> None:
        self.risk = risk
        self.last: np.ndarray | None = None

    def risks(self, obs: Any, actions: np.ndarray) -> np.ndarray:
        self.last = np.asarray(self.risk.risks(obs, actions), dtype=np.float64)
        return np.zeros_like(self.last)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", default="store_in_drawer")
    ap.add_argument("--seed", type=int, default=100)
    ap.add_argument("--segments", type=int, default=3, help="planned segments to replay (default 3)")
    ap.add_argument("--ckpt", default=None, help="safety checkpoint (default: the shipped one)")
    ap.add_argument("--sqf-calibration", default="raw", choices=list(CALIBRATIONS))
    ap.add_argument(
        "--sqf-odds-cap",
        type=float,
        default=None,
        help=f"with --sqf-calibration capped (default {CAPPED_ODDS:g})",
    )
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    from safemimic.safety.checkpoint import CheckpointError  # noqa: PLC0415

    try:
        scoring = _Scoring(load_risk(args.ckpt, calibration=args.sqf_calibration, cap=args.sqf_odds_cap))
        trial = prepare_trial(args.task, args.seed)
    except (CheckpointError, ValueError, KeyError) as exc:
        raise SystemExit(f"human_step_risks: {exc.args[0] if exc.args else exc}") from None
    monitor = HumanMonitor(trial.robot)
    rows: list[dict[str, Any]] = []

    def observe(ev: dict[str, Any]) -> None:
        monitor(ev)
        a = ev.get("action")
        if ev["kind"] == "action" and a and any(a[:9]) and scoring.last is not None:
            r = scoring.last[0]
            rows.append(
                {
                    "segment": ev["segment"],
                    "action": [round(x, 4) for x in a],
                    "risks": dict(zip(failure_mode_names(), r.round(3).tolist(), strict=True)),
                    "q_safe": round(float(r.max()), 3),
                    "real_failures": sorted((ev.get("real_failures") or {}).keys()),
                }
            )
        scoring.last = None

    dx = DirectExecutor(
        trial.robot,
        scoring,
        trial.success,
        None,
        seed=args.seed,
        observer=observe,
        monitor=monitor,
        use_sqf=True,
    )
    res = dx.run(trial.goals[: args.segments])
    if args.json:
        print(json.dumps({"steps": rows, "segments": [[o.name, o.success] for o in res.segments]}, indent=1))
        return
    which = "the shipped checkpoint" if args.ckpt is None else args.ckpt
    print(f"{args.task} seed {args.seed}, {which}, {args.sqf_calibration}")
    print("seg  q_safe  " + " ".join(f"{n[:6]:>6}" for n in failure_mode_names()) + "  real failures")
    for row in rows:
        vals = " ".join(f"{v:6.2f}" for v in row["risks"].values())
        print(f"{row['segment']:3d}  {row['q_safe']:6.2f}  {vals}  {', '.join(row['real_failures']) or '-'}")
    print("segments: " + ", ".join(f"{o.name} {'ok' if o.success else 'failed'}" for o in res.segments))


if __name__ == "__main__":
    main()
