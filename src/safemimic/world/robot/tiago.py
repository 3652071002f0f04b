"""TIAGo++ built in code with ``mujoco.MjSpec`` from the shipped figures.

Bodies and joints keep the names of the figures (and so of the official meshed model); collision shapes
are primitives sized to the link offsets: a capsule from each arm link's origin to its child's origin,
boxes for the base column, torso, head, palm and finger pads. Added bodies/joints (not in the figures):

* ``base_x``, ``base_y`` (slide) and ``base_yaw`` (hinge) on ``base_link``: a planar base driven to
  commanded poses (the menagerie's base is a free joint on omni wheels; the usual simplification).
* ``wrist_{side}_ft_link`` between ``arm_{side}_7_link`` and the fingers, at identity pose: it carries
  the force/torque sensor site, so the sensor measures everything the gripper touches.
* sites ``gripper_{side}_grasping_frame`` (tool point at the finger pad centre, 0.2265 m along the
  arm_7 z axis; z = approach, y = the axis the fingers close along) and ``head_camera`` on ``head_2_link``.

Frames: world z up; ``base_link`` x forward, y left.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from safemimic.world.frames import quat_to_matrix
from safemimic.world.robot.figures import RobotFigures, load_figures

ROBOT_GROUP = 2  # geom group of every robot geom: rays of the depth camera skip it
SIDES = ("right", "left")
TOOL_OFFSET = 0.2265  # m along arm_7 z: finger start 0.076575 + pad centre 0.15 (figures)
FINGER_START = 0.076575


@dataclass(frozen=True)
class TiagoConfig:
    """Build options. Figures' values are used unless a field says otherwise."""

    arm_link_radius: float = 0.055  # capsule radius of arm links 1-5 (sized to TIAGo's ~11 cm links)
    wrist_link_radius: float = 0.045
    armature: float = 0.05  # kg m^2 reflected rotor inertia on arm joints; not in the figures (keeps
    # the figures' position gains stable at a 2 ms step, as geared motors are)
    arm_kp_scale: float = 4.0  # multiplies the figures' arm kp (deviation: with the figures' gains and
    # frictionloss the arm settles 1-2 cm off its target; x4 brings it to ~2 mm like TIAGo's real controllers)
    arm_kv_ratio: float = 0.03  # actuator damping kv = ratio * kp; not in the figures (near-critical damping)
    gripper_overdrive: float = 0.02  # m: closing command goes this far past closure so that the grip
    # force (kp * error) does not vanish on thin objects; the real gripper closes under force control.
    gripper_forcerange: float = 40.0  # N per finger; PAL gripper grasp force is tens of newtons
    finger_friction: float = 1.5
    base_kp: float = 100000.0  # N/m on base_x/base_y; not in the figures (menagerie drives wheels)
    base_kv: float = 6000.0
    base_yaw_kp: float = 20000.0  # N m / rad
    base_yaw_kv: float = 1000.0
    base_forcerange: float = 400.0  # N: a blocked base pushes with at most this force
    gravity_compensation: bool = True  # arm/torso controllers of TIAGo compensate gravity


def quat_from_axes(x: np.ndarray | list[float], y: np.ndarray | list[float]) -> list[float]:
    """Quaternion (w, x, y, z) of the frame whose x and y axes are given (z = x cross y)."""
    xa = np.asarray(x, dtype=np.float64)
    xa = xa / np.linalg.norm(xa)
    ya = np.asarray(y, dtype=np.float64)
    ya = ya - xa * (xa @ ya)
    ya = ya / np.linalg.norm(ya)
    mat = np.stack([xa, ya, np.cross(xa, ya)], axis=1)
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, mat.reshape(-1))
    return q.tolist()


def add_tiago(
    spec: mujoco.MjSpec, cfg: TiagoConfig | None = None, figures: RobotFigures | None = None
) -> None:
    """Add TIAGo++ to ``spec``'s world body at the origin. ``spec.compiler.degree`` must be False."""
    cfg = cfg or TiagoConfig()
    fig = figures or load_figures()
    if spec.compiler.degree:
        raise ValueError("set spec.compiler.degree = False before add_tiago: the figures are in radians")
    bodies: dict[str, mujoco.MjsBody] = {}
    children: dict[str, list[str]] = {}
    for b in fig.bodies:
        if b.parent is not None:
            children.setdefault(b.parent, []).append(b.name)

    def make_body(name: str, parent: mujoco.MjsBody) -> None:
        b = fig.body(name)
        body = parent.add_body(name=name, pos=list(b.pos), quat=list(b.quat))
        body.mass = b.mass
        body.ipos = list(b.ipos)
        body.inertia = list(b.diaginertia)
        body.explicitinertial = True
        if cfg.gravity_compensation and name != "base_link":
            body.gravcomp = 1.0
        for j in b.joints:
            jt = mujoco.mjtJoint.mjJNT_SLIDE if j.type == "slide" else mujoco.mjtJoint.mjJNT_HINGE
            joint = body.add_joint(name=j.name, type=jt, axis=list(j.axis), damping=j.damping)
            if j.range is not None:
                joint.range = list(j.range)
                joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            if j.name.startswith("arm_"):
                joint.frictionloss = fig.arm_joint_frictionloss
                joint.armature = cfg.armature
            if "finger" in j.name:
                joint.armature = 0.01
        bodies[name] = body
        if name.startswith("arm_") and name.endswith("_7_link"):
            side = name.split("_")[1]
            ft = body.add_body(name=f"wrist_{side}_ft_link", pos=[0, 0, 0], quat=[1, 0, 0, 0])
            ft.mass = 0.2
            ft.ipos = [0, 0, 0.03 if side == "right" else -0.03]
            ft.inertia = [2e-4, 2e-4, 2e-4]
            ft.explicitinertial = True
            if cfg.gravity_compensation:
                ft.gravcomp = 1.0
            bodies[ft.name] = ft
            for child in children.get(name, []):
                make_body(child, ft)
            return
        for child in children.get(name, []):
            make_body(child, body)

    base = spec.worldbody.add_body(name="base_link", pos=[0, 0, 0])
    bf = fig.body("base_link")
    base.mass, base.ipos, base.inertia, base.explicitinertial = (
        bf.mass,
        list(bf.ipos),
        list(bf.diaginertia),
        True,
    )
    base.add_joint(name="base_x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
    base.add_joint(name="base_y", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 1, 0])
    base.add_joint(name="base_yaw", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
    bodies["base_link"] = base
    for child in children["base_link"]:
        make_body(child, base)

    _add_geoms(spec, bodies, fig, cfg)
    _add_actuators(spec, fig, cfg)
    _add_sensors(spec, bodies, fig)
    for name1, name2 in fig.contact_excludes:
        spec.add_exclude(bodyname1=name1, bodyname2=name2)
    # Primitive shapes of neighbouring links overlap at the joints (the meshes do not): exclude each arm
    # link against the links up to two further down its chain, and the shoulder against the torso.
    for side in SIDES:
        chain = [f"arm_{side}_{i}_link" for i in range(1, 8)] + [f"wrist_{side}_ft_link"]
        chain += [f"gripper_{side}_left_finger_link", f"gripper_{side}_right_finger_link"]
        for i, link in enumerate(chain):
            for other in chain[i + 2 : i + 4]:
                spec.add_exclude(bodyname1=link, bodyname2=other)
        spec.add_exclude(bodyname1=f"arm_{side}_3_link", bodyname2="torso_lift_link")


def _geom(
    body: mujoco.MjsBody,
    name: str,
    gtype: mujoco.mjtGeom,
    *,
    size: list[float] | None = None,
    pos: list[float] | None = None,
    fromto: list[float] | None = None,
    rgba: tuple[float, float, float, float] = (0.85, 0.85, 0.85, 1.0),
    collide: bool = True,
    friction: float | None = None,
) -> mujoco.MjsGeom:
    g = body.add_geom(name=name, type=gtype)
    if size is not None:
        g.size = size + [0.0] * (3 - len(size))
    if pos is not None:
        g.pos = pos
    if fromto is not None:
        g.fromto = fromto
    g.rgba = list(rgba)
    g.group = ROBOT_GROUP
    g.mass = 0.0  # inertia comes from the figures
    g.density = 0.0
    if not collide:
        g.contype = 0
        g.conaffinity = 0
    if friction is not None:
        g.friction = [friction, 0.02, 0.002]
    return g


def _add_geoms(
    spec: mujoco.MjSpec, bodies: dict[str, mujoco.MjsBody], fig: RobotFigures, cfg: TiagoConfig
) -> None:
    G = mujoco.mjtGeom
    white, grey, dark = (0.9, 0.9, 0.9, 1.0), (0.55, 0.55, 0.58, 1.0), (0.2, 0.2, 0.22, 1.0)
    base = bodies["base_link"]
    r = fig.base_footprint_radius
    # Round base 1 cm above the floor up to 0.29 m (figures' note); planar joints: no floor contact.
    _geom(base, "base_link_collision", G.mjGEOM_CYLINDER, size=[r, 0.14], pos=[0, 0, 0.15], rgba=grey)
    _geom(
        base,
        "torso_column_collision",
        G.mjGEOM_BOX,
        size=list(fig.torso_column_half_size),
        pos=list(fig.torso_column_center),
        rgba=white,
    )
    for name, body in bodies.items():
        if name.startswith("wheel_"):
            _geom(body, f"{name}_visual", G.mjGEOM_CYLINDER, size=[0.0762, 0.02], rgba=dark, collide=False)
    torso = bodies["torso_lift_link"]
    _geom(
        torso,
        "torso_lift_link_collision",
        G.mjGEOM_BOX,
        size=[0.1, 0.13, 0.12],
        pos=[0.0, 0, -0.09],
        rgba=white,
    )
    _geom(
        bodies["head_1_link"],
        "head_1_link_collision",
        G.mjGEOM_BOX,
        size=[0.05, 0.07, 0.05],
        pos=[0, 0, 0.05],
        rgba=white,
    )
    # head_2 frame: x forward, y up, z = -left (rotated +90 deg about x from head_1).
    _geom(
        bodies["head_2_link"],
        "head_2_link_collision",
        G.mjGEOM_BOX,
        size=[0.07, 0.07, 0.12],
        pos=[0.02, 0.07, 0],
        rgba=white,
    )

    for side in SIDES:
        for i in range(1, 7):
            name = f"arm_{side}_{i}_link"
            child = f"arm_{side}_{i + 1}_link"
            p = list(fig.body(child).pos)
            radius = cfg.arm_link_radius if i <= 4 else cfg.wrist_link_radius
            if np.linalg.norm(p) < 1e-6:
                _geom(bodies[name], f"{name}_collision", G.mjGEOM_SPHERE, size=[radius], rgba=white)
            else:
                _geom(
                    bodies[name],
                    f"{name}_collision",
                    G.mjGEOM_CAPSULE,
                    size=[radius],
                    fromto=[0, 0, 0] + p,
                    rgba=white,
                )
        sgn = 1.0 if side == "right" else -1.0
        a7 = bodies[f"arm_{side}_7_link"]
        _geom(
            a7,
            f"arm_{side}_7_link_collision",
            G.mjGEOM_CYLINDER,
            size=[0.04, 0.02],
            pos=[0, 0, sgn * 0.02],
            rgba=dark,
        )
        ft = bodies[f"wrist_{side}_ft_link"]
        # Palm between the F/T sensor and the finger roots (arm_7 frame: z approach, x closing).
        _geom(
            ft,
            f"gripper_{side}_palm_collision",
            G.mjGEOM_BOX,
            size=[0.035, 0.065, 0.03],
            pos=[0, 0, sgn * 0.07],
            rgba=grey,
        )
        site = ft.add_site(name=f"wrist_{side}_ft_site", pos=[0, 0, 0])
        site.group = ROBOT_GROUP
        tool = ft.add_site(name=f"gripper_{side}_grasping_frame", pos=[0, 0, sgn * TOOL_OFFSET])
        tool.quat = [1, 0, 0, 0] if side == "right" else [0, 1, 0, 0]
        tool.group = ROBOT_GROUP
        for finger in ("left", "right"):
            fb = bodies[f"gripper_{side}_{finger}_finger_link"]
            # Finger frames (figures' quaternion): finger -y is the arm_7 approach axis (away from the
            # wrist); the slide axis of each finger points away from the centre line, so at q = 0 the
            # inner faces of the two pads meet. Pad: the last 5 cm of a 17 cm finger, 1 cm thick.
            mat = quat_to_matrix(fig.body(fb.name).quat)
            outward = 0.006 * np.asarray(fig.joint(f"gripper_{side}_{finger}_finger_joint").axis)
            along = mat.T @ np.array([0, 0, sgn])  # approach direction in the finger frame
            _geom(
                fb,
                f"gripper_{side}_{finger}_finger_collision",
                G.mjGEOM_BOX,
                size=[0.006, 0.012, 0.05],
                pos=list(outward + along * 0.07),
                rgba=dark,
            ).quat = quat_from_axes([1, 0, 0], np.cross(along, [1, 0, 0]))
            pad = _geom(
                fb,
                f"gripper_{side}_{finger}_finger_pad",
                G.mjGEOM_BOX,
                size=[0.006, 0.015, 0.025],
                pos=list(outward + along * (TOOL_OFFSET - FINGER_START)),
                rgba=(0.1, 0.1, 0.1, 1.0),
                friction=cfg.finger_friction,
            )
            pad.quat = quat_from_axes([1, 0, 0], np.cross(along, [1, 0, 0]))
            pad.condim = 4
            pad.priority = 1


def _add_actuators(spec: mujoco.MjSpec, fig: RobotFigures, cfg: TiagoConfig) -> None:
    def position(
        joint: str, kp: float, kv: float, ctrlrange: tuple[float, float] | None, forcerange: float | None
    ) -> None:
        a = spec.add_actuator(name=joint, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.set_to_position(kp=kp, kv=kv)
        if ctrlrange is not None:
            a.ctrlrange = list(ctrlrange)
            a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        else:
            a.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        if forcerange is not None:
            a.forcerange = [-forcerange, forcerange]
            a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE

    position("base_x", cfg.base_kp, cfg.base_kv, None, cfg.base_forcerange)
    position("base_y", cfg.base_kp, cfg.base_kv, None, cfg.base_forcerange)
    position("base_yaw", cfg.base_yaw_kp, cfg.base_yaw_kv, None, cfg.base_forcerange)
    for name, a in fig.actuators.items():
        if "finger" in name:
            lo, hi = a.ctrlrange or fig.finger_travel
            position(name, a.kp, 0.1 * a.kp**0.5, (lo - cfg.gripper_overdrive, hi), cfg.gripper_forcerange)
        elif name.startswith("arm_"):
            j = fig.joint(name)
            kp = a.kp * cfg.arm_kp_scale
            position(name, kp, cfg.arm_kv_ratio * kp, j.range, None)
        else:
            fr = a.forcerange[1] if a.forcerange else None
            kv = 2.0 * (a.kp * 30.0) ** 0.5 if name == "torso_lift_joint" else 0.1 * a.kp
            position(name, a.kp, kv, a.ctrlrange, fr)


def _add_sensors(spec: mujoco.MjSpec, bodies: dict[str, mujoco.MjsBody], fig: RobotFigures) -> None:
    for side in SIDES:
        for kind, stype in (
            ("force", mujoco.mjtSensor.mjSENS_FORCE),
            ("torque", mujoco.mjtSensor.mjSENS_TORQUE),
        ):
            s = spec.add_sensor(name=f"wrist_{side}_ft_{kind}", type=stype)
            s.objtype = mujoco.mjtObj.mjOBJ_SITE
            s.objname = f"wrist_{side}_ft_site"
    # Head camera (Orbbec Astra S): head_2 frame has x forward, y up; the camera looks along its -z.
    cam = bodies["head_2_link"].add_camera(name="head_camera", pos=[0.06, 0.06, 0.0])
    cam.fovy = fig.camera_fov_deg[1]
    cam.quat = quat_from_axes([0, 0, 1], [0, 1, 0])
    cam.resolution = list(fig.camera_resolution)
