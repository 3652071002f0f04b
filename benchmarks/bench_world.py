"""World speed: physics with detectors vs raw mj_step, actions/s, point cloud and IK latency.

Run: ``.venv/bin/python benchmarks/bench_world.py`` (one process, one core). Prints ``name: value`` lines.
Targets (issue 2): one 0.5 s action >= 10x faster than real time; point cloud <= 3 ms.
"""

from __future__ import annotations

import os
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import mink  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from safemimic.world.action import Action  # noqa: E402
from safemimic.world.control.ik import ArmIK  # noqa: E402
from safemimic.world.robot.mujoco_robot import HOME_RIGHT, MujocoRobot  # noqa: E402
from safemimic.world.scenes import TabletopScene  # noqa: E402


def main() -> None:
    robot = MujocoRobot(TabletopScene())
    robot.reset(seed=0)
    m, d = robot.model, robot.data
    n = 3000
    t = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
    raw = n / (time.perf_counter() - t)
    robot.reset(seed=0)
    t = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
        robot.monitor.step(d)
    world = n / (time.perf_counter() - t)
    print(f"raw_mj_step_per_s: {raw:.0f}")
    print(f"world_step_with_detectors_per_s: {world:.0f}")

    robot.reset(seed=0)
    actions = [
        Action.ee([0.05, 0.03, 0.0]),
        Action.ee([-0.05, -0.03, 0.0]),
        Action.ee([0.0, 0.0, 0.1]),
        Action.ee([0.0, 0.0, -0.1]),
    ]
    times, sim = [], []
    for k in range(40):
        a = actions[k % len(actions)]
        t = time.perf_counter()
        out = robot.act(a)
        times.append(time.perf_counter() - t)
        sim.append(out.duration)
    med = statistics.median(times)
    print(f"arm_action_sim_s: {statistics.median(sim):.3f}")
    print(f"arm_action_wall_ms_median: {med * 1e3:.1f}")
    print(f"arm_actions_per_s: {1.0 / med:.1f}")
    print(f"arm_action_real_time_factor: {statistics.median(sim) / med:.1f}")

    btimes, bsim = [], []
    for k in range(10):
        a = Action.base(0.2 if k % 2 == 0 else -0.2)
        t = time.perf_counter()
        out = robot.act(a)
        btimes.append(time.perf_counter() - t)
        bsim.append(out.duration)
    print(f"base_action_real_time_factor: {statistics.median(bsim) / statistics.median(btimes):.1f}")

    pc = []
    for _ in range(100):
        t = time.perf_counter()
        robot.observe()
        pc.append(time.perf_counter() - t)
    print(f"observe_ms_median (cloud 64x48 rays -> FPS 1024 + proprio): {statistics.median(pc) * 1e3:.2f}")

    ik = ArmIK()
    q0 = np.asarray(HOME_RIGHT)
    start = ik.forward(q0)
    rng = np.random.default_rng(0)
    it = []
    for _ in range(100):
        tgt = mink.SE3.from_rotation_and_translation(
            start.rotation(), start.translation() + rng.uniform(-0.03, 0.03, 3)
        )
        t = time.perf_counter()
        ik.solve(tgt, q0)
        it.append(time.perf_counter() - t)
    print(f"ik_solve_ms_median (3 cm waypoint): {statistics.median(it) * 1e3:.2f}")

    # The kinematic check plans each arm candidate's joint path (the explorer's 8 per decision).
    robot.reset(seed=0)
    pt = []
    for _ in range(100):
        a = Action.ee(rng.uniform(-0.05, 0.05, 3), rng.uniform(-0.1, 0.1, 3))
        t = time.perf_counter()
        robot.plan_motion(a)
        pt.append(time.perf_counter() - t)
    print(f"plan_motion_ms_median (kinematic check, one arm candidate): {statistics.median(pt) * 1e3:.2f}")


if __name__ == "__main__":
    main()
