"""Safety-data collection in the domain-randomized training scenes (paper Sec. III-B, Appendix A).

One *episode* = one randomized scene (family, geometry, physics, depth noise all drawn from the
episode seed) and a scripted, noise-corrupted rollout of the family's generic sequence. At every state
of the rollout, several candidate actions are executed from a snapshot of the simulator
(:meth:`TrainingSim.snapshot` / ``restore``) and each is labelled per failure mode over the whole
transition (``last_safety.labels()``); the rollout then continues along one of them. Every branch is a
labelled (state, action) pair of the dataset; ``step`` is the index of the state the pair starts from.

Determinism: episode ``e`` of a collection with seed ``s`` has seed :func:`episode_seed` ``(s, e)`` and
family ``families[e % len(families)]``; it depends on nothing else, and episodes are written in the order
of ``e``. So the file does not depend on the number of workers, on completion order, or on how many
times the collection was interrupted and resumed (episodes already in the file are skipped; the writer
commits whole episodes only).

Task-scene transitions (:func:`collect_task_transitions`) are recorded in evaluation scenes with the
deployment robot (no restore) for evaluation only; this module never imports ``safemimic.tasks``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import h5py
import numpy as np

from safemimic.safety.planner import (
    PlannerConfig,
    PlanStep,
    clip_action,
    explore_action,
    make_planner,
    random_action,
    sample_branches,
)
from safemimic.safety.training_scenes import FAMILIES, CarryScene, SensorRandomization, make_scene
from safemimic.world.action import Action
from safemimic.world.failure_mode import NUM_FAILURE_MODES, FailureMode
from safemimic.world.robot.mujoco_robot import HOME_RIGHT, MujocoRobot, RobotConfig
from safemimic.world.robot.training_sim import SimSnapshot, TrainingSim
from safemimic.world.scenes.scene import Scene
from safemimic.world.sensors.point_cloud import PointCloudConfig

if TYPE_CHECKING:  # the dataset module imports torch: workers only build plain arrays
    from safemimic.safety.dataset import Episode

DEFAULT_PAIRS = 43_200  # paper, Fig. "Simulation training domains": 43200 state-action pairs
# Written to every file as ``collector_revision``; a resume across revisions is refused. 2: a restored
# branch state keeps the wrist F/T reading, its filter and the solver warm start (2026-12-13; 1 had the
# last sibling's F/T reading). 3: the articulated family holds its handles with the wrist admittance
# (``MujocoRobot.set_compliance``), as the explorer does (2026-12-13). 4: a carry set-up that rests in a
# failure is redone with another posture, the episode given up after three, and a navigation episode
# whose start rests in a failure is given up (2026-12-13; before, a quarter of the carry set-ups and
# 5 of 40 navigation starts had a gripper or the object in the furniture). 5: a share of the carry
# episodes (``CarryConfig.empty_hand``, 0.3) drives with the hand empty in the sampled posture
# (2026-12-13, twelfth session). 6: the articulated family has bottom-hinged flaps (an oven's door) beside
# drawers and side-hinged doors (thirteenth session).
COLLECTOR_REVISION = 6
DEFAULT_FAMILIES: tuple[str, ...] = tuple(FAMILIES)


@dataclass(frozen=True)
class CollectConfig:
    """Episode settings. ``max_states`` bounds the states visited per episode (each gives 3-5 pairs, plus
    ``planner.careful_pulls`` in a held-handle state)."""

    planner: PlannerConfig = field(default_factory=PlannerConfig)
    sensor: SensorRandomization = field(default_factory=SensorRandomization)
    max_states: Mapping[str, int] = field(
        default_factory=lambda: {"articulated": 16, "pick_place": 18, "navigation": 12, "carry": 12}
    )
    max_setup_moves: int = 6  # unrecorded joint-space moves per episode (pre-grasps, recoveries)
    continue_unsafe: float = 0.15  # probability to continue along an unsafe branch (visit contact states)
    recover_margin: float = 0.06  # rad (m for the torso / 5): closer to a joint limit triggers a recovery


def episode_seed(seed: int, episode: int) -> int:
    """Seed of episode ``episode`` of a collection seeded ``seed``: a stable 63-bit hash of both."""
    if episode < 0:
        raise ValueError(f"episode index must be >= 0, got {episode}")
    digest = hashlib.blake2b(f"safemimic-collect:{int(seed)}:{int(episode)}".encode(), digest_size=8).digest()
    return int.from_bytes(digest, "big") >> 1


def episode_family(families: Sequence[str], episode: int) -> str:
    """Family of episode ``episode``: round robin over ``families`` (balanced at every prefix)."""
    return families[episode % len(families)]


def _spawn(seed: int, n: int) -> list[int]:
    return [
        int(s.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))
        for s in np.random.SeedSequence(seed).spawn(n)
    ]


@dataclass
class PairRecorder:
    """Accumulates the labelled (s, a) pairs of one episode (the collector's and the task-scene
    transitions' recorder)."""

    points: list[np.ndarray] = field(default_factory=list)
    valid: list[int] = field(default_factory=list)
    proprio: list[np.ndarray] = field(default_factory=list)
    action: list[np.ndarray] = field(default_factory=list)
    labels: list[np.ndarray] = field(default_factory=list)
    step: list[int] = field(default_factory=list)

    def add(
        self,
        points: np.ndarray,
        valid: int,
        proprio: np.ndarray,
        action: Action,
        labels: np.ndarray,
        step: int,
    ) -> None:
        self.points.append(points)
        self.valid.append(valid)
        self.proprio.append(proprio)
        self.action.append(action.vector.astype(np.float32))
        self.labels.append(labels.astype(np.uint8))
        self.step.append(step)

    def episode(
        self, seed: int, family: str, params: Mapping[str, Any], goal: bool, num_points: int
    ) -> dict[str, Any]:
        """The keyword arguments of a :class:`~safemimic.safety.dataset.Episode` (plain, picklable)."""
        n = len(self.action)
        return dict(
            seed=seed,
            scene_family=family,
            scene_params=dict(params),
            goal_reached=goal,
            points=np.stack(self.points).astype(np.float16)
            if n
            else np.zeros((0, num_points, 3), np.float16),
            proprio=np.stack(self.proprio) if n else np.zeros((0, 22), np.float32),
            action=np.stack(self.action) if n else np.zeros((0, 10), np.float32),
            labels=np.stack(self.labels) if n else np.zeros((0, NUM_FAILURE_MODES), np.uint8),
            points_valid=np.asarray(self.valid, dtype=np.int32),
            step=np.asarray(self.step, dtype=np.int32),
        )


def robot_config(depth_noise_std: float, home_torso: float) -> RobotConfig:
    """The deployment robot's config with this episode's depth noise and start torso height."""
    return RobotConfig(
        camera=PointCloudConfig(depth_noise_std=depth_noise_std), home=(home_torso, *HOME_RIGHT[1:])
    )


def _continuation(k: int, safe: list[bool], rng: np.random.Generator, config: CollectConfig) -> int:
    """Which branch the episode continues along: the sampled one ``k`` if it was safe (or, rarely,
    even if not), else a random safe branch; the sampled one if none was safe."""
    if safe[k] or rng.random() < config.continue_unsafe:
        return k
    ok = [i for i, s in enumerate(safe) if s]
    return int(ok[int(rng.integers(len(ok)))]) if ok else k


def _inner_ranges(sim: TrainingSim, margin: float) -> tuple[np.ndarray, np.ndarray]:
    r = sim.monitor.joint_ranges
    m = np.where(sim.monitor.joint_is_slide, margin / 5, margin)
    return r[:, 0] + m, r[:, 1] - m


def _near_joint_limit(sim: TrainingSim, margin: float) -> bool:
    q = sim.data.qpos[sim.monitor.joint_qpos_ids]
    lo, hi = _inner_ranges(sim, margin)
    return bool(np.any(q < lo) or np.any(q > hi))


def run_episode(family: str, seed: int, config: CollectConfig | None = None) -> Episode:
    """Collect one episode of ``family`` from ``seed`` (deterministic). See the module docstring."""
    from safemimic.safety.dataset import Episode

    return Episode(**episode_arrays(family, seed, config))


def episode_arrays(family: str, seed: int, config: CollectConfig | None = None) -> dict[str, Any]:
    """:func:`run_episode` as the keyword arguments of an ``Episode`` (what Ray workers return: they
    need not import the dataset module and torch)."""
    config = config or CollectConfig()
    if family not in FAMILIES:
        raise ValueError(f"unknown scene family {family!r}; choose from {sorted(FAMILIES)}")
    if family not in config.max_states:
        raise ValueError(f"CollectConfig.max_states has no entry for the {family!r} family; add one")
    scene_seed, sensor_seed, plan_seed, obs_seed = _spawn(seed, 4)
    sensor = config.sensor.sample(np.random.default_rng(sensor_seed))
    scene = make_scene(family)
    if isinstance(scene, CarryScene) and scene.carry_config.setup_attempts > config.max_setup_moves:
        raise ValueError(
            f"CarryConfig.setup_attempts ({scene.carry_config.setup_attempts}) exceeds "
            f"CollectConfig.max_setup_moves "
            f"({config.max_setup_moves}): a set-up posture would become a recorded random action"
        )
    sim = TrainingSim(scene, robot_config(sensor["depth_noise_std"], 0.25), seed=scene_seed)
    # The start torso height is drawn by the scene's build; the home posture is read at reset.
    sim.config = robot_config(sensor["depth_noise_std"], scene.home_torso)
    sim.reset(obs_seed)
    sim.set_compliance(family == "articulated")  # as the explorer does once it holds a handle
    rng = np.random.default_rng(plan_seed)
    planner = make_planner(scene, sim, rng, config.planner)
    rec = PairRecorder()
    goal = False
    setup_moves = 0
    phases: dict[str, int] = {}
    state = 0
    while state < config.max_states[family]:
        step: PlanStep | None = planner.next_step()
        if step is None:
            break
        phases[step.phase] = phases.get(step.phase, 0) + 1
        if step.joints is not None:
            if setup_moves < config.max_setup_moves:
                setup_moves += 1
                sim.move_joints(step.joints)
                goal = goal or scene.goal_reached(sim.model, sim.data, sim.holding)
                continue
            step = PlanStep(action=random_action(rng, family), phase="random")
        assert step.action is not None
        obs = sim.observe()
        proprio = obs.proprio()
        snap = sim.snapshot()
        cands, k = sample_branches(step.action, rng, config.planner, family)
        cands = [*cands, *step.extra]
        after: list[SimSnapshot] = []
        safe: list[bool] = []
        for a in cands:
            sim.restore(snap)
            sim.act(a)
            labels = sim.last_safety.labels()
            rec.add(obs.points, obs.points_valid, proprio, a, labels, state)
            after.append(sim.snapshot())
            safe.append(not labels.any())
        k = _continuation(k, safe, rng, config)
        sim.restore(after[k])
        if _near_joint_limit(sim, config.recover_margin) and setup_moves < config.max_setup_moves:
            # Recover from a posture at a joint limit (unrecorded): a real planner would not stay
            # pressed against a limit; go back to the home posture and plan again.
            setup_moves += 1
            sim.move_joints(planner.recovery_posture())
            planner.new_attempt()
        goal = goal or scene.goal_reached(sim.model, sim.data, sim.holding)
        state += 1
    params = dict(scene.params)
    params.update(sensor)
    params["phases"] = phases
    return rec.episode(seed, family, params, goal, sim.camera.config.num_points)


# -- collection ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CollectSummary:
    """What a :func:`collect` call did. ``positive_rate`` (K,) is over all pairs in the file."""

    path: Path
    num_pairs: int  # in the file
    num_episodes: int
    new_pairs: int  # written by this call
    new_episodes: int
    skipped_episodes: int  # already in the file (resumed)
    seconds: float
    positive_rate: np.ndarray
    goal_rate: dict[str, float]  # share of episodes with goal_reached, per family

    @property
    def pairs_per_second(self) -> float:
        return self.new_pairs / self.seconds if self.seconds > 0 else float("nan")

    def rates_line(self) -> str:
        return " ".join(f"{m.slug}={self.positive_rate[int(m)]:.3f}" for m in FailureMode)

    @classmethod
    def of_file(
        cls, path: Path, new_pairs: int, new_episodes: int, skipped_episodes: int, seconds: float
    ) -> CollectSummary:
        """The summary of a collection call that wrote ``path`` (its counts and rates read back)."""
        with h5py.File(path, "r") as f:  # opened once for the counters and the rates
            num_pairs, num_episodes = int(f.attrs["num_pairs"]), int(f.attrs["num_episodes"])
            rate, goals = _rates(f)
        return cls(
            path=path,
            num_pairs=num_pairs,
            num_episodes=num_episodes,
            new_pairs=new_pairs,
            new_episodes=new_episodes,
            skipped_episodes=skipped_episodes,
            seconds=seconds,
            positive_rate=rate,
            goal_rate=goals,
        )


def _check_families(families: Sequence[str]) -> tuple[str, ...]:
    fams = tuple(families)
    if not fams:
        raise ValueError(f"give at least one scene family from {sorted(FAMILIES)}")
    unknown = [f for f in fams if f not in FAMILIES]
    if unknown:
        raise ValueError(f"unknown scene families {unknown}; choose from {sorted(FAMILIES)}")
    if len(set(fams)) != len(fams):
        raise ValueError(f"scene families repeat in {list(fams)}; name each once")
    return fams


def _committed(path: Path) -> tuple[list[int], list[str], list[int]]:
    """Seeds, families and lengths of the committed episodes of ``path`` in file order (empty if no
    file, or if it is not a dataset: then the writer reports what is wrong)."""
    if not path.exists():
        return [], [], []
    try:
        with h5py.File(path, "r") as f:
            if (
                not {"episode_seed", "scene_family", "episode_length"} <= set(f)
                or "num_episodes" not in f.attrs
            ):
                return [], [], []
            n = int(f.attrs["num_episodes"])
            seeds = [int(s) for s in f["episode_seed"][:n]]
            fams = [x.decode() if isinstance(x, bytes) else str(x) for x in f["scene_family"][:n]]
            lengths = [int(v) for v in f["episode_length"][:n]]
    except OSError:
        return [], [], []
    return seeds, fams, lengths


def _provenance(path: Path) -> tuple[int, str | None]:
    """The ``collector_revision`` (1 where it is missing: files written before the attribute existed)
    and ``planner_config`` (None where missing) attributes of ``path``; the current revision and None
    for a missing file or one that is not HDF5 (the writer then reports what is wrong)."""
    if not path.exists():
        return COLLECTOR_REVISION, None
    try:
        with h5py.File(path, "r") as f:
            planner = f.attrs.get("planner_config")
            return int(f.attrs.get("collector_revision", 1)), None if planner is None else str(planner)
    except OSError:
        return COLLECTOR_REVISION, None


def _resume_point(path: Path, seed: int, families: tuple[str, ...], planner_json: str) -> int:
    """Number of leading episodes of this collection already in ``path``; raises if the file holds
    episodes of another collection (another seed or families), of another collector revision, or
    collected with other planner settings (``planner_json``)."""
    seeds, fams, _ = _committed(path)
    rev, planner = _provenance(path)
    if seeds and rev != COLLECTOR_REVISION:
        raise ValueError(
            f"{path} was collected by collector revision {rev}, this is revision {COLLECTOR_REVISION} "
            f"(see COLLECTOR_REVISION in safemimic/safety/collect.py); its episodes would mix with "
            f"differently labelled ones: write to a new --out"
        )
    for e, (s, fam) in enumerate(zip(seeds, fams, strict=True)):
        if s != episode_seed(seed, e) or fam != episode_family(families, e):
            raise ValueError(
                f"{path} holds episodes of another collection (episode {e}: seed {s}, family {fam}); "
                f"resume it with the seed and --families it was started with, or write to a new --out"
            )
    if seeds and planner is not None and planner != planner_json:
        raise ValueError(
            f"{path} was collected with other planner settings ({planner}); resume it with the same "
            f"--planner, or write to a new --out"
        )
    return len(seeds)


def _episode_stream(
    start: int,
    families: tuple[str, ...],
    seed: int,
    config: CollectConfig,
    workers: int,
    ray_address: str | None,
) -> Iterator[tuple[int, Episode]]:
    """Episodes ``start, start + 1, ...`` in order, computed in-process (``workers == 1`` and no address)
    or by Ray tasks (up to ``2 * workers`` in flight, yielded in episode order)."""
    if workers == 1 and ray_address is None:
        e = start
        while True:
            yield e, run_episode(episode_family(families, e), episode_seed(seed, e), config)
            e += 1
    import ray  # lazy: ray costs ~1 GB and ~3 s to start

    from safemimic.safety.dataset import Episode

    started = False
    if not ray.is_initialized():
        if ray_address is None:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=ray_address, include_dashboard=False, log_to_driver=False)
        started = True
    remote = ray.remote(num_cpus=1)(episode_arrays)
    window = 2 * max(workers, int(ray.cluster_resources().get("CPU", workers)) if ray_address else workers)
    pending: dict[int, Any] = {}
    nxt = start
    try:
        e = start
        while True:
            while len(pending) < window:
                pending[nxt] = remote.remote(episode_family(families, nxt), episode_seed(seed, nxt), config)
                nxt += 1
            yield e, Episode(**ray.get(pending.pop(e)))
            e += 1
    finally:
        for ref in pending.values():
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()


def collect(
    out_path: str | Path,
    num_pairs: int = DEFAULT_PAIRS,
    workers: int = 1,
    seed: int = 0,
    ray_address: str | None = None,
    families: Sequence[str] = DEFAULT_FAMILIES,
    config: CollectConfig | None = None,
    progress: bool = True,
) -> CollectSummary:
    """Collect labelled (state, action) pairs into ``out_path`` until it holds at least ``num_pairs``.

    Args:
        out_path: HDF5 safety dataset (created, or resumed if it holds a prefix of this collection).
        num_pairs: target number of pairs in the file (whole episodes: the last one may overshoot).
        workers: 1 runs in this process; >= 2 runs Ray tasks on a local Ray with that many CPUs.
        seed: collection seed; episode ``e`` has seed ``episode_seed(seed, e)``.
        ray_address: join this Ray cluster instead of starting a local one.
        families: scene families, assigned to episodes round robin.
        config: episode settings.
        progress: show a tqdm progress bar over pairs.

    Raises:
        ValueError: bad arguments, or a file holding another collection (message says what to change).
        SafetyDatasetError: the file is not a safety dataset.
    """
    from tqdm import tqdm

    from safemimic.safety.dataset import SafetyDatasetWriter

    if num_pairs < 1:
        raise ValueError(f"num_pairs must be >= 1, got {num_pairs}")
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    fams = _check_families(families)
    config = config or CollectConfig()
    path = Path(out_path)
    planner_json = json.dumps(dataclasses.asdict(config.planner), sort_keys=True)
    start = _resume_point(path, seed, fams, planner_json)
    t0 = time.perf_counter()
    new_pairs = new_eps = 0
    with SafetyDatasetWriter(path) as writer:
        writer.set_attrs(collector_revision=COLLECTOR_REVISION, planner_config=planner_json)
        if writer.num_episodes != start:  # the writer dropped an interrupted episode: it is redone
            start = writer.num_episodes
        bar = tqdm(
            total=num_pairs,
            initial=min(writer.num_pairs, num_pairs),
            unit="pair",
            disable=not progress,
            desc=f"collect {path.name}",
        )
        if writer.num_pairs < num_pairs:
            stream = _episode_stream(start, fams, seed, config, workers, ray_address)
            try:
                for _e, ep in stream:
                    writer.write_episode(ep)
                    new_pairs += ep.num_pairs
                    new_eps += 1
                    bar.update(min(ep.num_pairs, max(0, num_pairs - bar.n)))
                    if writer.num_pairs >= num_pairs:
                        break
            finally:
                close = getattr(stream, "close", None)
                if close is not None:
                    close()
        bar.close()
    return CollectSummary.of_file(path, new_pairs, new_eps, start, time.perf_counter() - t0)


def dataset_rates(path: str | Path) -> tuple[np.ndarray, dict[str, float]]:
    """(K,) per-mode positive rates over the committed pairs, and the goal-reached share per family."""
    with h5py.File(path, "r") as f:
        return _rates(f)


def _rates(f: h5py.File) -> tuple[np.ndarray, dict[str, float]]:
    p, e = int(f.attrs["num_pairs"]), int(f.attrs["num_episodes"])
    labels = f["labels"][:p].astype(np.float64)
    fams = [x.decode() if isinstance(x, bytes) else str(x) for x in f["scene_family"][:e]]
    goal = f["goal_reached"][:e].astype(bool)
    rate = labels.mean(axis=0) if p else np.full(NUM_FAILURE_MODES, np.nan)
    goals = {
        fam: float(np.mean([g for g, f2 in zip(goal, fams, strict=True) if f2 == fam]))
        for fam in sorted(set(fams))
    }
    return rate, goals


# -- task-scene transitions (evaluation only) ----------------------------------------------------------


@dataclass(frozen=True)
class TaskTransitionConfig:
    """Rollouts in evaluation scenes: deployment robot, no restore, reset between short rollouts."""

    rollout_length: int = 8  # actions per rollout before a reset
    depth_noise_std: float = 0.006  # m at 1 m; the middle of the training range (deployment-like)
    drift_noise: float = 0.05  # m, std around a rollout's persistent arm direction (noisy scripted)
    random_share: float = 0.35  # share of purely random actions


def collect_task_transitions(
    tasks: Mapping[str, Callable[[], Scene]],
    out_path: str | Path,
    pairs_per_task: int,
    seed: int = 0,
    config: TaskTransitionConfig | None = None,
) -> CollectSummary:
    """Record labelled transitions in evaluation scenes, for evaluating the safety Q-functions only.

    ``tasks`` maps a task name to a factory of its scene (the caller imports the tasks; this module does
    not). Each rollout is one episode with ``scene_family = "task:<name>"``; rollouts run on the
    deployment robot (:class:`MujocoRobot`, no restore) from a reset, with depth noise. Resumable and
    deterministic like :func:`collect` (rollout ``r`` of task ``name`` has seed
    ``episode_seed(hash(name, seed), r)``).
    """
    from safemimic.safety.dataset import SafetyDatasetWriter

    config = config or TaskTransitionConfig()
    if pairs_per_task < 1:
        raise ValueError(f"pairs_per_task must be >= 1, got {pairs_per_task}")
    if not tasks:
        raise ValueError("give at least one task scene factory")
    path = Path(out_path)
    t0 = time.perf_counter()
    new_pairs = new_eps = skipped = 0
    seeds, _, lengths = _committed(path)
    done = dict(zip(seeds, lengths, strict=True))
    with SafetyDatasetWriter(path) as writer:
        for name, factory in tasks.items():
            family = f"task:{name}"
            task_seed = (
                int.from_bytes(hashlib.blake2b(f"{name}:{seed}".encode(), digest_size=8).digest(), "big") >> 1
            )
            pairs, r = 0, 0
            while pairs < pairs_per_task:
                s = episode_seed(task_seed, r)
                r += 1
                if writer.has_episode(s):
                    skipped += 1
                    pairs += done[s]
                    continue
                ep = _task_rollout(factory, family, s, config)
                writer.write_episode(ep)
                pairs += ep.num_pairs
                new_pairs += ep.num_pairs
                new_eps += 1
    return CollectSummary.of_file(path, new_pairs, new_eps, skipped, time.perf_counter() - t0)


def _task_rollout(
    factory: Callable[[], Scene], family: str, seed: int, config: TaskTransitionConfig
) -> Episode:
    from safemimic.safety.dataset import Episode

    scene_seed, obs_seed, plan_seed = _spawn(seed, 3)
    scene = factory()
    robot = MujocoRobot(
        scene, RobotConfig(camera=PointCloudConfig(depth_noise_std=config.depth_noise_std)), seed=scene_seed
    )
    robot.reset(obs_seed)
    rng = np.random.default_rng(plan_seed)
    rec = PairRecorder()
    drift = np.zeros(10)
    drift[0:3] = rng.normal(size=3)
    drift[0:3] *= rng.uniform(0.04, 0.12) / max(float(np.linalg.norm(drift[0:3])), 1e-9)
    nominal = clip_action(drift)
    for t in range(config.rollout_length):
        obs = robot.observe()
        if rng.random() < config.random_share:
            a = random_action(rng, "task")
        else:
            a = explore_action(nominal, rng, PlannerConfig(explore_noise=config.drift_noise), "task")
        robot.act(a)
        rec.add(obs.points, obs.points_valid, obs.proprio(), a, robot.last_safety.labels(), t)
    params = {"task": family.split(":", 1)[1], "depth_noise_std": config.depth_noise_std}
    return Episode(**rec.episode(seed, family, params, False, robot.camera.config.num_points))


__all__ = [
    "DEFAULT_FAMILIES",
    "DEFAULT_PAIRS",
    "CollectConfig",
    "CollectSummary",
    "PairRecorder",
    "TaskTransitionConfig",
    "collect",
    "collect_task_transitions",
    "dataset_rates",
    "episode_family",
    "episode_seed",
    "run_episode",
]
