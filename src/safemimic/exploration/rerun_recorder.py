"""A Rerun recording of an exploration run, for people to look at (``--rerun out.rrd``).

Logged per step (timeline ``step``): the point cloud in the robot base frame, the end-effector path,
the candidate actions as arrows from the end effector coloured by risk (green safe -> red unsafe,
filtered ones dimmed; as in the paper's Fig. 6), each executed action, backtracks and real failures.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from safemimic.world.observation import Observation


def risk_colour(q: float, filtered: bool) -> list[int]:
    q = float(np.clip(q, 0.0, 1.0))
    c = [int(255 * q), int(255 * (1 - q)), 40]
    return [v // 3 for v in c] if filtered else c


class RerunRecorder:
    def __init__(self, path: str | Path, application_id: str = "safemimic") -> None:
        import rerun as rr  # noqa: PLC0415 - heavy, optional

        self.rr = rr
        self.rec = rr.RecordingStream(application_id)
        self.rec.save(str(path))
        self.step = 0
        self.path: list[list[float]] = []

    def on_candidates(self, event: dict[str, Any], obs: Observation) -> None:
        rr, rec = self.rr, self.rec
        rec.set_time("step", sequence=self.step)
        pts = obs.points[: max(obs.points_valid, 1)]
        z = pts[:, 2]
        shade = ((z - z.min()) / max(float(np.ptp(z)), 1e-6) * 180 + 60).astype(np.uint8)
        rec.log("robot/cloud", rr.Points3D(pts, colors=np.stack([shade, shade, shade], 1), radii=0.004))
        ee = obs.ee_pose[:3]
        vecs, cols = [], []
        for c in event["candidates"]:
            a = np.asarray(c["action"])
            v = a[0:3] if np.any(a[0:3]) else np.r_[a[6:8], 0.0]
            vecs.append(v)
            cols.append(risk_colour(c["q_safe"], c["filtered"]))
        if vecs:
            rec.log(
                "robot/candidates",
                rr.Arrows3D(origins=np.repeat(ee[None], len(vecs), 0), vectors=np.asarray(vecs), colors=cols),
            )

    def on_event(self, event: dict[str, Any]) -> None:
        rr, rec = self.rr, self.rec
        self.step += 1
        rec.set_time("step", sequence=self.step)
        if event.get("ee") is not None:
            self.path.append(list(event["ee"]))
            if len(self.path) > 1:
                rec.log("robot/ee_path", rr.LineStrips3D([self.path], colors=[[80, 160, 255]]))
        text = (
            "BACKTRACK " if event.get("inverse") else ""
        ) + f"{event['kind']} {np.round(event['action'] or [], 3)}"
        if event.get("real_failures"):
            text += f"  REAL FAILURE: {event['real_failures']}"
            if event.get("ee") is not None:
                rec.log("robot/failures", rr.Points3D([event["ee"]], colors=[[255, 0, 0]], radii=0.02))
        rec.log("log", rr.TextLog(text))

    def close(self) -> None:
        self.rec.flush()
