"""The task registry: a plain dict from task name to task class (paper Sec. IV, seven tasks)."""

from __future__ import annotations

from collections.abc import Callable

from safemimic.tasks.base import Task
from safemimic.tasks.boxing import Boxing
from safemimic.tasks.erase_whiteboard import EraseWhiteboard
from safemimic.tasks.fill_pot import FillPot
from safemimic.tasks.load_oven import LoadOven
from safemimic.tasks.refrigerating import Refrigerating
from safemimic.tasks.shelving import Shelving
from safemimic.tasks.store_in_drawer import StoreInDrawer
from safemimic.world.scenes.scene import Scene

TASKS: dict[str, type[Task]] = {
    cls.name: cls
    for cls in (Boxing, Shelving, StoreInDrawer, EraseWhiteboard, Refrigerating, FillPot, LoadOven)
}


def make_task(name: str, config: object = None) -> Task:
    """A task by name (default config unless given); unknown names raise ``KeyError`` listing valid ones."""
    try:
        cls = TASKS[name]
    except KeyError:
        raise KeyError(f"unknown task {name!r}; valid tasks: {', '.join(TASKS)}") from None
    return cls(config)


def variant_error(name: str, style: str = "default", layout: str | None = None) -> str:
    """Why ``(name, style, layout)`` is not a task variant the demos can perform ("" if it is)."""
    from safemimic.tasks.base import STYLES  # noqa: PLC0415
    from safemimic.tasks.shelving import LAYOUTS  # noqa: PLC0415

    if name not in TASKS:
        return f"unknown task {name!r}; valid tasks: {', '.join(TASKS)}"
    if style not in STYLES:
        return f"unknown style {style!r}; valid styles: {', '.join(STYLES)}"
    if layout is not None:
        if not hasattr(TASKS[name].default_config(), "layout"):
            return f"task {name!r} has no layouts (only shelving does)"
        if layout not in LAYOUTS:
            return f"unknown layout {layout!r}; valid: {', '.join(LAYOUTS)}"
    return ""


def scene_factories() -> dict[str, Callable[[], Scene]]:
    """Task name -> a function building a fresh scene of it (for evaluation-only task transitions)."""

    def factory(name: str) -> Callable[[], Scene]:
        return lambda: make_task(name).build_scene()

    return {name: factory(name) for name in TASKS}
