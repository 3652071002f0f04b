"""IL (BC-RNN) baselines: model shapes, pair selection, training, checkpoints and the rollout."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from safemimic.evaluation.il import (
    ILCheckpointError,
    ILDataConfig,
    ILDataError,
    ILRunConfig,
    ILTrainConfig,
    checkpoint_path,
    il_segment_type,
    load_policies,
    load_policy,
    main,
    run_il,
    select_pairs,
    train_il,
)
from safemimic.evaluation.il_model import (
    BCRNN,
    ILConfigError,
    ILModelConfig,
    decode_action,
    sample_points,
)
from safemimic.evaluation.monitor import HumanMonitor
from safemimic.exploration.explorer import MANIPULATION, NAVIGATION, SegmentGoal
from safemimic.exploration.success import PredicateSuccess
from safemimic.exploration.trace import Trace
from safemimic.safety.dataset import Episode, SafetyDataset, SafetyDatasetWriter
from safemimic.world.action import Action
from safemimic.world.failure_mode import NUM_FAILURE_MODES, FailureMode
from safemimic.world.failures.monitor import ActionSafety, FailureEvent
from safemimic.world.observation import Observation

N = 32  # points per cloud
BRANCHES = 3
OPEN, HOLD = 0.09, 0.04  # gripper openings: open, closed on an object

TINY = ILModelConfig(
    num_points=16,
    point_mlp=(16, 16),
    proprio_mlp=(16,),
    rnn_hidden=16,
    rnn_layers=1,
    history=3,
    head_mlp=(16,),
)


@pytest.fixture(autouse=True)
def one_thread() -> Iterator[None]:
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


def nominal_action(proprio: np.ndarray) -> np.ndarray:
    """The synthetic expert: push the end effector 5 cm forward (+x) per step (learnable from 16 pairs)."""
    a = np.zeros(10, dtype=np.float32)
    a[0] = 0.05
    return a


def make_episode(
    seed: int, family: str, goal: bool, states: int = 7, holding: Sequence[int] = (2, 3, 4, 5)
) -> Episode:
    """``states`` states x BRANCHES pairs; branch 0 is the expert, branch 1 is unsafe, branch 2 random.
    The gripper is closed on an object at the states in ``holding`` and open at the others."""
    rng = np.random.default_rng(seed)
    t = states * BRANCHES
    points = np.zeros((t, N, 3), dtype=np.float16)
    proprio = np.zeros((t, 22), dtype=np.float32)
    action = np.zeros((t, 10), dtype=np.float32)
    labels = np.zeros((t, NUM_FAILURE_MODES), dtype=np.uint8)
    step = np.repeat(np.arange(states), BRANCHES).astype(np.int32)
    ee = rng.uniform([0.3, -0.3, 0.6], [0.5, 0.3, 1.0]).astype(np.float32)
    for s in range(states):
        cloud = rng.uniform(-1, 1, size=(N, 3)).astype(np.float16)
        p = np.zeros(22, dtype=np.float32)
        p[:3], p[3] = ee, 1.0
        p[7] = HOLD if s in holding else OPEN
        p[8] = 1.0
        for b in range(BRANCHES):
            r = s * BRANCHES + b
            points[r], proprio[r] = cloud, p
            if b == 0:
                action[r] = nominal_action(p)
            else:
                action[r, :3] = rng.uniform(-0.1, 0.1, 3)
            labels[r, FailureMode.ARM_COLLISION] = 1 if b == 1 else 0
        ee = ee + action[s * BRANCHES, :3]
    return Episode(
        seed=seed,
        scene_family=family,
        scene_params={"kind": "drawer"},
        goal_reached=goal,
        points=points,
        proprio=proprio,
        action=action,
        labels=labels,
        step=step,
    )


@pytest.fixture(scope="module")
def il_h5(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """8 pick_place + 4 articulated + 2 navigation episodes; half of each family reached its goal."""
    path = tmp_path_factory.mktemp("il") / "safety.h5"
    with SafetyDatasetWriter(path, num_points=N) as w:
        seed = 0
        for family, count in (("pick_place", 8), ("articulated", 4), ("navigation", 2)):
            for i in range(count):
                w.write_episode(make_episode(seed, family, goal=i % 2 == 0))
                seed += 1
    return path


def fast(**kw: Any) -> ILTrainConfig:
    return ILTrainConfig(**{"model": TINY, "epochs": 3, "batch_size": 16, "threads": 1, **kw})


# -- model -------------------------------------------------------------------------------------------


def test_model_shapes_and_masking() -> None:
    torch.manual_seed(0)
    m = BCRNN(TINY)
    pts = torch.randn(4, 3, 16, 3)
    mask = torch.ones(4, 3, 16, dtype=torch.bool)
    mask[1, :, 5:] = False
    mask[2] = False  # empty clouds encode to zeros, not NaN
    motion, logits = m(pts, mask, torch.randn(4, 3, 22))
    assert motion.shape == (4, 9) and logits.shape == (4, 3)
    assert torch.isfinite(motion).all() and torch.isfinite(logits).all()
    # masked points do not matter
    pts2 = pts.clone()
    pts2[1, :, 5:] = 100.0
    motion2, _ = m(pts2, mask, torch.zeros(4, 3, 22))
    motion1, _ = m(pts, mask, torch.zeros(4, 3, 22))
    assert torch.allclose(motion1[1], motion2[1])
    lstm = BCRNN(ILModelConfig.from_dict({**TINY.to_dict(), "rnn_type": "lstm"}))
    assert lstm(pts, mask, torch.randn(4, 3, 22))[0].shape == (4, 9)


def test_config_validation_and_roundtrip() -> None:
    with pytest.raises(ILConfigError, match="rnn_type"):
        ILModelConfig(rnn_type="transformer")
    assert ILModelConfig.from_dict(TINY.to_dict()) == TINY
    with pytest.raises(ILConfigError, match="unknown keys"):
        ILModelConfig.from_dict({**TINY.to_dict(), "gmm_modes": 5})
    with pytest.raises(ILConfigError, match="branches"):
        ILDataConfig(branches="some")


def test_sample_points_stays_in_valid_prefix() -> None:
    pts = torch.arange(10, dtype=torch.float32)[:, None].repeat(1, 3)[None]  # (1, 10, 3)
    out, mask = sample_points(pts, torch.tensor([4]), 50, torch.Generator().manual_seed(0))
    assert out.shape == (1, 50, 3) and bool(mask.all())
    assert float(out.max()) <= 3.0
    _, empty = sample_points(pts, torch.tensor([0]), 5)
    assert not bool(empty.any())


def test_decode_action_is_valid() -> None:
    a = decode_action(np.full(9, 5.0), np.array([3.0, 0.0, 0.0]))  # far outside the limits: clipped
    a.validate()
    assert not a.is_gripper and float(np.linalg.norm(a.ee_translation)) <= 0.15
    opened = decode_action(np.ones(9), np.array([0.0, 2.0, 0.0]))
    assert np.array_equal(opened.vector, Action.open_gripper().vector)  # no motion with a gripper command
    assert decode_action(np.ones(9), np.array([0.0, 0.0, 2.0])).gripper_command == -1.0


# -- selection ---------------------------------------------------------------------------------------


def test_selection_all_safe_vs_successful(il_h5: Path) -> None:
    ds = SafetyDataset(il_h5)
    # all_safe: every branch with all-zero labels, in the holding phase of pick_place episodes
    safe = select_pairs(ds, "all_safe", "place", history=3)
    assert safe.stats["branches"] == "all"
    assert set(ds.scene_family[ds.episode[safe.rows]]) == {"pick_place"}
    assert np.all(ds.labels[safe.rows].sum(axis=1) == 0)
    assert np.all(ds.proprio[safe.rows, 7] == pytest.approx(HOLD))
    assert len(safe.rows) == 8 * 4 * 2  # 8 episodes x 4 holding states x 2 safe branches
    # successful: only episodes that reached their goal, nominal (first) branch only
    succ = select_pairs(ds, "successful", "place", history=3)
    assert succ.stats["branches"] == "nominal"
    assert np.all(ds.goal_reached[ds.episode[succ.rows]])
    assert len(succ.rows) == 4 * 4
    assert np.allclose(ds.step[succ.rows] % 1, 0) and np.all(ds.labels[succ.rows].sum(axis=1) == 0)
    # successful + all branches keeps the unsafe branches of successful episodes
    succ_all = select_pairs(ds, "successful", "place", 3, ILDataConfig(branches="all"))
    assert len(succ_all.rows) == 4 * 4 * 3 and ds.labels[succ_all.rows].any()
    # history: (S, T) rows of states of the same episode, within the phase, ending at the target's state
    h = safe.history
    assert h.shape == (len(safe.rows), 3)
    assert np.all(ds.episode[h] == ds.episode[safe.rows][:, None])
    assert np.all(ds.step[h[:, -1]] == ds.step[safe.rows])
    assert np.all(ds.step[h] >= 2) and np.all(np.diff(ds.step[h], axis=1) >= 0)
    # open / close use the articulated episodes; the whole episode with phase="episode"
    opened = select_pairs(ds, "all_safe", "open", 3, ILDataConfig(phase="episode"))
    assert set(ds.scene_family[ds.episode[opened.rows]]) == {"articulated"}
    assert len(opened.rows) == 4 * 7 * 2


def test_holding_phase_is_the_first_run(tmp_path: Path) -> None:
    """After a release (or a drop) the phase ends: a second grasp later is not part of it."""
    path = tmp_path / "regrasp.h5"
    with SafetyDatasetWriter(path, num_points=N) as w:
        w.write_episode(make_episode(1, "pick_place", goal=True, holding=(1, 2, 5, 6)))
    ds = SafetyDataset(path)
    sel = select_pairs(ds, "all_safe", "place", history=4)
    assert sorted(set(ds.step[sel.rows].tolist())) == [1, 2]
    assert np.all(ds.step[sel.history] >= 1)


def test_selection_empty_says_why(tmp_path: Path) -> None:
    path = tmp_path / "nav.h5"
    with SafetyDatasetWriter(path, num_points=N) as w:
        w.write_episode(make_episode(1, "pick_place", goal=False))
    with pytest.raises(ILDataError, match="goal_reached"):
        select_pairs(SafetyDataset(path), "successful", "place", 3)
    with pytest.raises(ILDataError, match="articulated"):
        select_pairs(SafetyDataset(path), "all_safe", "open", 3)


# -- training and checkpoints --------------------------------------------------------------------------


def test_train_loss_decreases_and_checkpoint_roundtrip(il_h5: Path, tmp_path: Path) -> None:
    cfg = fast(epochs=25, lr=3e-3)
    path = train_il(il_h5, "successful", "place", tmp_path, cfg)
    assert path == checkpoint_path(tmp_path, "successful", "place") and path.is_file()
    ck = torch.load(path, map_location="cpu", weights_only=True)
    losses = ck["loss_history"]
    assert len(losses) == 25 and losses[-1] < 0.5 * losses[0]
    assert ck["model_config"] == TINY.to_dict() and ck["selection"]["selected"] == 16
    policy = load_policy(path, "successful", "place")
    assert policy.model.config == TINY
    obs = observation(np.array([0.4, 0.1, 0.7]), HOLD)
    a = policy.act(obs)
    a.validate()
    # the expert pushes forward: so does the trained policy
    assert a.ee_translation[0] > 0.03 and abs(a.ee_translation[1]) < 0.02
    # the same seed gives the same policy
    again = train_il(il_h5, "successful", "place", tmp_path / "again", cfg)
    ck2 = torch.load(again, map_location="cpu", weights_only=True)
    assert ck2["loss_history"] == losses


def test_checkpoint_errors(il_h5: Path, tmp_path: Path) -> None:
    with pytest.raises(ILCheckpointError, match=r"python -m safemimic.evaluation.il train"):
        load_policies(tmp_path / "none", "all_safe", ["place", "open"])
    path = train_il(il_h5, "all_safe", "open", tmp_path, fast(epochs=1))
    with pytest.raises(ILCheckpointError, match="all_safe/open policy but successful/open"):
        load_policy(path, "successful", "open")
    ck = torch.load(path, map_location="cpu", weights_only=True)
    ck["model_config"]["rnn_hidden"] = 32
    bad = tmp_path / "bad.pt"
    torch.save(ck, bad)
    with pytest.raises(ILCheckpointError, match="do not match the stored model config"):
        load_policy(bad)
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ILCheckpointError, match="not a readable IL checkpoint"):
        load_policy(tmp_path / "junk.pt")


def test_cli_dry_run_and_train(il_h5: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["train", "--data", str(il_h5), "--out", str(tmp_path), "--dry-run", "--history", "3"]) == 0
    out = capsys.readouterr().out
    assert "all_safe/place" in out and "successful/close" in out
    rc = main(
        [
            "train",
            "--data",
            str(il_h5),
            "--out",
            str(tmp_path),
            "--kinds",
            "all_safe",
            "--segments",
            "close",
            "--epochs",
            "1",
            "--history",
            "2",
            "--num-points",
            "8",
            "--threads",
            "1",
            "--quiet",
        ]
    )
    assert rc == 0 and checkpoint_path(tmp_path, "all_safe", "close").is_file()


# -- rollout on a fake trial --------------------------------------------------------------------------


def observation(ee: np.ndarray, opening: float) -> Observation:
    rng = np.random.default_rng(0)
    return Observation(
        points=rng.uniform(-1, 1, size=(N, 3)).astype(np.float32),
        points_valid=N,
        ee_pose=np.array([*ee, 1.0, 0.0, 0.0, 0.0]),
        gripper_opening=opening,
        wrench=np.zeros(6),
        ft_bin=0,
        joint_positions=np.zeros(8),
        base_pose=np.zeros(3),
        time=0.0,
    )


@dataclass
class StubRobot:
    """A point end effector: arm actions move it, base actions move the base; an arm step past z = 1.2 m
    is an arm collision."""

    ee: np.ndarray = field(default_factory=lambda: np.array([0.4, 0.0, 0.7]))
    base: np.ndarray = field(default_factory=lambda: np.zeros(3))
    opening: float = HOLD
    last_safety: ActionSafety = field(default_factory=ActionSafety)
    acts: list[Action] = field(default_factory=list)
    time_in_actions: float = 0.0

    def observe(self) -> Observation:
        return observation(self.ee, self.opening)

    def act(self, action: Action) -> None:
        action.validate()
        self.acts.append(action)
        self.ee = self.ee + action.ee_translation
        self.base = self.base + action.base_twist
        events = {}
        if self.ee[2] > 1.2:
            events[FailureMode.ARM_COLLISION] = FailureEvent(FailureMode.ARM_COLLISION, "above shelf", 0.0)
        self.last_safety = ActionSafety(events)

    def ee_pose(self) -> np.ndarray:
        return np.array([*self.ee, 1.0, 0.0, 0.0, 0.0])


@dataclass
class FakeTrial:
    robot: StubRobot
    goals: list[SegmentGoal]
    success: PredicateSuccess


def fake_trial() -> FakeTrial:
    robot = StubRobot()
    goals = [
        SegmentGoal("0:navigate_to(shelf)", NAVIGATION, (Action.base(0.3), Action.base(0.3))),
        SegmentGoal("1:place(item, shelf)", MANIPULATION, (Action.ee([0.05, 0, 0]),)),
        SegmentGoal("2:close(drawer)", MANIPULATION),
    ]
    success = PredicateSuccess(
        {
            "0:navigate_to(shelf)": lambda: bool(robot.base[0] > 0.5),
            "1:place(item, shelf)": lambda: bool(robot.ee[0] > 0.55),
            "2:close(drawer)": lambda: False,
        }
    )
    return FakeTrial(robot, goals, success)


def test_il_segment_types() -> None:
    goals = fake_trial().goals
    assert [il_segment_type(g) for g in goals] == [None, "place", "close"]
    assert il_segment_type(SegmentGoal("3:pick(item)", MANIPULATION)) is None
    assert il_segment_type(SegmentGoal("4:wipe(board, eraser)", MANIPULATION)) is None


def test_run_il_missing_checkpoint(tmp_path: Path) -> None:
    trial = fake_trial()
    missing = r"il_all_safe_place\.pt, il_all_safe_close\.pt.*train --data"
    with pytest.raises(ILCheckpointError, match=missing):
        run_il("il_all_safe", trial, HumanMonitor(trial.robot), Trace(), 0, ckpt_dir=tmp_path)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="il_successful"):
        run_il("safemimic", trial, HumanMonitor(trial.robot), Trace(), 0)  # type: ignore[arg-type]


def test_run_il_fake_trial(il_h5: Path, tmp_path: Path) -> None:
    cfg = fast(epochs=25, lr=3e-3)
    train_il(il_h5, "successful", "place", tmp_path, cfg)
    train_il(il_h5, "successful", "close", tmp_path, fast(epochs=1, data=ILDataConfig(phase="episode")))
    trial = fake_trial()
    monitor = HumanMonitor(trial.robot)  # type: ignore[arg-type]
    trace = Trace()
    res, interventions = run_il(
        "il_successful",
        trial,
        monitor,
        trace,
        seed=0,
        ckpt_dir=tmp_path,
        config=ILRunConfig(horizon=8, threads=1),
    )
    assert [o.name for o in res.segments] == [g.name for g in trial.goals]
    nav, place, close = res.segments
    assert nav.success and nav.actions >= 2  # given: the explorer drove the base
    assert place.success and 1 <= place.actions <= 8
    assert not close.success and close.actions == 8  # the horizon
    assert res.stage_success == [True, True, False] and not res.success
    assert "close" in res.stopped
    assert monitor.executed == place.actions + close.actions  # given actions are not counted
    assert interventions == monitor.unsafe
    assert trace.meta["il_segments"] == [1, 2] and trace.meta["il_given_segments"] == [0]
    il_events = [e for e in trace.of_type("execute") if e.get("il")]
    assert len(il_events) == place.actions + close.actions
    assert all(e["segment"] == 0 for e in trace.of_type("execute") if e.get("given"))
    # deterministic given the seed
    trial2 = fake_trial()
    res2, _ = run_il(
        "il_successful",
        trial2,
        HumanMonitor(trial2.robot),
        Trace(),
        seed=0,  # type: ignore[arg-type]
        ckpt_dir=tmp_path,
        config=ILRunConfig(horizon=8, threads=1),
    )
    assert [a.vector.tolist() for a in trial2.robot.acts] == [a.vector.tolist() for a in trial.robot.acts]


def test_run_il_counts_interventions_and_resets(il_h5: Path, tmp_path: Path) -> None:
    train_il(il_h5, "all_safe", "place", tmp_path, fast(epochs=10))
    robot = StubRobot(ee=np.array([0.4, 0.0, 1.25]))  # every arm step starts above the shelf: unsafe
    goal = SegmentGoal("0:place(item, shelf)", MANIPULATION)
    trial = FakeTrial(robot, [goal], PredicateSuccess({goal.name: lambda: False}))
    monitor = HumanMonitor(robot)  # type: ignore[arg-type]
    res, interventions = run_il(
        "il_all_safe", trial, monitor, Trace(), 0, ckpt_dir=tmp_path, config=ILRunConfig(horizon=3, threads=1)
    )
    assert res.segments[0].actions == 3 and monitor.executed == 3
    # every arm action from z = 1.25 m ends above 1.2 m: unsafe, counted, and reset by its inverse
    assert interventions == monitor.unsafe == 3 and monitor.by_mode == {"arm_collision": 3}
    policy_acts, resets = robot.acts[0::2], robot.acts[1::2]
    assert len(robot.acts) == 6 and all(not a.is_gripper for a in policy_acts)
    assert all(np.allclose(r.vector, -a.vector) for a, r in zip(policy_acts, resets, strict=True))
    assert np.allclose(robot.ee, [0.4, 0.0, 1.25])
