"""The oracle risk: the simulator's own outcome of each candidate, read without moving the robot."""

import dataclasses

import numpy as np
import pytest

from safemimic.evaluation.oracle import OracleRisk, ShadowMismatchError
from safemimic.world.action import Action
from safemimic.world.failure_mode import NUM_FAILURE_MODES, FailureMode
from safemimic.world.robot.mujoco_robot import MujocoRobot
from safemimic.world.robot.training_sim import TrainingSim, snapshot_of
from safemimic.world.scenes import TabletopScene
from safemimic.world.scenes.tabletop import TabletopConfig


def _robot_over_table() -> MujocoRobot:
    robot = MujocoRobot(TabletopScene(), seed=0)
    robot.reset(seed=0)
    robot.act(Action.ee([0.1, 0.1, 0.0]))  # over the table, clear of it
    return robot


def test_oracle_labels_the_table_hit_and_not_the_free_motion() -> None:
    robot = _robot_over_table()
    oracle = OracleRisk(robot, TrainingSim(TabletopScene(), seed=0))
    cands = np.stack([Action.ee([0.0, 0.0, -0.1]).vector, Action.ee([0.0, 0.0, 0.05]).vector])  # (2, 10)
    r = oracle.risks(robot.observe(), cands)  # (2, K)
    assert r.shape == (2, NUM_FAILURE_MODES)
    assert r[0, int(FailureMode.ARM_COLLISION)] == 1.0
    assert not r[1].any()
    # what the oracle says is what the robot then meets
    robot.act(Action(cands[0]))
    assert FailureMode.ARM_COLLISION in robot.last_safety.events


def test_oracle_leaves_the_deployment_robot_as_it_was() -> None:
    """Scoring simulates in the shadow only: the robot's state, clock and records are untouched."""
    robot = _robot_over_table()
    oracle = OracleRisk(robot, TrainingSim(TabletopScene(), seed=0))
    before = snapshot_of(robot)
    history = len(robot.monitor.history)
    oracle.risks(robot.observe(), np.stack([Action.ee([0.0, 0.0, -0.1]).vector] * 3))
    after = snapshot_of(robot)
    for f in dataclasses.fields(before):
        x, y = getattr(before, f.name), getattr(after, f.name)
        if isinstance(x, tuple):  # the F/T filter's (buffer, sum, count)
            for u, v in zip(x, y, strict=True):
                np.testing.assert_array_equal(u, v)
        elif isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=f.name)
        else:
            assert x == y, f.name
    assert len(robot.monitor.history) == history
    assert oracle.simulated == 3


def test_oracle_refuses_a_stale_observation_and_another_world() -> None:
    robot = _robot_over_table()
    oracle = OracleRisk(robot, TrainingSim(TabletopScene(), seed=0))
    obs = robot.observe()
    robot.act(Action.ee([0.0, 0.0, 0.02]))
    with pytest.raises(ValueError, match="present state"):
        oracle.risks(obs, Action.ee([0.0, 0.0, 0.01]).vector[None])
    other = TrainingSim(TabletopScene(TabletopConfig(table_height=0.6)), seed=0)
    with pytest.raises(ShadowMismatchError, match="same scene"):
        OracleRisk(robot, other)
    from safemimic.world.robot.mujoco_robot import RobotConfig
    from safemimic.world.sensors.point_cloud import PointCloudConfig

    noisy = TrainingSim(TabletopScene(), RobotConfig(camera=PointCloudConfig(depth_noise_std=0.01)), seed=0)
    with pytest.raises(ShadowMismatchError, match="robot config"):
        OracleRisk(robot, noisy)


def test_decision_audit_counts_the_decisions_the_filter_got_wrong() -> None:
    """Call 1: the only safe candidate is filtered (a false dead end). Call 2: the lowest-risk kept
    candidate fails (a passed failure). Call 3: right on both counts."""
    from safemimic.evaluation.oracle import decision_audit

    k = NUM_FAILURE_MODES

    def rows(*qs: float) -> np.ndarray:
        r = np.zeros((len(qs), k))
        r[:, 0] = qs
        return r

    calls = [
        (rows(0.9, 0.8), rows(0.0, 1.0), "a"),
        (rows(0.1, 0.5), rows(1.0, 0.0), "a"),
        (rows(0.1, 0.9), rows(0.0, 1.0), "b"),
    ]
    out = decision_audit(calls, epsilon=0.7)
    assert out["calls"] == 3 and out["candidates"] == 6
    assert out["calls_with_a_safe_candidate"] == 3
    assert out["false_dead_ends"] == 1
    assert out["passed_failures"] == 1
    assert out["metrics"]["any"]["num_positive"] == 3
    with pytest.raises(ValueError, match="no audited calls"):
        decision_audit([])


def test_audited_risk_answers_with_the_model_and_records_the_truth() -> None:
    from safemimic.evaluation.oracle import AuditedRisk
    from safemimic.exploration.risk import ZeroRisk

    robot = _robot_over_table()
    audited = AuditedRisk(ZeroRisk(), OracleRisk(robot, TrainingSim(TabletopScene(), seed=0)), "tabletop")
    r = audited.risks(robot.observe(), Action.ee([0.0, 0.0, -0.1]).vector[None])
    assert not r.any()  # the model's answer
    ((sqf, truth, task),) = audited.calls
    assert truth[0, int(FailureMode.ARM_COLLISION)] == 1.0 and task == "tabletop"


def test_the_oracle_method_runs_a_task_trial(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """``safemimic_oracle`` runs Algorithm 1 on a task segment with no safety checkpoint; the risks it
    traces are the truth's 0 / 1."""
    from safemimic.evaluation.binding import prepare_trial
    from safemimic.evaluation.methods import run_method

    trial = prepare_trial("boxing", 101, cache=tmp_path)
    trial.goals = trial.goals[:1]  # the drive to the package: enough to exercise it, and quick
    result, trace = run_method("safemimic_oracle", trial, None, seed=101)
    assert result.method == "safemimic_oracle" and result.executed_actions > 0
    assert result.stage_success[0]
    risks = {r for e in trace.of_type("candidates") for c in e["candidates"] for r in c["risks"]}
    assert risks <= {0.0, 1.0}
