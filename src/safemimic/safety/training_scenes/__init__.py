"""Domain-randomized training scenes for the safety Q-functions (paper Sec. III-B, Fig. "Simulation
training domains"): articulated interaction, rigid pick-and-place and base navigation, the last also
with an object held in the hand ("carry": not a family of the paper's figure, see ``carry.py``).

These scenes are the only ones safety data is collected in; the evaluation tasks
(``safemimic.tasks``) are never imported here.
"""

from __future__ import annotations

from safemimic.safety.training_scenes.articulated import (
    ArticulatedConfig,
    ArticulatedLayout,
    ArticulatedScene,
)
from safemimic.safety.training_scenes.carry import CarryConfig, CarryScene, HeldObject
from safemimic.safety.training_scenes.common import SensorRandomization, TrainingScene
from safemimic.safety.training_scenes.navigation import NavigationConfig, NavigationLayout, NavigationScene
from safemimic.safety.training_scenes.pick_place import PickPlaceConfig, PickPlaceLayout, PickPlaceScene

FAMILIES: dict[str, type[TrainingScene]] = {
    ArticulatedScene.family: ArticulatedScene,
    PickPlaceScene.family: PickPlaceScene,
    NavigationScene.family: NavigationScene,
    CarryScene.family: CarryScene,
}


def make_scene(family: str) -> TrainingScene:
    """A fresh scene of ``family`` with its default randomization ranges."""
    try:
        return FAMILIES[family]()
    except KeyError:
        raise ValueError(f"unknown scene family {family!r}; choose from {sorted(FAMILIES)}") from None


__all__ = [
    "FAMILIES",
    "ArticulatedConfig",
    "ArticulatedLayout",
    "ArticulatedScene",
    "CarryConfig",
    "CarryScene",
    "HeldObject",
    "NavigationConfig",
    "NavigationLayout",
    "NavigationScene",
    "PickPlaceConfig",
    "PickPlaceLayout",
    "PickPlaceScene",
    "SensorRandomization",
    "TrainingScene",
    "make_scene",
]
