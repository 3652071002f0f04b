"""Environments the robot acts in: a ``Scene`` adds bodies to the world and names what is touchable."""

from safemimic.world.scenes.scene import ArticulatedPart, Scene, SceneInfo
from safemimic.world.scenes.tabletop import TabletopScene

__all__ = ["ArticulatedPart", "Scene", "SceneInfo", "TabletopScene"]
