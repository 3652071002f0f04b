"""``safemimic info``: the robot's joints and ranges, its sensors and the failure modes."""

from __future__ import annotations

import argparse
import json

HELP = "Print the robot's joints (name, range), sensors and the failure modes."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="machine-readable output")


def collect_info() -> dict[str, object]:
    import mujoco

    from safemimic.world.failure_mode import FailureMode
    from safemimic.world.model import build_world
    from safemimic.world.robot.figures import load_figures
    from safemimic.world.sensors.force_torque import ForceTorqueConfig
    from safemimic.world.sensors.point_cloud import PointCloudConfig

    m = build_world(None).model
    fig = load_figures()
    joints = []
    for i in range(m.njnt):
        jt = m.jnt_type[i]
        kind = {mujoco.mjtJoint.mjJNT_HINGE: "hinge", mujoco.mjtJoint.mjJNT_SLIDE: "slide"}.get(
            mujoco.mjtJoint(jt), "other"
        )
        rng = m.jnt_range[i].tolist() if m.jnt_limited[i] else None
        joints.append({"name": m.joint(i).name, "type": kind, "range": rng})
    pc, ft = PointCloudConfig(), ForceTorqueConfig()
    return {
        "robot": "PAL TIAGo++ (primitive collision shapes, figures from the MuJoCo Menagerie model)",
        "joints": joints,
        "sensors": {
            "head_camera": {
                "model": "Orbbec Astra S",
                "fov_deg": list(fig.camera_fov_deg),
                "depth_range_m": list(fig.camera_depth_range),
                "rays": [pc.width, pc.height],
                "points": pc.num_points,
                "frame": "base_link",
            },
            "wrist_force_torque": {
                "model": "ATI Mini45",
                "force_limit_N": ft.force_limit,
                "torque_limit_Nm": ft.torque_limit,
                "bins": 6,
                "sensing_range": {
                    "force_xy_N": fig.ft_range_force[0],
                    "force_z_N": fig.ft_range_force[1],
                    "torque_Nm": fig.ft_range_torque,
                },
            },
            "proprioception": ["ee_pose (7, base frame)", "gripper_opening", "joint_positions (torso + arm)"],
        },
        "failure_modes": [fm.slug for fm in FailureMode],
    }


def run(args: argparse.Namespace) -> int:
    info = collect_info()
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(info["robot"])
    print("joints:")
    for j in info["joints"]:  # type: ignore[attr-defined]
        print(f"  {j['name']:36s} {j['type']:6s} {j['range']}")
    print("sensors:", ", ".join(info["sensors"]))  # type: ignore[arg-type]
    print("failure modes:", ", ".join(info["failure_modes"]))  # type: ignore[arg-type]
    return 0
