"""Simulated human demonstrations: a kinematic human performs a task's human strategy and the result
is written as a human track (``safemimic.video.track``) with ground-truth segments."""

from safemimic.demos.generator import DEFAULT_NOISE, DemoConfig, record_demo, write_demo
from safemimic.demos.human import KinematicHuman

__all__ = ["DEFAULT_NOISE", "DemoConfig", "KinematicHuman", "record_demo", "write_demo"]
