"""Articulated-interaction training scenes: one cabinet with a random drawer or door and a random handle.

Cabinet frame C (used for all local geometry below): origin at the centre of the moving part's front
face, x out of the front (towards the robot), z up, y = z x x. The carcass fills x in [-depth, 0]; the
moving part is a child body of the carcass, so MuJoCo filters their mutual contacts (parent/child) and
the part never jams in its frame. Opening is the positive direction of the part's joint in both kinds:

* drawer: slide joint along +x_C, range [0, travel];
* door: vertical hinge at the left or right edge (as seen from the robot), range [0, max angle];
* flap: horizontal hinge along the bottom outer edge (an oven's drop-down door), opening down towards the
  robot, range [0, max angle]; past a few degrees its weight pulls it open onto its stop (a bar handle is
  always horizontal on it, near the top edge).

The cabinet is placed so that the handle lands at a random point in front of the right arm, with a
random yaw of the cabinet about z (so the pull axis varies in the base frame).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from safemimic.safety.training_scenes.common import (
    Range,
    TrainingScene,
    add_box,
    choice,
    pitch_matrix,
    pitch_quat,
    uniform,
    yaw_matrix,
    yaw_quat,
)
from safemimic.world.scenes.scene import ArticulatedPart, SceneInfo

DRAWER, DOOR, FLAP = "drawer", "door", "flap"
HANDLE_SHAPES = ("bar_vertical", "bar_horizontal", "knob")


@dataclass(frozen=True)
class ArticulatedConfig:
    """Randomization ranges of the articulated family (uniform on each range; choices uniform).

    The paper (Fig. "Simulation training domains") only says "different objects and locations" in
    OmniGibson; these ranges are ours, chosen to cover kitchen-like drawers and doors within reach.
    """

    # Flaps are ours (2026-12-13, thirteenth session): no training scene had a horizontal hinge, and on
    # load_oven's bottom-hinged door the shipped networks scored grasp loss and object drop a flat 0.5
    # and F/T 0.5-0.8 on every pull while nothing failed (SafeMimic, seed 102: the opening given up).
    kinds: tuple[str, ...] = (DRAWER, DOOR, FLAP)
    hinge_sides: tuple[str, ...] = ("left", "right")  # as seen from the robot
    handle_shapes: tuple[str, ...] = HANDLE_SHAPES
    width: Range = (0.3, 0.6)  # m, front of the moving part along y_C
    height: Range = (0.25, 0.5)  # m, along z
    depth: Range = (0.35, 0.5)  # m, carcass depth
    panel_thickness: float = 0.02  # m
    cabinet_yaw: Range = (-0.35, 0.35)  # rad, front normal away from facing the robot
    extra_top: Range = (0.0, 0.4)  # m of fixed cabinet above the part (clutter for the arm)
    handle_x: Range = (0.6, 0.74)  # m, handle centre in the base frame (ahead)
    handle_y: Range = (-0.35, 0.0)  # m (right arm side)
    handle_z: Range = (0.6, 0.95)  # m, height
    handle_radius: Range = (0.008, 0.014)  # m, bar radius; knob half-width is radius + 6 mm
    handle_length: Range = (0.1, 0.18)  # m, bar length
    handle_standoff: Range = (0.05, 0.07)  # m, front face to handle centre (fingertips reach 2.5 cm past)
    handle_edge_offset: Range = (0.05, 0.09)  # m, door handle from the free edge
    drawer_travel: Range = (0.6, 0.85)  # fraction of the depth
    door_range: Range = (1.4, 1.9)  # rad
    flap_range: Range = (1.2, 1.57)  # rad: down to level (an oven door's stop) or a little above
    joint_damping: Range = (0.5, 10.0)  # N s/m (drawer) or N m s/rad (door)
    joint_frictionloss: Range = (0.0, 4.0)  # N or N m
    part_mass: Range = (0.5, 4.0)  # kg
    friction: Range = (0.4, 1.2)  # sliding friction of cabinet and handle geoms
    goal_fraction: float = 0.5  # goal: joint past this fraction of its range (opening episodes)
    close_probability: float = 0.35  # share of closing episodes: the part starts open, goal "closed"
    close_start: Range = (0.55, 0.9)  # fraction of the range the part starts at in a closing episode
    close_goal_fraction: float = 0.1  # closing goal: joint below this fraction of its range


@dataclass(frozen=True)
class ArticulatedLayout:
    """Ground truth the scripted planner uses (names in the compiled model)."""

    kind: str
    part_body: str
    joint: str
    handle_geom: str
    handle_axis: tuple[float, float, float]  # bar axis in the part body frame (knob: the y_C axis)
    open_limit: float  # m (drawer) or rad (door)
    goal_fraction: float  # open: joint >= this fraction of open_limit; close: joint <= it
    direction: str = "open"  # "open" (starts closed) or "close" (starts at start_fraction, pushed shut)
    start_fraction: float = 0.0


class ArticulatedScene(TrainingScene):
    family = "articulated"

    def __init__(self, config: ArticulatedConfig | None = None) -> None:
        super().__init__()
        self.config = config or ArticulatedConfig()
        self.layout: ArticulatedLayout | None = None

    def _build(self, spec: mujoco.MjSpec, rng: np.random.Generator) -> SceneInfo:
        c = self.config
        t = c.panel_thickness
        kind = choice(rng, c.kinds)
        side = choice(rng, c.hinge_sides)
        shape = choice(rng, c.handle_shapes)
        w, h, depth = uniform(rng, c.width), uniform(rng, c.height), uniform(rng, c.depth)
        yaw_c = uniform(rng, c.cabinet_yaw)
        extra_top = uniform(rng, c.extra_top)
        target = np.array([uniform(rng, c.handle_x), uniform(rng, c.handle_y), uniform(rng, c.handle_z)])
        radius, length = uniform(rng, c.handle_radius), uniform(rng, c.handle_length)
        standoff = uniform(rng, c.handle_standoff)
        damping, frictionloss = uniform(rng, c.joint_damping), uniform(rng, c.joint_frictionloss)
        mass, friction = uniform(rng, c.part_mass), uniform(rng, c.friction)
        closing = bool(rng.random() < c.close_probability)
        start_frac = uniform(rng, c.close_start) if closing else 0.0
        if kind == DOOR:
            limit = uniform(rng, c.door_range)
        elif kind == FLAP:
            limit = uniform(rng, c.flap_range)
            shape = "bar_horizontal" if shape == "bar_vertical" else shape
        else:
            limit = uniform(rng, c.drawer_travel) * depth
        q0 = start_frac * limit  # start position of the part's joint

        # Handle centre in C. Door: near the free edge; flap: near the top edge; drawer: anywhere across
        # the front.
        if kind == DOOR:
            off = uniform(rng, c.handle_edge_offset)
            yh = (w / 2 - off) if side == "left" else (-w / 2 + off)
        else:
            yh = uniform(rng, (-0.25 * w, 0.25 * w))
        if kind == FLAP:
            zh = h / 2 - uniform(rng, c.handle_edge_offset)
        else:
            z_room = 0.5 * h - 0.06 - (length / 2 if shape == "bar_vertical" else 0.03)
            zh = uniform(rng, (-max(z_room, 0.0), max(z_room, 0.0)))
        zc = float(target[2] - zh)  # height of the part centre above the floor
        if zc - h / 2 < 0.05:  # keep the part above the floor: shrink it (rare with the defaults)
            h = max(0.15, 2 * (zc - 0.05))
        xb = t + standoff
        handle_c = np.array([xb, yh, zh])
        # Where the handle is at the start (closing episodes: with the part at q0), in C.
        if kind == DOOR:
            y_hinge = -w / 2 if side == "left" else w / 2
            hinge_sign = -1.0 if side == "left" else 1.0  # the hinge axis is hinge_sign * z_C
            hinge = np.array([0.0, y_hinge, 0.0])
            handle_start = hinge + yaw_matrix(hinge_sign * q0) @ (handle_c - hinge)
        elif kind == FLAP:
            hinge = np.array([t, 0.0, -h / 2])  # the panel's outer bottom edge
            handle_start = hinge + pitch_matrix(q0) @ (handle_c - hinge)
        else:
            handle_start = handle_c + np.array([q0, 0.0, 0.0])

        # Cabinet pose: C's x axis points back at the robot, turned by yaw_c; the start handle at target.
        yaw_w = float(np.pi + yaw_c)
        rot = yaw_matrix(yaw_w)
        origin = target - rot @ handle_start
        origin[2] = zc
        cab = spec.worldbody.add_body(name="cabinet", pos=origin.tolist(), quat=yaw_quat(yaw_w))
        gap = 0.005
        top_z = h / 2 + gap + t + extra_top
        zmid, hz = (-zc + top_z) / 2, (zc + top_z) / 2
        wood = (0.62, 0.5, 0.38, 1.0)
        add_box(
            cab,
            "cabinet_back",
            [-depth + t / 2, 0, zmid],
            [t / 2, w / 2 + t, hz],
            friction=friction,
            rgba=wood,
        )
        for s, sgn in (("l", -1.0), ("r", 1.0)):
            add_box(
                cab,
                f"cabinet_side_{s}",
                [-depth / 2, sgn * (w / 2 + t / 2), zmid],
                [depth / 2, t / 2, hz],
                friction=friction,
                rgba=wood,
            )
        add_box(
            cab,
            "cabinet_top",
            [-depth / 2, 0, (h / 2 + gap + top_z) / 2],
            [depth / 2, w / 2 + t, (top_z - h / 2 - gap) / 2],
            friction=friction,
            rgba=wood,
        )
        plinth_hz = (zc - h / 2 - gap) / 2
        add_box(
            cab,
            "cabinet_plinth",
            [-depth / 2, 0, -zc + plinth_hz],
            [depth / 2, w / 2 + t, plinth_hz],
            friction=friction,
            rgba=wood,
        )

        # Moving part: a child body of the carcass.
        front = (0.75, 0.72, 0.65, 1.0)
        if kind in (DOOR, FLAP):
            # Built at q0 (MuJoCo's ``ref``: the joint value of the built pose), so that q = 0 is shut.
            if kind == DOOR:  # about the vertical edge
                y_hinge = -w / 2 if side == "left" else w / 2
                body_pos = np.array([0.0, y_hinge, 0.0])
                quat = yaw_quat(hinge_sign * q0)
                axis = [0.0, 0.0, -1.0] if side == "left" else [0.0, 0.0, 1.0]
            else:  # about +y_C through the outer bottom edge: the top edge turns out towards the robot
                body_pos = np.array([t, 0.0, -h / 2])
                quat = pitch_quat(q0)
                axis = [0.0, 1.0, 0.0]
            part = cab.add_body(name="part", pos=body_pos.tolist(), quat=quat)
            j = part.add_joint(name="part_joint", type=mujoco.mjtJoint.mjJNT_HINGE, axis=axis, pos=[0, 0, 0])
            add_box(
                part,
                "part_panel",
                np.array([t / 2, 0, 0]) - body_pos,
                [t / 2, w / 2, h / 2],
                friction=friction,
                mass=mass,
                rgba=front,
            )
        else:
            body_pos = np.zeros(3)
            part = cab.add_body(name="part", pos=[float(q0), 0.0, 0.0])
            j = part.add_joint(name="part_joint", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1.0, 0.0, 0.0])
            add_box(
                part,
                "part_panel",
                [t / 2, 0, 0],
                [t / 2, w / 2, h / 2],
                friction=friction,
                mass=0.5 * mass,
                rgba=front,
            )
            d_in = depth - t - 0.02
            wall_h = 0.3 * h
            add_box(
                part,
                "part_tray",
                [-d_in / 2, 0, -h / 2 + 0.006],
                [d_in / 2, w / 2 - 0.01, 0.005],
                friction=friction,
                mass=0.5 * mass,
                rgba=front,
            )
            for s, sgn in (("l", -1.0), ("r", 1.0)):
                add_box(
                    part,
                    f"part_wall_{s}",
                    [-d_in / 2, sgn * (w / 2 - 0.015), -h / 2 + wall_h],
                    [d_in / 2, 0.005, wall_h],
                    friction=friction,
                    mass=0.05,
                    rgba=front,
                )
            add_box(
                part,
                "part_wall_back",
                [-d_in, 0, -h / 2 + wall_h],
                [0.005, w / 2 - 0.01, wall_h],
                friction=friction,
                mass=0.05,
                rgba=front,
            )
        j.range = [0.0, float(limit)]
        j.ref = float(q0)  # qpos0 (the reset value) is the start position
        j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        j.damping = [damping, 0.0, 0.0]  # MuJoCo 4: (linear, and two nonlinear terms)
        j.frictionloss = frictionloss
        j.armature = 0.01

        handle_geoms = self._add_handle(part, shape, handle_c - body_pos, radius, length, xb - t, friction)
        axis_local = (0.0, 0.0, 1.0) if shape == "bar_vertical" else (0.0, 1.0, 0.0)
        self.layout = ArticulatedLayout(
            kind=kind,
            part_body="part",
            joint="part_joint",
            handle_geom="handle",
            handle_axis=axis_local,
            open_limit=float(limit),
            goal_fraction=c.close_goal_fraction if closing else c.goal_fraction,
            direction="close" if closing else "open",
            start_fraction=start_frac,
        )
        self.params.update(
            kind=kind,
            hinge_side=side if kind == DOOR else ("bottom" if kind == FLAP else "none"),
            handle_shape=shape,
            width=w,
            height=h,
            depth=depth,
            cabinet_yaw=yaw_c,
            extra_top=extra_top,
            handle_pos=[float(v) for v in target],
            handle_radius=radius,
            handle_length=length,
            handle_standoff=standoff,
            open_limit=float(limit),
            direction="close" if closing else "open",
            start_fraction=start_frac,
            joint_damping=damping,
            joint_frictionloss=frictionloss,
            part_mass=mass,
            friction=friction,
        )
        return SceneInfo(
            articulated=[ArticulatedPart(name="part", joint="part_joint", handle_geoms=tuple(handle_geoms))],
            touchable_geoms=list(handle_geoms),
        )

    @staticmethod
    def _add_handle(
        part: mujoco.MjsBody,
        shape: str,
        centre: np.ndarray,
        radius: float,
        length: float,
        standoff: float,
        friction: float,
    ) -> list[str]:
        """Handle geoms on ``part`` (``centre`` in the part body frame, x out of the front)."""
        metal = (0.3, 0.3, 0.32, 1.0)
        x0 = centre[0] - standoff  # the front face of the panel
        names = ["handle"]
        if shape == "knob":
            kw = radius + 0.006
            add_box(part, "handle", centre, [0.012, kw, kw], friction=friction, rgba=metal)
            post_len = standoff - 0.012
            add_box(
                part,
                "handle_post_0",
                [x0 + post_len / 2, centre[1], centre[2]],
                [post_len / 2, 0.007, 0.007],
                friction=friction,
                rgba=metal,
            )
            return [*names, "handle_post_0"]
        along = np.array([0.0, 0.0, 1.0]) if shape == "bar_vertical" else np.array([0.0, 1.0, 0.0])
        a, b = centre - along * length / 2, centre + along * length / 2
        g = part.add_geom(
            name="handle",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            size=[radius, 0, 0],
            fromto=[*a.tolist(), *b.tolist()],
            rgba=list(metal),
        )
        g.friction = [friction, 0.01, 0.001]
        g.group = 0
        for i, end in enumerate((a, b)):
            p = end + along * 0.012 * (1 if i == 0 else -1)
            add_box(
                part,
                f"handle_post_{i}",
                [x0 + standoff / 2, p[1], p[2]],
                [standoff / 2, 0.006, 0.006],
                friction=friction,
                rgba=metal,
            )
            names.append(f"handle_post_{i}")
        return names

    def goal_reached(self, model: mujoco.MjModel, data: mujoco.MjData, holding: int) -> bool:
        lay = self.layout
        if lay is None:
            raise RuntimeError("ArticulatedScene.goal_reached before build: build the world first")
        q = float(data.qpos[model.joint(lay.joint).qposadr[0]])
        if lay.direction == "close":
            return q <= lay.goal_fraction * lay.open_limit
        return q >= lay.goal_fraction * lay.open_limit
