"""An open cardboard box (static container on a table) for ``boxing``.

The walls are what makes the human's side grasp fail: a hand holding the item from the side keeps the
wrist at item height behind it, so lowering the item into a 22 cm box drives the palm into the near wall.
"""

from __future__ import annotations

import mujoco
import numpy as np

from safemimic.tasks.scenes.common import CARDBOARD, PartBuilder, PartInfo, SceneObject, hollow_box


def add_cardboard_box(
    name: str,
    center: tuple[float, float],
    support_height: float,
    inner_half: tuple[float, float, float] = (0.11, 0.11, 0.06),
    wall: float = 0.01,
) -> PartBuilder:
    """An open-top box whose floor rests on ``support_height``; inner cavity of half sizes ``inner_half``.

    Static (a real cardboard box would slide; a static one keeps contacts few and the task well posed)."""

    def build(spec: mujoco.MjSpec, rng: np.random.Generator) -> PartInfo:
        body = spec.worldbody.add_body(name=name, pos=[center[0], center[1], support_height])
        hollow_box(body, name, inner_half, wall, open_side="top", rgba=CARDBOARD)
        ext = (2 * (inner_half[0] + wall), 2 * (inner_half[1] + wall), 2 * inner_half[2] + wall)
        return PartInfo(objects=[SceneObject(name, "box", name, ext)])

    return build
