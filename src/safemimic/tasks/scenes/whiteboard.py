"""A wall-mounted whiteboard with marker ink, and the ink tracker (``erase_whiteboard``).

The ink is a grid of square cells on the board's front face (a plane facing -x). Each cell is a thin
visual geom (no collisions); :class:`InkTracker` erases a cell when the eraser presses on the board
within a force band (``force_band``, default 2-30 N: lighter contact only smears, harder is not needed)
with the cell under the eraser's face. It runs once per physics substep from the robot's monitor hook
and costs one pass over the contact list plus a vectorised rectangle test.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import mujoco
import numpy as np

from safemimic.tasks.scenes.common import WHITE, PartBuilder, PartInfo, SceneObject, box_geom

INK_RGBA = (0.1, 0.15, 0.6, 1.0)


@dataclass(frozen=True)
class InkConfig:
    region_y: tuple[float, float] = (-0.42, -0.12)  # world y range of the writing, m
    region_z: tuple[float, float] = (1.0, 1.2)  # world z range, m
    cell: float = 0.02  # m, square cells
    force_band: tuple[float, float] = (2.0, 30.0)  # N, normal force between eraser and board that erases


def add_whiteboard(
    name: str,
    face_x: float,
    center_y: float,
    center_z: float = 1.1,
    half_size: tuple[float, float] = (0.6, 0.35),
    ink: InkConfig | None = None,
) -> PartBuilder:
    """A 2 cm thick board whose front face is the plane x = ``face_x``; ink cells ``{name}_ink_{i}``."""
    ink = ink or InkConfig()

    def build(spec: mujoco.MjSpec, rng: np.random.Generator) -> PartInfo:
        body = spec.worldbody.add_body(name=name, pos=[face_x + 0.01, center_y, center_z])
        board = box_geom(body, name, (0, 0, 0), (0.01, half_size[0], half_size[1]), WHITE, friction=0.3)
        # The eraser's felt makes the contact compliant (~1 cm to full load); the board carries it because
        # the eraser is a generic free item: 1 cm wide impedance ramp, slow time constant.
        board.solimp = [0.3, 0.95, 0.015, 0.5, 2.0]
        board.solref = [0.06, 1.0]
        box_geom(
            body,
            f"{name}_frame",
            (0.012, 0, 0),
            (0.008, half_size[0] + 0.02, half_size[1] + 0.02),
            (0.5, 0.5, 0.5, 1),
        )
        box_geom(
            body,
            f"{name}_mount",
            (0.3, 0, -center_z / 2 - 0.01),
            (0.3, 0.05, center_z / 2),
            (0.5, 0.5, 0.5, 1),
        )
        for i, (y, z) in enumerate(ink_cells(ink)):
            box_geom(
                body,
                f"{name}_ink_{i}",
                (-0.0105, y - center_y, z - center_z),
                (0.0005, ink.cell / 2, ink.cell / 2),
                INK_RGBA,
                collide=False,
            )
        return PartInfo(
            objects=[SceneObject(name, "whiteboard", name, (0.02, 2 * half_size[0], 2 * half_size[1]))]
        )

    return build


def ink_cells(ink: InkConfig) -> np.ndarray:
    """(N, 2) world (y, z) centres of the ink cells."""
    ys = np.arange(ink.region_y[0] + ink.cell / 2, ink.region_y[1], ink.cell)
    zs = np.arange(ink.region_z[0] + ink.cell / 2, ink.region_z[1], ink.cell)
    yy, zz = np.meshgrid(ys, zs, indexing="ij")
    return np.stack([yy.ravel(), zz.ravel()], axis=1)


_TRACKERS: weakref.WeakKeyDictionary[mujoco.MjData, InkTracker] = weakref.WeakKeyDictionary()


class InkTracker:
    """Per-substep ink erasing for one (model, data). ``erased`` is the (N,) bool mask of the cells."""

    def __init__(self, model: mujoco.MjModel, board: str, eraser: str, ink: InkConfig) -> None:
        self.model = model
        self.ink = ink
        self.board_geom = model.geom(board).id
        self.eraser_geom = model.geom(eraser).id
        self.eraser_half = model.geom_size[self.eraser_geom].copy()
        self.cells = ink_cells(ink)
        self.cell_geoms = np.array([model.geom(f"{board}_ink_{i}").id for i in range(len(self.cells))])
        self.erased = np.zeros(len(self.cells), dtype=bool)
        self.last_force = 0.0
        self._f6 = np.zeros(6)

    def reset(self) -> None:
        self.erased[:] = False
        self.model.geom_rgba[self.cell_geoms, 3] = 1.0

    @property
    def fraction_erased(self) -> float:
        return float(self.erased.mean()) if self.erased.size else 1.0

    def step(self, data: mujoco.MjData) -> None:
        n = data.ncon
        if n == 0:
            self.last_force = 0.0
            return
        g = data.contact.geom[:n]
        e, b = self.eraser_geom, self.board_geom
        idx = np.flatnonzero(((g[:, 0] == e) & (g[:, 1] == b)) | ((g[:, 0] == b) & (g[:, 1] == e)))
        if idx.size == 0:
            self.last_force = 0.0
            return
        f = 0.0
        for i in idx:
            mujoco.mj_contactForce(self.model, data, int(i), self._f6)
            f += self._f6[0]
        self.last_force = f
        lo, hi = self.ink.force_band
        if not lo <= f <= hi:
            return
        rot = data.geom_xmat[e].reshape(3, 3)
        ext = np.abs(rot) @ self.eraser_half  # (3,) world half extents of the eraser box
        c = data.geom_xpos[e]
        under = (np.abs(self.cells[:, 0] - c[1]) <= ext[1]) & (np.abs(self.cells[:, 1] - c[2]) <= ext[2])
        new = under & ~self.erased
        if new.any():
            self.erased |= new
            self.model.geom_rgba[self.cell_geoms[new], 3] = 0.0

    def attach(self, monitor_owner: object) -> None:
        """Run :meth:`step` after every substep of ``monitor_owner.monitor`` (a ``MujocoRobot``)."""
        monitor = monitor_owner.monitor  # type: ignore[attr-defined]
        inner = monitor.step

        def step(data: mujoco.MjData) -> None:
            inner(data)
            self.step(data)

        monitor.step = step
        _TRACKERS[monitor_owner.data] = self  # type: ignore[attr-defined]


def ink_tracker_of(data: mujoco.MjData) -> InkTracker | None:
    """The tracker attached to the robot owning ``data``, if any."""
    return _TRACKERS.get(data)
