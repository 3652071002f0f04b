"""The seven SafeMimic tasks (paper Sec. IV): home scenes built in code, segments with success
predicates, embodiment gaps, the human's strategy and robot-feasible strategies.

>>> from safemimic.tasks import make_task
>>> task = make_task("boxing"); robot = task.make_robot(seed=0)
"""

from safemimic.tasks.base import STYLES, EmbodimentGap, HumanStyle, Segment, Task
from safemimic.tasks.registry import TASKS, make_task
from safemimic.tasks.strategy import Step, StrategyResult, run_strategy

__all__ = [
    "STYLES",
    "TASKS",
    "EmbodimentGap",
    "HumanStyle",
    "Segment",
    "StrategyResult",
    "Task",
    "make_task",
    "run_strategy",
]


def human_strategy(task: Task, style: HumanStyle | None = None) -> list[Step]:
    """The human's strategy of ``task`` in robot terms (see ``Task.human_strategy``)."""
    return task.human_strategy(style)
