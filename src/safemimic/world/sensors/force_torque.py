"""Wrist force-torque sensor (ATI Mini45) from MuJoCo force/torque sensors at ``wrist_{arm}_ft_site``.

The reading is tool-compensated like a real F/T sensor's: the static weight of the gripper (the subtree
below the sensor) is subtracted, so a free gripper reads ~0. It is also reported as one of 6 bins of
``max(|F| / force_limit, |T| / torque_limit)`` (the paper bins F/T into 6 for sim-to-real).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

NUM_BINS = 6


@dataclass(frozen=True)
class ForceTorqueConfig:
    force_limit: float = 50.0  # N; well inside the Mini45's 580 N (Fx, Fy) range
    torque_limit: float = 8.0  # N m; Mini45 range is 20 N m
    bin_edges: tuple[float, float, float, float, float] = (0.1, 0.25, 0.5, 0.75, 1.0)  # of the limits
    filter_steps: int = 10  # moving average over substeps (20 ms at 2 ms): the sensor's bandwidth


class WristForceTorque:
    def __init__(self, model: mujoco.MjModel, arm: str, config: ForceTorqueConfig | None = None) -> None:
        self.config = config or ForceTorqueConfig()
        self.site = model.site(f"wrist_{arm}_ft_site").id
        self.body = model.body(f"wrist_{arm}_ft_link").id
        f, t = model.sensor(f"wrist_{arm}_ft_force"), model.sensor(f"wrist_{arm}_ft_torque")
        self._f = slice(f.adr[0], f.adr[0] + 3)
        self._t = slice(t.adr[0], t.adr[0] + 3)
        self._mass = float(model.body_subtreemass[self.body])
        self._g = -np.asarray(model.opt.gravity)  # (3,) "up" acceleration
        self._buf = np.zeros((self.config.filter_steps, 6))
        self._sum = np.zeros(6)
        self._n = 0

    def raw(self, data: mujoco.MjData) -> np.ndarray:
        """(6,) compensated force (N) and torque (N m) in the sensor frame at this instant."""
        rot_t = data.site_xmat[self.site].reshape(3, 3).T
        wu = self._mass * self._g  # (3,) weight of the gripper as an upward force
        a = data.subtree_com[self.body] - data.site_xpos[self.site]
        arm_x_w = np.array(
            [a[1] * wu[2] - a[2] * wu[1], a[2] * wu[0] - a[0] * wu[2], a[0] * wu[1] - a[1] * wu[0]]
        )
        out = np.empty(6)
        out[:3] = data.sensordata[self._f] - rot_t @ wu
        out[3:] = data.sensordata[self._t] - rot_t @ arm_x_w
        return out

    def reset(self) -> None:
        self._buf[:] = 0.0
        self._sum = np.zeros(6)
        self._n = 0

    def filter_state(self) -> tuple[np.ndarray, np.ndarray, int]:
        """The moving-average filter's state (buffer (filter_steps, 6), running sum (6,), count), so a
        simulator snapshot can resume it (:meth:`set_filter_state`) instead of restarting it unfiltered."""
        return self._buf.copy(), self._sum.copy(), self._n

    def set_filter_state(self, state: tuple[np.ndarray, np.ndarray, int]) -> None:
        buf, total, n = state
        self._buf[:] = buf
        self._sum = np.asarray(total, dtype=np.float64).copy()
        self._n = int(n)

    def update(self, data: mujoco.MjData) -> np.ndarray:
        """Push this substep's reading and return the filtered wrench (6,) (running mean)."""
        k = self._n % len(self._buf)
        w = self.raw(data)
        self._sum += w - self._buf[k]
        self._buf[k] = w
        self._n += 1
        return self._sum / min(self._n, len(self._buf))

    def ratio(self, wrench: np.ndarray) -> float:
        """max(|F| / force_limit, |T| / torque_limit) of a (6,) wrench."""
        c = self.config
        f = (wrench[0] ** 2 + wrench[1] ** 2 + wrench[2] ** 2) ** 0.5
        t = (wrench[3] ** 2 + wrench[4] ** 2 + wrench[5] ** 2) ** 0.5
        return float(max(f / c.force_limit, t / c.torque_limit))

    def bin(self, wrench: np.ndarray) -> int:
        """Bin in [0, 6) of a (6,) wrench."""
        return int(np.searchsorted(np.asarray(self.config.bin_edges), self.ratio(wrench), side="right"))
