"""A plain registry of the gymnasium ids: ``safemimic/<Name>-v0`` -> constructor kwargs."""

from __future__ import annotations

import gymnasium as gym

ENTRY_POINT = "safemimic.envs.world_env:WorldEnv"

# id -> kwargs of WorldEnv. Scene envs are plain worlds (reward 0); task envs are added by
# ``safemimic.tasks`` when it is importable (see register_all).
ENV_IDS: dict[str, dict[str, str]] = {
    "safemimic/Tabletop-v0": {"scene": "tabletop"},
}


def register_all() -> None:
    """Register every id with gymnasium (idempotent)."""
    try:
        from safemimic.tasks.registry import TASKS  # noqa: PLC0415 - optional until tasks exist
    except ImportError:
        TASKS = {}
    for name in TASKS:
        camel = "".join(p.capitalize() for p in name.split("_"))
        ENV_IDS.setdefault(f"safemimic/{camel}-v0", {"task": name})
    for env_id, kwargs in ENV_IDS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=ENTRY_POINT, kwargs=dict(kwargs), max_episode_steps=200)
