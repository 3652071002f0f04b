"""TIAGo++ figures (link offsets, joint ranges, masses, gains, sensor specs) shipped with the package.

Source: ``figures/tiago_dual.json``, copied from the project's ``shared/robots/tiago_dual.json``, whose
numbers were read from the MuJoCo Menagerie model ``pal_tiago_dual`` (Apache-2.0), itself derived from
PAL Robotics' URDF. Only numbers are used: the model built from them has primitive collision shapes.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from importlib import resources
from typing import Any


@dataclass(frozen=True)
class JointFigure:
    name: str
    type: str  # "hinge" | "slide"
    axis: tuple[float, float, float]
    range: tuple[float, float] | None
    damping: float


@dataclass(frozen=True)
class BodyFigure:
    name: str
    parent: str | None
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]  # w x y z
    mass: float
    ipos: tuple[float, float, float]
    diaginertia: tuple[float, float, float]
    joints: tuple[JointFigure, ...]


@dataclass(frozen=True)
class ActuatorFigure:
    joint: str
    kp: float
    ctrlrange: tuple[float, float] | None
    forcerange: tuple[float, float] | None


@dataclass(frozen=True)
class RobotFigures:
    bodies: tuple[BodyFigure, ...]
    actuators: dict[str, ActuatorFigure]
    contact_excludes: tuple[tuple[str, str], ...]
    arm_joint_frictionloss: float
    base_footprint_radius: float
    torso_column_center: tuple[float, float, float]
    torso_column_half_size: tuple[float, float, float]
    finger_travel: tuple[float, float]
    camera_fov_deg: tuple[float, float]  # horizontal, vertical
    camera_depth_range: tuple[float, float]
    camera_resolution: tuple[int, int]  # width, height
    ft_range_force: tuple[float, float]  # Fx/Fy, Fz in N
    ft_range_torque: float  # N m
    raw: dict[str, Any]

    def body(self, name: str) -> BodyFigure:
        for b in self.bodies:
            if b.name == name:
                return b
        raise KeyError(f"no body {name!r} in the TIAGo++ figures")

    def joint(self, name: str) -> JointFigure:
        for b in self.bodies:
            for j in b.joints:
                if j.name == name:
                    return j
        raise KeyError(f"no joint {name!r} in the TIAGo++ figures")


def _t(x: Any) -> tuple[float, ...]:
    return tuple(float(v) for v in x)


@cache
def load_figures() -> RobotFigures:
    """Parse the shipped figures file (cached)."""
    text = resources.files("safemimic.world.robot").joinpath("figures/tiago_dual.json").read_text()
    d = json.loads(text)
    axis_default = _t(d["defaults"]["joint_axis_if_unspecified"])
    bodies = []
    for b in d["bodies"]:
        inert = b["inertial"]
        joints = tuple(
            JointFigure(
                name=j["name"],
                type=j.get("type", "hinge"),
                axis=_t(j.get("axis", axis_default)),  # type: ignore[arg-type]
                range=_t(j["range"]) if j.get("range") is not None else None,  # type: ignore[arg-type]
                damping=float(j.get("damping", 0.0)),
            )
            for j in b.get("joints", [])
        )
        bodies.append(
            BodyFigure(
                name=b["name"],
                parent=b["parent"],
                pos=_t(b["pos"]),  # type: ignore[arg-type]
                quat=_t(b["quat_wxyz"]),  # type: ignore[arg-type]
                mass=float(inert["mass"]),
                ipos=_t(inert["pos"]),  # type: ignore[arg-type]
                diaginertia=_t(inert["diaginertia"]),  # type: ignore[arg-type]
                joints=joints,
            )
        )
    actuators = {
        name: ActuatorFigure(
            joint=name,
            kp=float(a["kp"]),
            ctrlrange=_t(a["ctrlrange"]) if "ctrlrange" in a else None,  # type: ignore[arg-type]
            forcerange=_t(a["forcerange"]) if "forcerange" in a else None,  # type: ignore[arg-type]
        )
        for name, a in d["actuators"].items()
    }
    cam = d["sensors"]["head_camera"]
    ft = d["sensors"]["wrist_force_torque"]["sensing_range"]
    col = d["base"]["torso_column_box"]
    return RobotFigures(
        bodies=tuple(bodies),
        actuators=actuators,
        contact_excludes=tuple((a, b) for a, b in d["contact_excludes"]),
        arm_joint_frictionloss=float(d["defaults"]["arm_joint_frictionloss"]),
        base_footprint_radius=float(d["base"]["footprint_radius"]),
        torso_column_center=_t(col["center"]),  # type: ignore[arg-type]
        torso_column_half_size=_t(col["half_size"]),  # type: ignore[arg-type]
        finger_travel=_t(d["gripper"]["finger_travel"]),  # type: ignore[arg-type]
        camera_fov_deg=(float(cam["fov_deg"]["horizontal"]), float(cam["fov_deg"]["vertical"])),
        camera_depth_range=_t(cam["depth_range_m"]),  # type: ignore[arg-type]
        camera_resolution=(int(cam["resolution"][0]), int(cam["resolution"][1])),
        ft_range_force=(float(ft["Fx_Fy_N"]), float(ft["Fz_N"])),
        ft_range_torque=float(ft["Tx_Ty_Tz_Nm"]),
        raw=d,
    )
