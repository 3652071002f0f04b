"""The imitation-learning baselines of the paper (Sec. IV, "Imitation Learning (IL)").

Two BC-RNN policies per segment type (``place`` / ``open`` / ``close``), trained on the safety dataset
(``safemimic.safety.dataset``, written by ``safemimic collect``):

* ``all_safe``: "IL (all safe actions)": every state-action pair whose labels are all 0;
* ``successful``: "IL (successful episodes)": the pairs of episodes that reached their goal.

Only the pairs of the phase of an episode that corresponds to the segment type are used (see
:func:`select_pairs` and ``docs/il_baselines.md`` for how the schema is mapped to segment types and what
cannot be told from it). At evaluation (:func:`run_il`), place / open / close segments are rolled out
with the policy; every other segment (navigation, grasping, pick, wipe) is "given": it is executed by
SafeMimic's explorer on that single segment, as in the paper, where "navigation and picking are given
from SafeMimic's successful trials".

Train the policies with ``python -m safemimic.evaluation.il train --data D.h5 --out runs/il``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections import deque
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.nn import functional as F

from safemimic.evaluation.il_model import (
    BCRNN,
    ILConfigError,
    ILModelConfig,
    decode_action,
    encode_motion,
    gripper_class,
    sample_points,
)
from safemimic.exploration.config import ExplorationConfig
from safemimic.exploration.explorer import (
    MANIPULATION,
    ExplorationResult,
    Explorer,
    SegmentGoal,
    SegmentOutcome,
)
from safemimic.exploration.risk import RiskModel, ZeroRisk
from safemimic.exploration.trace import Trace
from safemimic.safety.checkpoint import atomic_torch_save
from safemimic.safety.dataset import SafetyDataset
from safemimic.world.action import Action, InvalidActionError
from safemimic.world.observation import Observation

KINDS = ("all_safe", "successful")
SEGMENT_TYPES = ("place", "open", "close")
METHOD_KIND = {"il_all_safe": "all_safe", "il_successful": "successful"}
# Scene family of the safety dataset each segment type is trained on. The training scenes only ever
# open (the articulated family's goal is "joint past half its range"), so "close" has no data of its
# own: it is trained on the same articulated data as "open" (see docs/il_baselines.md).
SEGMENT_FAMILY = {"place": "pick_place", "open": "articulated", "close": "articulated"}
DEFAULT_CKPT_DIR = Path("runs") / "il"
CKPT_ENV = "SAFEMIMIC_IL_DIR"
CKPT_FORMAT = "safemimic-il-bcrnn"
CKPT_VERSION = 1
BRANCH_MODES = ("auto", "all", "nominal")
PHASE_MODES = ("holding", "episode")


def train_command(data: str = "D.h5", out: str | Path = DEFAULT_CKPT_DIR) -> str:
    return f"python -m safemimic.evaluation.il train --data {data} --out {out}"


class ILDataError(ValueError):
    """The dataset gives no training pairs for the requested policy; the message says which filter."""


class ILCheckpointError(FileNotFoundError):
    """A missing, unreadable or mismatching IL checkpoint; the message says how to (re)train it."""


# ---------------------------------------------------------------------------------------------------
# Configs
# ---------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ILDataConfig:
    """Which pairs of the safety dataset a policy is trained on.

    Attributes:
        branches: collection branches several candidate actions from every state and records them in
            order, the planner's (noisy) nominal action first, and the schema does not mark which branch
            the episode continued along. ``"all"``: every branch; ``"nominal"``: the first pair of each
            state; ``"auto"``: ``all`` for ``all_safe`` (the paper: *all* safe state-action pairs) and
            ``nominal`` for ``successful`` (the closest the schema gets to the executed trajectory).
        phase: ``"holding"``: only the first run of consecutive states where the gripper holds
            something (``holding_range``): from the state after the grasp to the state the object is
            released (or dropped) from -- the lift / carry / lower / release of pick-and-place, the pull
            of an articulated episode; the task's place / open / close segments start holding, after a
            given grasp. ``"episode"``: whole episodes.
        holding_range: (lo, hi) m, gripper opening of a gripper closed on an object or a handle (closed
            on nothing reads ~0, fully open ~0.09).
    """

    branches: str = "auto"
    phase: str = "holding"
    holding_range: tuple[float, float] = (0.008, 0.075)

    def __post_init__(self) -> None:
        if self.branches not in BRANCH_MODES:
            raise ILConfigError(f"branches must be one of {BRANCH_MODES}, got {self.branches!r}")
        if self.phase not in PHASE_MODES:
            raise ILConfigError(f"phase must be one of {PHASE_MODES}, got {self.phase!r}")
        lo, hi = (float(x) for x in self.holding_range)
        if not 0.0 <= lo < hi:
            raise ILConfigError(f"holding_range must be (lo, hi) with 0 <= lo < hi, got {self.holding_range}")
        object.__setattr__(self, "holding_range", (lo, hi))

    def resolved_branches(self, kind: str) -> str:
        if self.branches != "auto":
            return self.branches
        return "all" if kind == "all_safe" else "nominal"


@dataclass(frozen=True)
class ILTrainConfig:
    """Training of one BC-RNN policy (Adam, MSE on motion + cross-entropy on the gripper class)."""

    model: ILModelConfig = field(default_factory=ILModelConfig)
    data: ILDataConfig = field(default_factory=ILDataConfig)
    epochs: int = 30
    batch_size: int = 64
    lr: float = 1e-3
    weight_decay: float = 0.0
    grad_clip: float = 1.0
    gripper_weight: float = 1.0  # weight of the gripper cross-entropy against the motion MSE
    seed: int = 0
    threads: int = 2
    progress: bool = False

    def __post_init__(self) -> None:
        if self.epochs < 1 or self.batch_size < 1 or self.lr <= 0 or self.threads < 1:
            raise ILConfigError("epochs, batch_size, threads must be >= 1 and lr > 0")

    def to_dict(self) -> dict[str, Any]:
        d = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("model", "data")}
        d["model"] = self.model.to_dict()
        d["data"] = {**asdict(self.data), "holding_range": list(self.data.holding_range)}
        return d


@dataclass(frozen=True)
class ILRunConfig:
    """Evaluation of the IL baselines.

    Attributes:
        horizon: most policy actions per place / open / close segment (stops early on success).
        human_reset: after a real unsafe action the human resets it (the inverse action, not counted as
            a robot action), as in the direct-execution baselines.
        count_given: whether the actions of the given segments enter the human monitor's counts. False:
            the paper's IL numbers are about the IL segments; the given ones come from SafeMimic.
        stop_on_failure: stop the trial at the first failed segment (later outcomes stay False).
        exploration: the explorer's config for the given segments.
        threads: torch threads for the policies.
    """

    horizon: int = 20
    human_reset: bool = True
    count_given: bool = False
    stop_on_failure: bool = True
    exploration: ExplorationConfig = field(default_factory=ExplorationConfig)
    threads: int = 2


# ---------------------------------------------------------------------------------------------------
# Pair selection
# ---------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ILSelection:
    """Training samples of one policy, as row indices into a loaded :class:`SafetyDataset`.

    Attributes:
        rows: (S,) rows of the target pairs (state + action to imitate).
        history: (S, T) rows of the observation window of each target, oldest first, ending with the
            target's state; the window does not reach back before the phase start and is padded by
            repeating its first state.
        stats: counts of what each filter kept (for logs and the checkpoint).
    """

    rows: np.ndarray
    history: np.ndarray
    stats: dict[str, Any]


def _check_kind(kind: str, segment_type: str) -> None:
    if kind not in KINDS:
        raise ILConfigError(f"kind must be one of {KINDS}, got {kind!r}")
    if segment_type not in SEGMENT_TYPES:
        raise ILConfigError(f"segment_type must be one of {SEGMENT_TYPES}, got {segment_type!r}")


def select_pairs(
    ds: SafetyDataset, kind: str, segment_type: str, history: int, data: ILDataConfig | None = None
) -> ILSelection:
    """The training pairs of the ``kind`` policy for ``segment_type`` (see :class:`ILDataConfig`).

    Filters, in order: scene family (``SEGMENT_FAMILY``), phase, then ``all_safe``: labels all 0, or
    ``successful``: the episode's ``goal_reached``; then the branch mode.

    Raises:
        ILDataError: no pair is left (the message names the filter that removed the last ones).
    """
    _check_kind(kind, segment_type)
    data = data or ILDataConfig()
    family = SEGMENT_FAMILY[segment_type]
    n = len(ds)
    ep = np.asarray(ds.episode, dtype=np.int64)  # (P,) split-local episode index
    step = np.asarray(ds.step, dtype=np.int64)  # (P,)
    # States: maximal runs of pairs with the same (episode, step); their first row is the nominal branch.
    new = np.ones(n, dtype=bool)
    if n > 1:
        new[1:] = (ep[1:] != ep[:-1]) | (step[1:] != step[:-1])
    group = np.cumsum(new) - 1  # (P,) state index of each pair
    state_row = np.flatnonzero(new)  # (G,) first row of each state
    branch = np.arange(n) - state_row[group] if n else np.zeros(0, dtype=np.int64)  # (P,) 0 = nominal
    state_ep = ep[state_row]  # (G,)
    num_eps = ds.num_episodes

    families = np.asarray(ds.scene_family, dtype=object)
    fam_ok_ep = families == family  # (E,)
    # Phase start (a state index) per episode; -1 where the episode has no such phase.
    if data.phase == "holding":
        lo, hi = data.holding_range
        opening = ds.proprio[state_row, 7] if n else np.zeros(0)
        cand = (opening > lo) & (opening < hi)
    else:
        cand = np.ones(state_row.shape[0], dtype=bool)
    # Phase per episode: the first maximal run of candidate states, [start, end] (state indices); -1
    # where the episode has none. "holding": from the first state holding something until the state the
    # object / handle is released (or dropped) from; re-grasps after that are not part of the phase.
    phase_start = np.full(num_eps, -1, dtype=np.int64)
    phase_end = np.full(num_eps, -2, dtype=np.int64)
    idx = np.flatnonzero(cand)
    if idx.size:
        first_eps, first_pos = np.unique(state_ep[idx], return_index=True)
        phase_start[first_eps] = idx[first_pos]
        for e in first_eps:
            j = int(phase_start[e])
            while j + 1 < cand.shape[0] and cand[j + 1] and state_ep[j + 1] == e:
                j += 1
            phase_end[e] = j
    g_all = np.arange(state_row.shape[0])
    in_phase_state = (
        (phase_start[state_ep] >= 0) & (g_all >= phase_start[state_ep]) & (g_all <= phase_end[state_ep])
    )

    stats: dict[str, Any] = {
        "pairs": n,
        "episodes": num_eps,
        "family": family,
        "phase": data.phase,
        "kind": kind,
        "segment_type": segment_type,
    }
    keep = fam_ok_ep[ep] if n else np.zeros(0, dtype=bool)
    stats["pairs_in_family"] = int(keep.sum())
    stats["episodes_in_family"] = int(fam_ok_ep.sum())
    why = [f"scene family {family!r} ({stats['episodes_in_family']} of {num_eps} episodes)"]
    keep = keep & in_phase_state[group]
    stats["pairs_in_phase"] = int(keep.sum())
    stats["episodes_with_phase"] = int(((phase_start >= 0) & fam_ok_ep).sum())
    why.append(f"phase {data.phase!r}")
    if kind == "all_safe":
        keep = keep & (ds.labels.sum(axis=1) == 0)
        why.append("labels all 0")
    else:
        reached = np.asarray(ds.goal_reached, dtype=bool)
        keep = keep & reached[ep]
        stats["successful_episodes"] = int((reached & fam_ok_ep).sum())
        why.append(f"goal_reached ({stats['successful_episodes']} successful episode(s) in the family)")
    stats["pairs_after_kind"] = int(keep.sum())
    branches = data.resolved_branches(kind)
    if branches == "nominal":
        keep = keep & (branch == 0)
        why.append("nominal branch")
    stats["branches"] = branches
    rows = np.flatnonzero(keep)
    stats["selected"] = int(rows.size)
    stats["selected_episodes"] = int(np.unique(ep[rows]).size)
    if rows.size == 0:
        raise ILDataError(
            f"{ds.path}: no training pairs for the {kind} {segment_type} policy after the filters "
            f"{' -> '.join(why)}; counts {stats}. Collect more episodes of {family!r} "
            "(`safemimic collect`), or loosen ILDataConfig (phase='episode', branches='all')"
        )
    g = group[rows]  # (S,)
    offsets = np.arange(-history + 1, 1, dtype=np.int64)  # (T,)
    hg = np.maximum(g[:, None] + offsets[None, :], phase_start[ep[rows]][:, None])  # (S, T) state indices
    return ILSelection(rows=rows, history=state_row[hg], stats=stats)


# ---------------------------------------------------------------------------------------------------
# Training
# ---------------------------------------------------------------------------------------------------


def checkpoint_path(ckpt_dir: str | Path, kind: str, segment_type: str) -> Path:
    """``<ckpt_dir>/il_<kind>_<segment_type>.pt``."""
    _check_kind(kind, segment_type)
    return Path(ckpt_dir) / f"il_{kind}_{segment_type}.pt"


def _batch(
    ds: SafetyDataset,
    points: torch.Tensor,
    hist: np.ndarray,
    n: int,
    gen: torch.Generator,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Model inputs of (B, T) history rows: points (B, T, n, 3), mask (B, T, n), proprio (B, T, 22)."""
    h = torch.from_numpy(hist)
    clouds = points[h].float()  # (B, T, N, 3)
    valid = torch.from_numpy(ds.points_valid[hist])  # (B, T)
    pts, mask = sample_points(clouds, valid, n, gen)
    proprio = torch.from_numpy(ds.proprio[hist])  # (B, T, 22)
    return pts, mask, proprio


def fit(ds: SafetyDataset, selection: ILSelection, config: ILTrainConfig) -> tuple[BCRNN, list[float]]:
    """Train a fresh :class:`BCRNN` on ``selection``; returns it (eval mode) and the mean loss per epoch."""
    torch.manual_seed(config.seed)
    gen = torch.Generator().manual_seed(config.seed)
    model = BCRNN(config.model)
    model.set_normalisation(ds.proprio[np.unique(selection.history)])
    points = torch.from_numpy(ds.points)  # (P, N, 3) float16, converted per batch
    actions = ds.action[selection.rows]  # (S, 10)
    motion = torch.from_numpy(encode_motion(actions))  # (S, 9)
    grip = torch.from_numpy(gripper_class(actions))  # (S,)
    opt = torch.optim.Adam(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    s = selection.rows.shape[0]
    history: list[float] = []
    model.train()
    for epoch in range(config.epochs):
        order = torch.randperm(s, generator=gen).numpy()
        total, count = 0.0, 0
        for start in range(0, s, config.batch_size):
            b = order[start : start + config.batch_size]
            pts, mask, proprio = _batch(ds, points, selection.history[b], config.model.num_points, gen)
            pred_m, pred_g = model(pts, mask, proprio)
            loss = F.mse_loss(pred_m, motion[b]) + config.gripper_weight * F.cross_entropy(pred_g, grip[b])
            opt.zero_grad()
            loss.backward()
            if config.grad_clip > 0:
                torch.nn.utils.clip_grad_norm_(model.parameters(), config.grad_clip)
            opt.step()
            total += float(loss.detach()) * len(b)
            count += len(b)
        history.append(total / max(count, 1))
        if config.progress:
            print(f"  epoch {epoch + 1}/{config.epochs}: loss {history[-1]:.4f}", file=sys.stderr)
    model.eval()
    return model, history


def train_il(
    dataset_path: str | Path,
    kind: str,
    segment_type: str,
    out: str | Path = DEFAULT_CKPT_DIR,
    config: ILTrainConfig | None = None,
) -> Path:
    """Train the ``kind`` ("all_safe" | "successful") policy for ``segment_type`` ("place" | "open" |
    "close") on the safety dataset at ``dataset_path``; write ``checkpoint_path(out, ...)`` and return it.

    ``out`` is a directory (created if needed). The checkpoint holds the weights, the model, data and
    training configs, the selection counts and the loss per epoch.

    Raises:
        ILConfigError: unknown kind / segment type; SafetyDatasetError: unreadable dataset;
        ILDataError: no pairs left after the filters.
    """
    _check_kind(kind, segment_type)
    config = config or ILTrainConfig()
    previous = torch.get_num_threads()
    torch.set_num_threads(config.threads)
    try:
        t0 = time.perf_counter()
        ds = SafetyDataset(dataset_path, split="all", scene_families=[SEGMENT_FAMILY[segment_type]])
        sel = select_pairs(ds, kind, segment_type, config.model.history, config.data)
        model, losses = fit(ds, sel, config)
        path = checkpoint_path(out, kind, segment_type)
        path.parent.mkdir(parents=True, exist_ok=True)
        payload = {
            "format": CKPT_FORMAT,
            "version": CKPT_VERSION,
            "kind": kind,
            "segment_type": segment_type,
            "model_config": config.model.to_dict(),
            "train_config": config.to_dict(),
            "selection": {k: v if isinstance(v, str | int | float) else str(v) for k, v in sel.stats.items()},
            "loss_history": losses,
            "dataset": str(Path(dataset_path)),
            "dataset_format_version": int(ds.attrs.get("format_version", -1)),
            "train_seconds": time.perf_counter() - t0,
            "state_dict": model.state_dict(),
        }
        return atomic_torch_save(payload, path)
    finally:
        torch.set_num_threads(previous)


# ---------------------------------------------------------------------------------------------------
# Policy
# ---------------------------------------------------------------------------------------------------


class ILPolicy:
    """A trained BC-RNN policy: :meth:`reset` at the start of a segment, then :meth:`act` per step."""

    def __init__(self, model: BCRNN, kind: str, segment_type: str, seed: int = 0) -> None:
        self.model = model.eval()
        self.kind = kind
        self.segment_type = segment_type
        self.gen = torch.Generator().manual_seed(seed)
        self._window: deque[tuple[np.ndarray, int, np.ndarray]] = deque(maxlen=model.config.history)

    def reset(self, seed: int | None = None) -> None:
        self._window.clear()
        if seed is not None:
            self.gen.manual_seed(seed)

    @torch.no_grad()
    def act(self, obs: Observation) -> Action:
        """The next action for ``obs`` given the observations since the last :meth:`reset`."""
        pts = np.asarray(obs.points, dtype=np.float32)
        self._window.append((pts, int(obs.points_valid), np.asarray(obs.proprio(), dtype=np.float32)))
        t = self.model.config.history
        items = list(self._window)
        items = [items[0]] * (t - len(items)) + items  # pad with the first, as in training
        n = max(p.shape[0] for p, _, _ in items)
        clouds = np.zeros((1, t, n, 3), dtype=np.float32)
        for i, (p, _, _) in enumerate(items):
            clouds[0, i, : p.shape[0]] = p
        valid = torch.tensor([[min(v, p.shape[0]) for p, v, _ in items]], dtype=torch.int64)  # (1, T)
        sampled, mask = sample_points(torch.from_numpy(clouds), valid, self.model.config.num_points, self.gen)
        proprio = torch.from_numpy(np.stack([q for _, _, q in items])[None])  # (1, T, 22)
        motion, logits = self.model(sampled, mask, proprio)
        return decode_action(motion[0].numpy(), logits[0].numpy())


def load_policy(
    path: str | Path, kind: str | None = None, segment_type: str | None = None, seed: int = 0
) -> ILPolicy:
    """Load an IL checkpoint written by :func:`train_il`, checking it is the expected policy.

    Raises:
        ILCheckpointError: missing / unreadable file, another format, or a kind / segment type /
            architecture that does not match.
    """
    p = Path(path)
    fix = f"retrain it with `{train_command(out=p.parent)}`"
    if not p.is_file():
        raise ILCheckpointError(
            f"no IL checkpoint at {p}; train the IL policies with `{train_command(out=p.parent)}`"
        )
    try:
        ck = torch.load(p, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise ILCheckpointError(f"{p}: not a readable IL checkpoint ({exc}); {fix}") from exc
    if not isinstance(ck, dict) or ck.get("format") != CKPT_FORMAT:
        raise ILCheckpointError(f"{p}: not a safemimic IL checkpoint (format {CKPT_FORMAT!r}); {fix}")
    if int(ck.get("version", -1)) != CKPT_VERSION:
        raise ILCheckpointError(f"{p}: IL checkpoint version {ck.get('version')} != {CKPT_VERSION}; {fix}")
    for key, want in (("kind", kind), ("segment_type", segment_type)):
        if want is not None and ck.get(key) != want:
            raise ILCheckpointError(
                f"{p}: checkpoint is the {ck.get('kind')}/{ck.get('segment_type')} policy but "
                f"{kind or ck.get('kind')}/{segment_type or ck.get('segment_type')} was asked for; "
                f"point at the right file or {fix}"
            )
    try:
        cfg = ILModelConfig.from_dict(dict(ck["model_config"]))
        model = BCRNN(cfg)
        model.load_state_dict(ck["state_dict"])
    except (ILConfigError, KeyError, RuntimeError, TypeError) as exc:
        raise ILCheckpointError(
            f"{p}: the weights do not match the stored model config ({exc}); {fix}"
        ) from exc
    return ILPolicy(model, str(ck["kind"]), str(ck["segment_type"]), seed=seed)


def load_policies(
    ckpt_dir: str | Path, kind: str, segment_types: Sequence[str], seed: int = 0
) -> dict[str, ILPolicy]:
    """The ``kind`` policies of ``segment_types`` from ``ckpt_dir``; all missing ones in one error."""
    missing = [s for s in segment_types if not checkpoint_path(ckpt_dir, kind, s).is_file()]
    if missing:
        names = ", ".join(checkpoint_path(ckpt_dir, kind, s).name for s in missing)
        raise ILCheckpointError(
            f"missing IL checkpoint(s) {names} in {Path(ckpt_dir)}: train the IL policies with "
            f"`{train_command(out=ckpt_dir)}` (a safety dataset comes from `safemimic collect`), or point "
            f"{CKPT_ENV} / ckpt_dir at the directory that has them"
        )
    return {
        s: load_policy(checkpoint_path(ckpt_dir, kind, s), kind, s, seed=seed + i)
        for i, s in enumerate(segment_types)
    }


# ---------------------------------------------------------------------------------------------------
# Evaluation
# ---------------------------------------------------------------------------------------------------


def il_segment_type(goal: SegmentGoal) -> str | None:
    """ "place" / "open" / "close" for a manipulation goal with that verb (name ``k:verb(objects)``),
    None for every segment that is given (navigation, grasping, pick, wipe)."""
    if goal.kind != MANIPULATION:
        return None
    verb = goal.name.split(":", 1)[-1].split("(", 1)[0].strip()
    return verb if verb in SEGMENT_TYPES else None


def _given_observer(trial: Any, monitor: Any, count: bool) -> Any:
    def observe(event: dict[str, Any]) -> None:
        if count:
            monitor(event)
        else:
            safety = trial.robot.last_safety
            event["real_failures"] = {m.slug: e.reason for m, e in safety.events.items()}

    return observe


def run_il(
    method: str,
    trial: Any,
    monitor: Any,
    trace: Trace,
    seed: int = 0,
    *,
    ckpt_dir: str | Path | None = None,
    config: ILRunConfig | None = None,
    risk: RiskModel | None = None,
    policies: dict[str, ILPolicy] | None = None,
) -> tuple[ExplorationResult, int]:
    """Run the IL baseline ``method`` ("il_all_safe" | "il_successful") on a prepared ``trial``.

    Place / open / close segments: the policy acts for up to ``config.horizon`` actions, stopping as soon
    as ``trial.success`` holds; each action is decoded valid (clipped into the limits) and the human
    monitor records its real failures (``monitor.check_last()``); each real unsafe action is an
    intervention (and is reset by the human if ``config.human_reset``). Other segments are given: run by
    :class:`Explorer` on that one segment with ``risk`` (``ZeroRisk`` when None).

    Args:
        ckpt_dir: where the checkpoints are (default ``$SAFEMIMIC_IL_DIR`` or ``runs/il``).
        policies: already loaded policies by segment type (tests, or to load once for many trials).

    Returns:
        ``(result, interventions)``: ``result.segments`` is aligned with ``trial.goals``.

    Raises:
        ValueError: unknown method; ILCheckpointError: a needed policy is missing (says how to train).
    """
    if method not in METHOD_KIND:
        raise ValueError(f"run_il runs {sorted(METHOD_KIND)}, got {method!r}")
    kind = METHOD_KIND[method]
    config = config or ILRunConfig()
    goals: list[SegmentGoal] = list(trial.goals)
    types = [il_segment_type(g) for g in goals]
    needed = sorted({t for t in types if t is not None}, key=SEGMENT_TYPES.index)
    if policies is None:
        default = Path(os.environ.get(CKPT_ENV, DEFAULT_CKPT_DIR))
        directory = Path(ckpt_dir) if ckpt_dir is not None else default
        policies = load_policies(directory, kind, needed, seed=seed) if needed else {}
    else:
        absent = [t for t in needed if t not in policies]
        if absent:
            raise ILCheckpointError(f"no {kind} IL policy given for segment type(s) {absent}")
    trace.meta.update(
        {
            "il_kind": kind,
            "il_segments": [k for k, t in enumerate(types) if t is not None],
            "il_given_segments": [k for k, t in enumerate(types) if t is None],
            "il_horizon": config.horizon,
        }
    )
    previous = torch.get_num_threads()
    torch.set_num_threads(config.threads)
    robot = trial.robot
    outcomes = [SegmentOutcome(g.name, False, 0) for g in goals]
    interventions = 0
    total = 0
    explored = 0
    stopped = ""
    try:
        for k, (goal, seg_type) in enumerate(zip(goals, types, strict=True)):
            if seg_type is None:
                n0 = len(trace.events)
                ex = Explorer(
                    robot,
                    risk if risk is not None else ZeroRisk(),
                    trial.success,
                    # no safety model: no kinematic check either (it belongs to the safety layer)
                    config.exploration
                    if risk is not None
                    else replace(config.exploration, kinematic_check=False),
                    seed=seed + 1000 * k,
                    trace=trace,
                    observer=_given_observer(trial, monitor, config.count_given),
                )
                res = ex.run([goal])
                for ev in trace.events[n0:]:  # the explorer numbered its single segment 0
                    if "segment" in ev:
                        ev["segment"] = k
                    ev["given"] = True
                ok = bool(res.success)
                outcomes[k] = SegmentOutcome(goal.name, ok, res.actions_executed)
                total += res.actions_executed
                explored += res.explored_actions
                if not ok:
                    why = f" ({res.stopped})" if res.stopped else ""
                    stopped = f"given segment {goal.name} failed{why}"
            else:
                policy = policies[seg_type]
                policy.reset(seed=seed + 1000 * k)
                ok = bool(trial.success.check(goal.name, robot))
                n_act = 0
                while not ok and n_act < config.horizon:
                    action = policy.act(robot.observe())
                    try:
                        action.validate()
                    except InvalidActionError as exc:  # decode_action clips; this is a bug guard
                        raise RuntimeError(f"IL policy produced an invalid action: {exc}") from exc
                    robot.act(action)
                    n_act += 1
                    failures = monitor.check_last()
                    trace.add(
                        "execute",
                        segment=k,
                        kind="action",
                        action=action.vector.tolist(),
                        inverse=False,
                        q_safe=None,
                        ee=robot.ee_pose()[:3].tolist() if hasattr(robot, "ee_pose") else None,
                        real_failures=dict(failures),
                        il=seg_type,
                    )
                    if failures:
                        interventions += 1
                        if config.human_reset:
                            robot.act(action.inverse())  # the human guides it back (not a robot action)
                    ok = bool(trial.success.check(goal.name, robot))
                outcomes[k] = SegmentOutcome(goal.name, ok, n_act)
                total += n_act
                trace.add("segment", segment=k, name=goal.name, success=ok, actions=n_act, il=seg_type)
                if not ok:
                    stopped = f"IL {seg_type} policy did not achieve {goal.name} in {config.horizon} actions"
            if not ok and config.stop_on_failure:
                break
    finally:
        torch.set_num_threads(previous)
    stage: list[bool] = []
    acc = True
    for o in outcomes:
        acc = acc and o.success
        stage.append(acc)
    result = ExplorationResult(
        success=all(o.success for o in outcomes),
        stage_success=stage,
        actions_executed=total,
        backtracks=0,
        grasp_switches=0,
        explored_actions=explored,  # the given segments' exploration (the IL segments explore nothing)
        segments=outcomes,
        stopped=stopped,
    )
    return result, interventions


# ---------------------------------------------------------------------------------------------------
# Command line
# ---------------------------------------------------------------------------------------------------


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="python -m safemimic.evaluation.il", description="IL (BC-RNN) baselines of SafeMimic"
    )
    sub = ap.add_subparsers(dest="command", required=True)
    tr = sub.add_parser("train", help="train the IL policies on a safety dataset")
    tr.add_argument("--data", required=True, help="safety dataset (HDF5) from `safemimic collect`")
    tr.add_argument("--out", default=str(DEFAULT_CKPT_DIR), help="checkpoint directory (default runs/il)")
    tr.add_argument("--kinds", nargs="+", choices=KINDS, default=list(KINDS))
    tr.add_argument("--segments", nargs="+", choices=SEGMENT_TYPES, default=list(SEGMENT_TYPES))
    tr.add_argument("--epochs", type=int, default=ILTrainConfig.epochs)
    tr.add_argument("--batch-size", type=int, default=ILTrainConfig.batch_size)
    tr.add_argument("--lr", type=float, default=ILTrainConfig.lr)
    tr.add_argument("--seed", type=int, default=0)
    tr.add_argument("--threads", type=int, default=2)
    tr.add_argument("--branches", choices=BRANCH_MODES, default="auto")
    tr.add_argument("--phase", choices=PHASE_MODES, default="holding")
    tr.add_argument("--history", type=int, default=ILModelConfig.history)
    tr.add_argument("--num-points", type=int, default=ILModelConfig.num_points)
    tr.add_argument("--dry-run", action="store_true", help="print what each policy would train on and stop")
    tr.add_argument("--quiet", action="store_true")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    model = ILModelConfig(history=args.history, num_points=args.num_points)
    config = ILTrainConfig(
        model=model,
        data=ILDataConfig(branches=args.branches, phase=args.phase),
        epochs=args.epochs,
        batch_size=args.batch_size,
        lr=args.lr,
        seed=args.seed,
        threads=args.threads,
        progress=not args.quiet,
    )
    failed: list[str] = []
    for kind in args.kinds:
        for seg in args.segments:
            name = f"{kind}/{seg}"
            try:
                if args.dry_run:
                    ds = SafetyDataset(args.data, split="all", scene_families=[SEGMENT_FAMILY[seg]])
                    sel = select_pairs(ds, kind, seg, model.history, config.data)
                    print(f"{name}: {sel.stats}")
                    continue
                print(f"training {name} ...", file=sys.stderr)
                path = train_il(args.data, kind, seg, args.out, config)
                ck = torch.load(path, map_location="cpu", weights_only=True)
                losses = ck["loss_history"]
                print(
                    f"{name}: {ck['selection']['selected']} pairs, loss {losses[0]:.4f} -> {losses[-1]:.4f}, "
                    f"{ck['train_seconds']:.0f} s -> {path}"
                )
            except (ILDataError, ILConfigError, ValueError, OSError) as exc:
                failed.append(name)
                print(f"{name}: FAILED: {exc}", file=sys.stderr)
    if failed:
        print(f"failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


__all__ = [
    "DEFAULT_CKPT_DIR",
    "KINDS",
    "METHOD_KIND",
    "SEGMENT_FAMILY",
    "SEGMENT_TYPES",
    "ILCheckpointError",
    "ILDataConfig",
    "ILDataError",
    "ILPolicy",
    "ILRunConfig",
    "ILSelection",
    "ILTrainConfig",
    "checkpoint_path",
    "fit",
    "il_segment_type",
    "load_policies",
    "load_policy",
    "main",
    "run_il",
    "select_pairs",
    "train_il",
]
