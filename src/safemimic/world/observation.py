"""What the robot perceives at one instant: point cloud and proprioception, in the robot base frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NUM_FT_BINS = 6  # paper, Appendix A: the F/T value is categorized into 6 bins for sim-to-real
ARM_DOF = 7
# Proprioception vector fed to the networks (see Observation.proprio):
#   ee position (3) + ee quaternion wxyz (4) + gripper opening (1) + F/T one-hot (6)
#   + torso and arm joint positions (8).
# The paper lists end-effector pose and F/T only; joint positions are added (deviation) because the
# joint-limit mode cannot be predicted from the end-effector pose of a redundant arm.
PROPRIO_DIM = 3 + 4 + 1 + NUM_FT_BINS + 1 + ARM_DOF


@dataclass(frozen=True)
class Observation:
    """One observation of the robot. All poses in the robot base frame (x forward, z up) unless said.

    Attributes:
        points: (N, 3) float32 point cloud of the environment (robot excluded), base frame, m.
        points_valid: number of real points before padding (N if the view was full; 0 if empty).
        ee_pose: (7,) end-effector tool point: position (3) m, quaternion wxyz (4), base frame.
        gripper_opening: distance between the finger pads, m (0 closed, ~0.09 fully open).
        wrench: (6,) wrist force (N) and torque (N m) in the sensor frame, tool weight compensated.
        ft_bin: integer in [0, 6): bin of the wrench magnitude (see sensors.force_torque).
        joint_positions: (8,) torso lift (m) then the 7 arm joints (rad) of the active arm.
        base_pose: (3,) odometry of the base in the world: x, y (m), yaw (rad).
        time: simulated seconds since reset.
        segmentation: (N,) body id of each point, standing in for an object segmenter; used only to crop
            an object's points for grasp detection (networks never see it). None on a robot without one.
        raw_points, raw_segmentation: the full-resolution cropped cloud and its labels, for grasp
            detection on small objects (FPS keeps few points on them). None if not available.
        viewpoint: (3,) camera position in the base frame, m: which side of a seen surface is hidden
            (grasp detection treats a few cm behind a seen surface as solid). None if not available.
    """

    points: np.ndarray
    points_valid: int
    ee_pose: np.ndarray
    gripper_opening: float
    wrench: np.ndarray
    ft_bin: int
    joint_positions: np.ndarray
    base_pose: np.ndarray
    time: float
    segmentation: np.ndarray | None = None  # (N,) int32 body id per point (-1 unknown); perception only
    raw_points: np.ndarray | None = None  # (P, 3) all cropped depth hits before downsampling (grasping)
    raw_segmentation: np.ndarray | None = None  # (P,) body id per raw point
    raw_geoms: np.ndarray | None = None  # (P,) geom id per raw point (parts such as handles)
    viewpoint: np.ndarray | None = None  # (3,) camera position in the base frame, m (grasp detection)

    def ft_one_hot(self) -> np.ndarray:
        """(6,) float32 one-hot of ``ft_bin``."""
        v = np.zeros(NUM_FT_BINS, dtype=np.float32)
        v[self.ft_bin] = 1.0
        return v

    def proprio(self) -> np.ndarray:
        """(PROPRIO_DIM,) float32 vector: ee pose, gripper opening, F/T one-hot, joint positions."""
        return np.concatenate(
            [
                np.asarray(self.ee_pose, dtype=np.float32),
                np.asarray([self.gripper_opening], dtype=np.float32),
                self.ft_one_hot(),
                np.asarray(self.joint_positions, dtype=np.float32),
            ]
        )
