"""Every registered task builds, resets and declares consistent segments and objects."""

import numpy as np
import pytest

from safemimic.tasks import TASKS, make_task
from safemimic.tasks.predicates import base_pose, entity_position
from safemimic.video.segment import SegmentType


def test_seven_tasks_of_the_paper():
    assert list(TASKS) == [
        "boxing",
        "shelving",
        "store_in_drawer",
        "erase_whiteboard",
        "refrigerating",
        "fill_pot",
        "load_oven",
    ]


def test_unknown_task_lists_valid_ones():
    with pytest.raises(KeyError, match="valid tasks: boxing"):
        make_task("cooking")


@pytest.mark.parametrize("name", list(TASKS))
def test_task_builds_resets_and_checks(name):
    task = make_task(name)
    cfg = task.default_config()
    with pytest.raises(AttributeError):  # frozen config
        cfg.__setattr__(next(iter(cfg.__dataclass_fields__)), None)
    robot = task.make_robot(seed=0)
    segs = task.segments()
    assert segs[0].type is SegmentType.NAVIGATION
    objects = {o.name for o in task.scene_objects()}
    for s in segs:
        assert set(s.objects) <= objects, (
            f"{name}: segment {s.label.text} names objects not in the scene {objects}"
        )
    ok = task.segment_success(robot)
    assert len(ok) == len(segs) and not ok[0], "the robot must start away from the first object"
    first = entity_position(
        robot.model,
        robot.data,
        task.scene_objects()[[o.name for o in task.scene_objects()].index(segs[0].objects[0])].body,
    )
    dist = np.linalg.norm(first[:2] - base_pose(robot.model, robot.data)[:2])
    assert 1.0 <= dist <= 2.3, f"{name}: first object {dist:.2f} m away"
    assert not task.success(robot)
    robot.hold(0.2)
    assert not robot.last_safety.unsafe, f"{name}: unsafe at rest: {robot.last_safety.describe()}"
    assert task.human_strategy() and task.feasible_strategies()
    assert task.gap.expected and 0 <= task.gap.segment < len(segs)
