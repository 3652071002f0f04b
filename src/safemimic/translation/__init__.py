"""Translation of parsed human segments into the robot's initial plan (base twists, end-effector deltas).

::

    from safemimic.translation import translate
    plan = translate(track, segments)        # Plan of PlannedSegment(segment, actions, success, human_grasp)
"""

from safemimic.translation.plan import HumanGrasp, Plan, PlannedSegment, SuccessSpec
from safemimic.translation.translate import (
    TranslationConfig,
    base_actions,
    ee_actions,
    hip_poses,
    human_grasp,
    place_offset,
    translate,
    translate_segment,
    wrist_in_body,
)

__all__ = [
    "HumanGrasp",
    "Plan",
    "PlannedSegment",
    "SuccessSpec",
    "TranslationConfig",
    "base_actions",
    "ee_actions",
    "hip_poses",
    "human_grasp",
    "place_offset",
    "translate",
    "translate_segment",
    "wrist_in_body",
]
