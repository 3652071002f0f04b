"""Action algebra: -a is the exact inverse, validation says what to fix."""

import numpy as np
import pytest

from safemimic.world.action import Action, InvalidActionError
from safemimic.world.robot.mujoco_robot import se2_exp


def compose(p: np.ndarray, d: np.ndarray) -> np.ndarray:
    c, s = np.cos(p[2]), np.sin(p[2])
    return np.array([p[0] + c * d[0] - s * d[1], p[1] + s * d[0] + c * d[1], p[2] + d[2]])


@pytest.mark.parametrize("twist", [(0.3, 0.0, 0.0), (0.2, -0.1, 0.7), (0.0, 0.0, -1.2), (0.5, 0.4, 1.5)])
def test_base_twist_inverse_is_exact(twist: tuple[float, float, float]) -> None:
    xi = np.array(twist)
    start = np.array([0.4, -1.0, 0.3])
    there = compose(start, se2_exp(xi))
    back = compose(there, se2_exp(-xi))
    np.testing.assert_allclose(back, start, atol=1e-12)


def test_se2_exp_matches_integrated_arc() -> None:
    xi = np.array([0.4, 0.1, 0.9])
    p = np.zeros(3)
    n = 20000
    for _ in range(n):  # Euler-integrate the body twist
        p = compose(p, xi / n)
    np.testing.assert_allclose(p, se2_exp(xi), atol=1e-4)


def test_negation_and_validation() -> None:
    a = Action.ee([0.1, 0.0, -0.05], [0.0, 0.2, 0.0])
    assert np.array_equal((-a).vector, -a.vector)
    assert np.array_equal(a.inverse().inverse().vector, a.vector)
    assert Action.close_gripper().inverse().gripper_command == 1.0
    with pytest.raises(InvalidActionError, match="split it"):
        Action.ee([0.2, 0, 0]).validate()
    with pytest.raises(InvalidActionError, match="cannot be combined"):
        Action(np.r_[0.05, np.zeros(8), 1.0]).validate()
    with pytest.raises(InvalidActionError, match="non-finite"):
        Action(np.r_[np.nan, np.zeros(9)]).validate()
    with pytest.raises(InvalidActionError, match="10 numbers"):
        Action(np.zeros(3))
