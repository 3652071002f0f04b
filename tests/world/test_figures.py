"""The built model carries the figures' joint ranges, names and arm geometry."""

import numpy as np

from safemimic.world.model import build_world
from safemimic.world.robot.figures import load_figures


def test_joint_ranges_equal_figures() -> None:
    m = build_world(None).model
    fig = load_figures()
    n = 0
    for b in fig.bodies:
        assert m.body(b.name) is not None
        for j in b.joints:
            if j.range is None:
                continue
            np.testing.assert_allclose(m.joint(j.name).range, j.range, atol=1e-9)
            n += 1
    assert n >= 19  # torso, 2 head, 14 arm, 4 finger joints


def test_right_wrist_reach_from_shoulder() -> None:
    import mujoco

    m = build_world(None).model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)  # all joints at 0: the arm stretched out
    reach = np.linalg.norm(d.body("arm_right_7_link").xpos - d.body("arm_right_1_link").xpos)
    assert 0.70 <= reach <= 0.80


def test_masses_and_excludes_from_figures() -> None:
    m = build_world(None).model
    fig = load_figures()
    for b in fig.bodies:
        assert m.body(b.name).mass[0] == np.float64(b.mass) or abs(m.body(b.name).mass[0] - b.mass) < 1e-9
    names = {
        (m.body(a).name, m.body(b).name)
        for a, b in zip(*np.divmod(m.exclude_signature, 1 << 16), strict=True)
    }
    for a, b in fig.contact_excludes:
        assert (a, b) in names or (b, a) in names
