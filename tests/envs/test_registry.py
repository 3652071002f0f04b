"""Every registered gymnasium id passes gymnasium's env checker and steps."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import safemimic  # noqa: F401 - registers the environments
from safemimic.envs import ENV_IDS
from safemimic.envs.world_env import vector_to_action


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_check_env(env_id: str) -> None:
    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert obs["points"].shape[1] == 3 and "unsafe" in info
    env.close()


def test_vector_to_action_clips_and_splits() -> None:
    a = vector_to_action(np.r_[1.0, 1.0, 0, 0, 0, 0, 0, 0, 0, 0.2])
    assert np.linalg.norm(a.ee_translation) == pytest.approx(0.15) and a.gripper_command == 0.0
    g = vector_to_action(np.r_[0.1, 0, 0, 0, 0, 0, 0, 0, 0, -0.9])
    assert g.is_gripper and not g.moves_arm and g.gripper_command == -1.0
    with pytest.raises(ValueError, match="non-finite"):
        vector_to_action(np.full(10, np.nan))
