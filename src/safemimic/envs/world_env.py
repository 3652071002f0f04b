"""The world as a gymnasium environment (for RL users; SafeMimic itself uses the ``Robot`` interface).

Observation: ``{"points": (N, 3) float32 base frame, "proprio": (22,) float32}`` (see ``Observation``).
Action: the (10,) vector of :mod:`safemimic.world.action`, as float32. Entries beyond the per-action
limits are clipped (the translation is scaled to at most 0.15 m); if ``|a[9]| >= 0.5`` the step is a
gripper command (open if positive) and the motion entries are ignored, else ``a[9]`` is ignored.
``info`` carries the simulator's ground truth: ``unsafe`` and ``failures`` (mode -> reason).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from safemimic.world.action import (
    ACTION_DIM,
    MAX_BASE_ROTATION,
    MAX_BASE_TRANSLATION,
    MAX_EE_ROTATION,
    MAX_EE_TRANSLATION,
    Action,
    clip_to_limits,
)
from safemimic.world.observation import PROPRIO_DIM, Observation
from safemimic.world.robot.mujoco_robot import MujocoRobot
from safemimic.world.scenes import Scene, TabletopScene  # noqa: F401

SCENES: dict[str, type[Scene]] = {"tabletop": TabletopScene}

_HIGH = np.array(
    [MAX_EE_TRANSLATION] * 3 + [MAX_EE_ROTATION] * 3 + [MAX_BASE_TRANSLATION] * 2 + [MAX_BASE_ROTATION, 1.0],
    dtype=np.float32,
)


def vector_to_action(a: np.ndarray) -> Action:
    """Clip a raw (10,) vector into a valid :class:`Action` (rules in the module docstring)."""
    v = np.asarray(a, dtype=np.float64).reshape(-1)
    if v.shape != (ACTION_DIM,):
        raise ValueError(f"action must have {ACTION_DIM} entries, got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"action has non-finite entries: {v.tolist()}")
    if abs(v[9]) >= 0.5:
        return Action.gripper(v[9] > 0)
    v = clip_to_limits(np.clip(v, -_HIGH, _HIGH))
    v[9] = 0.0
    return Action(v)


class WorldEnv(gym.Env[dict[str, np.ndarray], np.ndarray]):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(
        self, scene: str | None = None, task: str | None = None, render_mode: str | None = None
    ) -> None:
        if (scene is None) == (task is None):
            raise ValueError("give exactly one of scene= or task=")
        self.task_name = task
        self.task: Any = None
        if task is not None:
            from safemimic.tasks.registry import make_task  # noqa: PLC0415 - tasks are optional

            self.task = make_task(task)
            self.robot = self.task.make_robot(seed=0)
        else:
            if scene not in SCENES:
                raise ValueError(f"unknown scene {scene!r}; choose one of {sorted(SCENES)}")
            self.robot = MujocoRobot(SCENES[scene]())
        n = self.robot.config.camera.num_points
        self.observation_space = gym.spaces.Dict(  # type: ignore[assignment]
            {
                "points": gym.spaces.Box(-np.inf, np.inf, (n, 3), np.float32),
                "proprio": gym.spaces.Box(-np.inf, np.inf, (PROPRIO_DIM,), np.float32),
            }
        )
        self.action_space = gym.spaces.Box(-_HIGH, _HIGH, (ACTION_DIM,), np.float32)
        self.render_mode = render_mode
        self._renderer: Any = None
        self._segment = 0

    def _obs(self, o: Observation) -> dict[str, np.ndarray]:
        return {"points": o.points.astype(np.float32), "proprio": o.proprio().astype(np.float32)}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        s = int(self.np_random.integers(2**31))
        if self.task is not None:
            self.task.reset(self.robot, s)
            obs = self.robot.observe()
        else:
            obs = self.robot.reset(seed=s)
        self._segment = 0
        return self._obs(obs), {"segment": 0}

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        out = self.robot.act(vector_to_action(action))
        safety = self.robot.last_safety
        reward, terminated = 0.0, False
        if self.task is not None:
            segs = self.task.segments()
            if self._segment < len(segs) and segs[self._segment].predicate.check(self.robot):
                self._segment += 1
                reward = 1.0
            terminated = self._segment >= len(segs)
        info = {
            "unsafe": safety.unsafe,
            "failures": {m.slug: e.reason for m, e in safety.events.items()},
            "tracking_error": out.tracking_error,
            "segment": self._segment,
        }
        return self._obs(self.robot.observe()), reward, terminated, False, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        import mujoco  # noqa: PLC0415

        if self._renderer is None:
            try:
                self._renderer = mujoco.Renderer(self.robot.model, 240, 320)
            except Exception as exc:  # no GL backend on this machine
                raise RuntimeError(
                    f"offscreen rendering is unavailable ({exc}); set MUJOCO_GL=egl or osmesa before "
                    "importing "
                    "safemimic, or use render_mode=None"
                ) from exc
        self._renderer.update_scene(self.robot.data, camera="head_camera")
        return np.asarray(self._renderer.render())

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
