"""Gymnasium environments. ``import safemimic`` registers every id in :data:`ENV_IDS`."""

from safemimic.envs.registry import ENV_IDS, register_all

__all__ = ["ENV_IDS", "register_all"]
