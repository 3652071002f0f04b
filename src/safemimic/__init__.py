"""SafeMimic: safe and autonomous human-to-robot imitation for mobile manipulation (TIAGo++ in MuJoCo).

The package reads as the pipeline: ``video`` (parse a human track into segments) -> ``translation``
(robot-frame actions) -> ``safety`` (safety Q-functions) -> ``exploration`` (Algorithm 1) -> ``memory``
(policy memory) -> ``evaluation``; beside them the simulated ``world`` (robot, sensors, failure
detectors), the ``tasks`` and a thin ``cli``. Importing it registers the gymnasium environments.
"""

import os

# Offscreen rendering (keyframes, env.render) needs a headless GL backend chosen before mujoco loads;
# EGL works on machines without a display. Set MUJOCO_GL yourself to override.
os.environ.setdefault("MUJOCO_GL", "egl")

from safemimic.envs import register_all as _register_all  # noqa: E402

__version__ = "0.1.0"

_register_all()
