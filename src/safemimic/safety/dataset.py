"""Safety dataset: labelled (state, action) pairs for training the safety Q-functions, in HDF5.

The schema is documented in ``docs/safety_dataset.md``; :data:`FORMAT_VERSION` is its version. In short:

* per pair p (P rows, the pairs of an episode are contiguous and in step order):
  ``points`` (P, N, 3) float16, ``points_valid`` (P,) int32, ``proprio`` (P, 22) float32,
  ``action`` (P, 10) float32, ``labels`` (P, K) uint8, ``episode`` (P,) int64, ``step`` (P,) int32;
* per episode e (E rows): ``episode_seed`` int64, ``scene_family`` str, ``scene_params`` JSON str,
  ``goal_reached`` bool, ``episode_start`` int64, ``episode_length`` int64;
* root attributes: ``format_version``, ``num_points``, ``failure_modes``, ``code_version``, the
  commit counters ``num_pairs`` / ``num_episodes``, and a few more.

Writing is append-only and per whole episode (:class:`SafetyDatasetWriter`): the pair rows are
written first and the commit counters last, so a collection interrupted in the middle of a write
leaves rows past the counters, which every reader ignores and the next writer truncates; new files do not
reuse freed space, so in practice a kill no longer damages committed rows (0 of 60 random kills measured;
in an older file 21 of 60 did: the next writer then keeps the episodes before the damage).
Reading (:class:`SafetyDataset`) loads one split into memory and validates the schema.
"""

from __future__ import annotations

import hashlib
import json
import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any, Literal, NamedTuple

import h5py
import numpy as np
import torch
from torch.utils.data import Dataset

from safemimic.world.action import ACTION_DIM
from safemimic.world.failure_mode import NUM_FAILURE_MODES, FailureMode
from safemimic.world.observation import PROPRIO_DIM

FORMAT_VERSION = 1
SCENE_FAMILIES = ("articulated", "pick_place", "navigation", "carry")  # the training scene families
TASK_FAMILY_PREFIX = "task:"  # "task:<task name>": transitions recorded in a task scene (evaluation only)
DEFAULT_NUM_POINTS = 1024
# float16 halves the file and the memory of a loaded split; its spacing is <= 4 mm for |x| < 8 m,
# well below the spacing of a 1024-point cloud of a room (centimetres). Readers return float32.
POINTS_DTYPE = np.dtype(np.float16)
# Small chunks: an append rewrites each dataset's partly filled last chunk, and a new file never reuses
# freed space (FILE_SPACE_STRATEGY), so every append leaves the old copy of that chunk behind as waste;
# small chunks keep it small (``benchmarks/bench_dataset_kill.py``: 188 KiB per synthetic episode of 5-60
# pairs against 164 KiB with the previous 32 / 1024 and free-space reuse; 273 KiB with 32 / 1024 and none).
POINTS_CHUNK = 8  # pairs per chunk of `points`: 8 x 1024 x 3 x 2 B = 48 KiB
ROW_CHUNK = 128  # rows per chunk of the other per-pair and per-episode datasets
# HDF5's file-space strategy for new files: "none" tracks no freed space, so it is not reused (HDF5 may
# still take back a freed block at the very end of the file; the writer's appends never showed it, see
# tests/safety/test_dataset.py). Such files need HDF5 >= 1.10 to read. With the default ("fsm"),
# an append that moves a rewritten chunk can write another chunk into the space the old copy freed
# before the chunk index on disk points to the new one; a SIGKILL then leaves the committed rows in it
# undecodable (``benchmarks/bench_dataset_kill.py``: 21 of 60 random kills with "fsm", 0 of 60 with "none").
FILE_SPACE_STRATEGY = "none"
COMPRESSION = "gzip"  # portable: every HDF5 build has it (lzf is h5py-only)
COMPRESSION_LEVEL = 4

Split = Literal["train", "heldout", "all"]
_STR = h5py.string_dtype("utf-8")

# name -> (kind, dtype, trailing shape given num_points); kind "pair" has P rows, "episode" has E rows.
_PAIR_FIELDS: dict[str, tuple[np.dtype, tuple[str | int, ...]]] = {
    "points": (POINTS_DTYPE, ("N", 3)),
    "points_valid": (np.dtype(np.int32), ()),
    "proprio": (np.dtype(np.float32), (PROPRIO_DIM,)),
    "action": (np.dtype(np.float32), (ACTION_DIM,)),
    "labels": (np.dtype(np.uint8), (NUM_FAILURE_MODES,)),
    "episode": (np.dtype(np.int64), ()),
    "step": (np.dtype(np.int32), ()),
}
_EPISODE_FIELDS: dict[str, tuple[np.dtype, tuple[str | int, ...]]] = {
    "episode_seed": (np.dtype(np.int64), ()),
    "scene_family": (_STR, ()),
    "scene_params": (_STR, ()),
    "goal_reached": (np.dtype(np.bool_), ()),
    "episode_start": (np.dtype(np.int64), ()),
    "episode_length": (np.dtype(np.int64), ()),
}
_FIELD_MEANING = {
    "points": "point clouds, base frame, m",
    "points_valid": "number of real (non-padding) points of each cloud",
    "proprio": "Observation.proprio() of the state",
    "action": "action vector (safemimic.world.action layout)",
    "labels": "1 where that failure mode happened during the transition, one column per FailureMode",
    "episode": "row of the pair's episode in the per-episode datasets",
    "step": "index of the pair's state within its episode",
    "episode_seed": "seed of each episode",
    "scene_family": "articulated / pick_place / navigation / carry, or task:<name>",
    "scene_params": "JSON object of the randomised scene parameters",
    "goal_reached": "whether the episode reached its generic goal",
    "episode_start": "first pair row of each episode",
    "episode_length": "number of pairs of each episode",
}
_RECOLLECT = "recollect it with `safemimic collect`, or point --data at a safety dataset"
# what a writer says of a file it cannot append to (the user is running the collector already)
_NOT_APPENDABLE = (
    "the collector appends only to a safety dataset: give another --out path, or move this file away"
)


class SafetyDatasetError(ValueError):
    """A safety dataset file that does not follow the schema; the message names what is wrong."""


class DuplicateEpisodeError(SafetyDatasetError):
    """An episode whose seed is already in the file (resume by skipping ``writer.episode_seeds``)."""


def is_scene_family(name: str) -> bool:
    """A training family of :data:`SCENE_FAMILIES`, or ``"task:<name>"`` for task-scene transitions."""
    if name in SCENE_FAMILIES:
        return True
    return name.startswith(TASK_FAMILY_PREFIX) and len(name) > len(TASK_FAMILY_PREFIX)


def failure_mode_names() -> list[str]:
    """Names of the label columns in order: ``FailureMode`` slugs."""
    return [m.slug for m in FailureMode]


def code_version() -> str:
    """Version of the installed safemimic package ("unknown" when running from a bare source tree)."""
    try:
        return metadata.version("safemimic")
    except metadata.PackageNotFoundError:
        return "unknown"


def _expected_shape(trailing: tuple[str | int, ...], num_points: int) -> tuple[int, ...]:
    return tuple(num_points if d == "N" else int(d) for d in trailing)


def _describe(name: str, trailing: tuple[str | int, ...], dtype: np.dtype, rows: str) -> str:
    shape = ", ".join([rows, *[str(d) for d in trailing]])
    kind = "str" if dtype == _STR else dtype.name
    return f"({shape}) {kind} -- {_FIELD_MEANING[name]}"


# ---------------------------------------------------------------------------------------------------
# Episodes
# ---------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Episode:
    """One complete collected episode: T labelled transitions of one randomised scene.

    Attributes:
        seed: the episode's seed (unique within a file: a resumed collection skips seeds present).
        scene_family: one of :data:`SCENE_FAMILIES`, or ``"task:<name>"`` for transitions recorded in
            a task scene (data to evaluate on, not to train on).
        scene_params: JSON-serialisable dict of the scene randomisation.
        goal_reached: whether the episode reached its generic goal (drawer opened, object placed...).
        points: (T, N, 3) clouds of the state before each action, base frame, m.
        proprio: (T, PROPRIO_DIM) ``Observation.proprio()`` of those states.
        action: (T, ACTION_DIM) the action taken.
        labels: (T, K) 0/1, 1 where ``FailureMode(k)`` happened anywhere during the transition.
        points_valid: (T,) real points per cloud (``Observation.points_valid``); None means all N.
        step: (T,) index of each state in the episode; None means 0..T-1.
    """

    seed: int
    scene_family: str
    scene_params: Mapping[str, Any]
    goal_reached: bool
    points: np.ndarray
    proprio: np.ndarray
    action: np.ndarray
    labels: np.ndarray
    points_valid: np.ndarray | None = None
    step: np.ndarray | None = None

    @property
    def num_pairs(self) -> int:
        return int(np.asarray(self.action).shape[0])


class _CheckedEpisode(NamedTuple):
    arrays: dict[str, np.ndarray]  # pair fields except "episode"
    params_json: str


def _check_episode(ep: Episode, num_points: int) -> _CheckedEpisode:
    """Validate an episode fully in memory, before anything is written."""
    who = f"episode seed {ep.seed}"
    if not is_scene_family(ep.scene_family):
        raise SafetyDatasetError(
            f"{who}: scene_family {ep.scene_family!r} is neither one of {SCENE_FAMILIES} nor 'task:<name>'"
        )
    try:
        params_json = json.dumps(dict(ep.scene_params), sort_keys=True, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise SafetyDatasetError(f"{who}: scene_params must be a JSON-serialisable dict ({exc})") from exc
    t = np.asarray(ep.action).shape[0] if np.asarray(ep.action).ndim >= 1 else -1
    raw: dict[str, Any] = {
        "points": ep.points,
        "proprio": ep.proprio,
        "action": ep.action,
        "labels": ep.labels,
        "points_valid": np.full(max(t, 0), num_points) if ep.points_valid is None else ep.points_valid,
        "step": np.arange(max(t, 0)) if ep.step is None else ep.step,
    }
    arrays: dict[str, np.ndarray] = {}
    for name, value in raw.items():
        dtype, trailing = _PAIR_FIELDS[name]
        a = np.asarray(value)
        want = (t, *_expected_shape(trailing, num_points))
        if a.shape != want:
            raise SafetyDatasetError(
                f"{who}: {name} has shape {a.shape}, expected {want} "
                f"({_describe(name, trailing, dtype, 'T')}); T is the number of actions"
            )
        if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
            raise SafetyDatasetError(f"{who}: {name} contains NaN or inf")
        arrays[name] = a
    labels = arrays["labels"]
    if not np.all((labels == 0) | (labels == 1)):
        raise SafetyDatasetError(f"{who}: labels must be 0 or 1")
    pv = arrays["points_valid"]
    if np.any(pv < 0) or np.any(pv > num_points):
        raise SafetyDatasetError(f"{who}: points_valid must lie in [0, {num_points}]")
    pts = arrays["points"].astype(np.float32)
    if np.any(np.abs(pts) > float(np.finfo(np.float16).max)):
        raise SafetyDatasetError(
            f"{who}: points exceed the float16 range; they must be metres in the base frame"
        )
    arrays = {name: arrays[name].astype(_PAIR_FIELDS[name][0]) for name in arrays}
    return _CheckedEpisode(arrays=arrays, params_json=params_json)


# ---------------------------------------------------------------------------------------------------
# Schema validation (shared by the writer, which opens existing files, and the reader)
# ---------------------------------------------------------------------------------------------------


class _Layout(NamedTuple):
    num_points: int
    num_pairs: int
    num_episodes: int


def _validate(f: h5py.File, path: Path, allow_extra_rows: bool) -> _Layout:
    """Check the schema of an open file; raise :class:`SafetyDatasetError` naming what is wrong."""
    attrs = f.attrs
    for key in ("format_version", "num_points", "failure_modes", "num_pairs", "num_episodes"):
        if key not in attrs:
            raise SafetyDatasetError(
                f"{path}: missing root attribute {key!r}; this is not a safemimic safety dataset "
                f"-- {_RECOLLECT}"
            )
    version = int(attrs["format_version"])
    if version > FORMAT_VERSION:
        raise SafetyDatasetError(
            f"{path}: format_version {version} is newer than this code reads ({FORMAT_VERSION}); "
            "update safemimic"
        )
    if version < 1:
        raise SafetyDatasetError(f"{path}: invalid format_version {version}")
    names = [str(n.decode() if isinstance(n, bytes) else n) for n in np.atleast_1d(attrs["failure_modes"])]
    if names != failure_mode_names():
        raise SafetyDatasetError(
            f"{path}: label columns are {names} but this code's FailureMode order is {failure_mode_names()}; "
            "the labels would be read into the wrong modes -- recollect with `safemimic collect`"
        )
    num_points = int(attrs["num_points"])
    num_pairs, num_episodes = int(attrs["num_pairs"]), int(attrs["num_episodes"])
    for group, rows, committed in (
        (_PAIR_FIELDS, "P", num_pairs),
        (_EPISODE_FIELDS, "E", num_episodes),
    ):
        for name, (dtype, trailing) in group.items():
            want = _describe(name, trailing, dtype, rows)
            if name not in f:
                raise SafetyDatasetError(f"{path}: missing dataset {name!r}, expected {want} -- {_RECOLLECT}")
            ds = f[name]
            if not isinstance(ds, h5py.Dataset):
                raise SafetyDatasetError(f"{path}: {name!r} is a group, expected a dataset {want}")
            if ds.shape[1:] != _expected_shape(trailing, num_points):
                raise SafetyDatasetError(f"{path}: dataset {name!r} has shape {ds.shape}, expected {want}")
            ok = (
                h5py.check_string_dtype(ds.dtype) is not None
                if dtype == _STR
                else ds.dtype == dtype or (name == "points" and ds.dtype == np.float32)
            )
            if not ok:
                raise SafetyDatasetError(f"{path}: dataset {name!r} has dtype {ds.dtype}, expected {want}")
            if ds.shape[0] < committed or (ds.shape[0] > committed and not allow_extra_rows):
                raise SafetyDatasetError(
                    f"{path}: dataset {name!r} has {ds.shape[0]} rows but the file records {committed} "
                    f"({'pairs' if rows == 'P' else 'episodes'}); the file is damaged -- {_RECOLLECT}"
                )
    return _Layout(num_points=num_points, num_pairs=num_pairs, num_episodes=num_episodes)


def _open(path: Path, mode: str, advice: str = _RECOLLECT) -> h5py.File:
    try:
        return h5py.File(path, mode)
    except FileNotFoundError as exc:
        raise SafetyDatasetError(f"{path}: no such file -- {advice}") from exc
    except OSError as exc:
        raise SafetyDatasetError(f"{path}: not a readable HDF5 file ({exc}) -- {advice}") from exc


_FSPACE_NONE = h5py.h5f.FSPACE_STRATEGY_NONE
_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
_STUB_BYTES = 4096  # a file this small holds no episode: an empty dataset's schema alone is larger


def _new_file(path: Path) -> h5py.File:
    """A new, empty HDF5 file at ``path`` that does not reuse freed space (see FILE_SPACE_STRATEGY)."""
    try:
        return h5py.File(path, "w-", fs_strategy=FILE_SPACE_STRATEGY)
    except OSError as exc:
        raise SafetyDatasetError(f"{path}: cannot create the dataset file ({exc})") from exc


def _replaceable(path: Path) -> str | None:
    """Why the existing file ``path`` holds nothing to lose and is made again by :func:`_new_file`, or
    None: it is empty; an HDF5 signature under ``_STUB_BYTES`` that HDF5 cannot open (what a kill during
    :func:`_new_file` leaves); or an HDF5 file with no object and no attribute whose layout reuses freed
    space (made elsewhere). Anything else (another format, a file with content) is not touched."""
    size = path.stat().st_size
    if size == 0:
        return "an empty file"
    with open(path, "rb") as raw:
        if raw.read(len(_HDF5_SIGNATURE)) != _HDF5_SIGNATURE:
            return None
    try:
        f = h5py.File(path, "r")
    except OSError:
        if size < _STUB_BYTES:
            return (
                f"an unreadable {size}-byte HDF5 stub (a collection killed while creating the file, before "
                "any episode)"
            )
        return None
    with f:
        strategy = f.id.get_create_plist().get_file_space_strategy()[0]
        if len(f.keys()) == 0 and len(f.attrs) == 0 and strategy != _FSPACE_NONE:
            return (
                "an empty HDF5 file whose layout reused freed space (which a killed write can turn into "
                "damaged rows)"
            )
    return None


# ---------------------------------------------------------------------------------------------------
# Writer
# ---------------------------------------------------------------------------------------------------


class SafetyDatasetWriter:
    """Append whole episodes to a safety dataset, creating the file if needed.

    Use as a context manager. A collector that resumes skips the seeds in :attr:`episode_seeds`::

        with SafetyDatasetWriter("data/safety.h5") as w:
            for seed in seeds:
                if w.has_episode(seed):
                    continue
                w.write_episode(collect(seed))  # buffered in memory until complete

    One process writes a file at a time (HDF5 locking refuses a second writer). Kill-safety: an
    exception or a signal during :meth:`write_episode` leaves rows past the commit counters, which
    are ignored and truncated on the next open. New files do not reuse freed space
    (:data:`FILE_SPACE_STRATEGY`), so in practice a kill does not damage committed rows (a chunk is
    rewritten in place only as one whole write); in an older file a process
    killed while HDF5 rewrote a compressed chunk that also held committed rows could leave that chunk
    undecodable, and the next open keeps the episodes before it (copied into a fresh file that replaces
    this one, with a warning) so the others are collected again. A crash of the machine while HDF5
    flushes its own metadata can still damage the file beyond that, so long collections should write one
    file per worker.
    """

    def __init__(self, path: str | Path, num_points: int = DEFAULT_NUM_POINTS) -> None:
        self.path = Path(path)
        if num_points < 1:
            raise SafetyDatasetError(f"num_points must be >= 1, got {num_points}")
        if not self.path.exists():
            self.path.parent.mkdir(parents=True, exist_ok=True)
            _new_file(self.path).close()
        elif (why := _replaceable(self.path)) is not None:
            warnings.warn(f"{self.path}: {why} was replaced by a new file", stacklevel=2)
            self.path.unlink()
            _new_file(self.path).close()
        self._file = _open(self.path, "a", _NOT_APPENDABLE)
        try:
            if len(self._file.keys()) == 0 and "format_version" not in self._file.attrs:
                self._create(self._file, num_points)
            layout = _validate(self._file, self.path, allow_extra_rows=True)
            if layout.num_points != num_points:
                raise SafetyDatasetError(
                    f"{self.path}: the file holds clouds of {layout.num_points} points, the writer was asked "
                    f"for {num_points}; write to another file or resample the clouds"
                )
            layout = self._salvage(layout)
            self._truncate_uncommitted(layout)
            self.num_points = layout.num_points
            self.num_pairs = layout.num_pairs
            self.num_episodes = layout.num_episodes
            seeds = self._file["episode_seed"][: self.num_episodes]
            self._seeds: set[int] = {int(s) for s in seeds}
            version = code_version()
            if version != str(self._file.attrs["code_version"]):
                appended = [str(v) for v in np.atleast_1d(self._file.attrs.get("appended_by", []))]
                if version not in appended:
                    self._file.attrs["appended_by"] = np.array([*appended, version], dtype=object)
        except BaseException:
            self._file.close()
            raise

    def set_attrs(self, **attrs: Any) -> None:
        """Write file-level attributes (e.g. the collector's revision) next to the schema's own."""
        for k, v in attrs.items():
            self._file.attrs[k] = v

    @staticmethod
    def _create(f: h5py.File, num_points: int) -> None:
        """The schema's empty datasets and root attributes in the open file ``f``."""
        for group, chunk_rows in ((_PAIR_FIELDS, ROW_CHUNK), (_EPISODE_FIELDS, ROW_CHUNK)):
            for name, (dtype, trailing) in group.items():
                shape = _expected_shape(trailing, num_points)
                rows = POINTS_CHUNK if name == "points" else chunk_rows
                f.create_dataset(
                    name,
                    shape=(0, *shape),
                    maxshape=(None, *shape),
                    dtype=dtype,
                    chunks=(rows, *shape),
                    compression=COMPRESSION,
                    compression_opts=COMPRESSION_LEVEL,
                    shuffle=name == "points",  # byte shuffle helps gzip on float data
                )
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["num_points"] = num_points
        f.attrs["failure_modes"] = np.array(failure_mode_names(), dtype=object)
        f.attrs["proprio_dim"] = PROPRIO_DIM
        f.attrs["action_dim"] = ACTION_DIM
        f.attrs["points_dtype"] = POINTS_DTYPE.name
        f.attrs["code_version"] = code_version()
        f.attrs["created_utc"] = datetime.now(UTC).isoformat(timespec="seconds")
        f.attrs["num_pairs"] = 0
        f.attrs["num_episodes"] = 0
        f.flush()

    def _readable_prefix(self, committed: int, names: Iterable[str]) -> int:
        """Rows ``[0, n)`` of every dataset in ``names`` that read back, n <= ``committed``: the tail
        chunks are read (the last one first) until one decodes. A process killed while HDF5 rewrote a
        compressed chunk that also held committed rows leaves that chunk undecodable."""
        good = committed
        for name in names:
            ds = self._file[name]
            step = int(ds.chunks[0]) if ds.chunks else max(committed, 1)
            end = min(good, committed)
            while end > 0:
                start = (end - 1) // step * step
                try:
                    ds[start:end]
                    break
                except OSError:
                    end = start
            good = min(good, end)
        return good

    def _salvage(self, layout: _Layout) -> _Layout:
        """The committed layout, or, where an interrupted write damaged committed rows, the episodes
        before the damage, copied into a fresh file that replaces this one (the dropped episodes are not
        in ``episode_seeds``, so a resumed collection collects them again, deterministically)."""
        pairs = self._readable_prefix(layout.num_pairs, _PAIR_FIELDS)
        eps = self._readable_prefix(layout.num_episodes, _EPISODE_FIELDS)
        if pairs == layout.num_pairs and eps == layout.num_episodes:
            return layout
        ends = self._file["episode_start"][:eps] + self._file["episode_length"][:eps]
        keep = int(np.searchsorted(ends, pairs, side="right"))  # episodes entirely before the damage
        keep_pairs = int(ends[keep - 1]) if keep else 0
        tmp = self.path.with_name(self.path.name + ".salvage")
        src = self._file
        tmp.unlink(missing_ok=True)  # left by a salvage that was itself interrupted
        with _new_file(tmp) as dst:
            self._create(dst, layout.num_points)
            for key, value in src.attrs.items():
                if key not in ("num_pairs", "num_episodes"):
                    dst.attrs[key] = value
            for group, rows in ((_PAIR_FIELDS, keep_pairs), (_EPISODE_FIELDS, keep)):
                for name in group:
                    dst[name].resize(rows, axis=0)
                    for a in range(0, rows, 4096):  # blocks: a large file is not read at once
                        dst[name][a : min(rows, a + 4096)] = src[name][a : min(rows, a + 4096)]
            dst.attrs["num_pairs"], dst.attrs["num_episodes"] = keep_pairs, keep
        self._file.close()
        tmp.replace(self.path)
        self._file = _open(self.path, "a")
        warnings.warn(
            f"{self.path}: an interrupted write damaged committed rows; kept the first {keep} of "
            f"{layout.num_episodes} episodes ({keep_pairs} pairs), the others will be collected again",
            stacklevel=3,
        )
        return _Layout(layout.num_points, keep_pairs, keep)

    def _truncate_uncommitted(self, layout: _Layout) -> None:
        """Drop rows past the commit counters (left by an interrupted write)."""
        dropped = False
        for group, committed in ((_PAIR_FIELDS, layout.num_pairs), (_EPISODE_FIELDS, layout.num_episodes)):
            for name in group:
                ds = self._file[name]
                if ds.shape[0] > committed:
                    ds.resize(committed, axis=0)
                    dropped = True
        if dropped:
            warnings.warn(
                f"{self.path}: dropped the rows of an episode whose write was interrupted; "
                "it is not in episode_seeds and will be collected again",
                stacklevel=3,
            )
            self._file.flush()

    # -- queries ----------------------------------------------------------------------------------
    @property
    def episode_seeds(self) -> frozenset[int]:
        """Seeds of the episodes committed to the file (skip these when resuming)."""
        return frozenset(self._seeds)

    def has_episode(self, seed: int) -> bool:
        return int(seed) in self._seeds

    # -- writing ----------------------------------------------------------------------------------
    def write_episode(self, episode: Episode) -> int:
        """Append one complete episode atomically; return its row in the per-episode datasets.

        Raises:
            DuplicateEpisodeError: the seed is already in the file.
            SafetyDatasetError: an array has the wrong shape or values (nothing is written).
        """
        if self._file is None or not self._file.id.valid:
            raise SafetyDatasetError(f"{self.path}: the writer is closed")
        seed = int(episode.seed)
        if seed in self._seeds:
            raise DuplicateEpisodeError(
                f"{self.path}: episode seed {seed} is already in the file; skip seeds in writer.episode_seeds"
            )
        checked = _check_episode(episode, self.num_points)
        t = episode.num_pairs
        p0, e = self.num_pairs, self.num_episodes
        f = self._file
        try:
            # 1. pair rows, 2. episode row, 3. commit counters (what readers trust), 4. flush.
            for name, values in checked.arrays.items():
                f[name].resize(p0 + t, axis=0)
                f[name][p0 : p0 + t] = values
            f["episode"].resize(p0 + t, axis=0)
            f["episode"][p0 : p0 + t] = np.full(t, e, dtype=np.int64)
            row = {
                "episode_seed": seed,
                "scene_family": episode.scene_family,
                "scene_params": checked.params_json,
                "goal_reached": bool(episode.goal_reached),
                "episode_start": p0,
                "episode_length": t,
            }
            for name, value in row.items():
                f[name].resize(e + 1, axis=0)
                f[name][e] = value
            f.attrs["num_pairs"] = p0 + t
            f.attrs["num_episodes"] = e + 1
            f.flush()
        except BaseException:
            # Roll back what can be rolled back; rows past the counters are ignored anyway.
            try:
                f.attrs["num_pairs"] = p0
                f.attrs["num_episodes"] = e
                self._truncate_uncommitted(_Layout(self.num_points, p0, e))
            except Exception:  # noqa: BLE001 - the original error is the one to report
                pass
            raise
        self.num_pairs, self.num_episodes = p0 + t, e + 1
        self._seeds.add(seed)
        return e

    def close(self) -> None:
        if self._file.id.valid:
            self._file.flush()
            self._file.close()

    def __enter__(self) -> SafetyDatasetWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ---------------------------------------------------------------------------------------------------
# Reader
# ---------------------------------------------------------------------------------------------------


def episode_split_key(episode_seed: int, split_seed: int) -> float:
    """Deterministic uniform number in [0, 1) for an episode: its place in the train/held-out split.

    A hash of the episode's seed rather than a shuffle of the rows, so that appending episodes to a
    file never moves an existing episode from one split to the other.
    """
    digest = hashlib.blake2b(f"{split_seed}:{episode_seed}".encode(), digest_size=8).digest()
    return int.from_bytes(digest, "big") / 2.0**64


def heldout_mask(
    episode_seeds: Sequence[int] | np.ndarray, heldout_fraction: float, split_seed: int
) -> np.ndarray:
    """(E,) bool: which episodes are held out. Episodes with key < fraction are held out; if that
    leaves the held-out or the training side empty while there are >= 2 episodes, the episode with the
    smallest (largest) key is moved so that each side has at least one. A single episode is never held
    out (it is all the training data there is)."""
    if not 0.0 <= heldout_fraction < 1.0:
        raise ValueError(f"heldout_fraction must lie in [0, 1), got {heldout_fraction}")
    keys = np.array([episode_split_key(int(s), split_seed) for s in episode_seeds], dtype=np.float64)
    mask = keys < heldout_fraction
    if keys.shape[0] < 2:
        return np.zeros(keys.shape[0], dtype=bool)
    if heldout_fraction > 0:
        if not mask.any():
            mask[np.argmin(keys)] = True
        if mask.all():
            mask[np.argmax(keys)] = False
    return mask


class SafetyBatch(NamedTuple):
    """A batch of B pairs as numpy arrays (points float32 base frame m, labels uint8)."""

    points: np.ndarray  # (B, N, 3) float32
    points_valid: np.ndarray  # (B,) int64
    proprio: np.ndarray  # (B, PROPRIO_DIM) float32
    action: np.ndarray  # (B, ACTION_DIM) float32
    labels: np.ndarray  # (B, K) uint8


class SafetyDataset(Dataset[dict[str, torch.Tensor]]):
    """One split of a safety dataset, loaded into memory (points stay float16: P x N x 6 bytes).

    Args:
        path: HDF5 file written by :class:`SafetyDatasetWriter`.
        split: "train", "heldout" or "all"; the split is by episode (see :func:`heldout_mask`).
        heldout_fraction: share of episodes held out (by a hash of their seed, so stable under appends).
        split_seed: seed of the split.
        scene_families: keep only episodes of these families, e.g. ``["navigation"]`` or
            ``["task:store_in_drawer"]`` (None: all).

    Raises:
        SafetyDatasetError: missing file, wrong schema, or an empty held-out split.
    """

    def __init__(
        self,
        path: str | Path,
        split: Split = "all",
        heldout_fraction: float = 0.1,
        split_seed: int = 0,
        scene_families: Iterable[str] | None = None,
    ) -> None:
        self.path = Path(path)
        self.paths: tuple[Path, ...] = (self.path,)  # the files the pairs come from (several: concat)
        if split not in ("train", "heldout", "all"):
            raise ValueError(f"split must be 'train', 'heldout' or 'all', got {split!r}")
        self.split = split
        families = None if scene_families is None else set(scene_families)
        if families is not None and not all(is_scene_family(x) for x in families):
            bad = sorted(x for x in families if not is_scene_family(x))
            raise ValueError(f"unknown scene families {bad}; use {SCENE_FAMILIES} or 'task:<name>'")
        with _open(self.path, "r") as f:
            layout = _validate(f, self.path, allow_extra_rows=True)
            e = layout.num_episodes
            seeds = f["episode_seed"][:e].astype(np.int64)
            fam = np.array([_to_str(x) for x in f["scene_family"][:e]], dtype=object)
            starts = f["episode_start"][:e].astype(np.int64)
            lengths = f["episode_length"][:e].astype(np.int64)
            episode = f["episode"][: layout.num_pairs].astype(np.int64)
            if (
                e
                and (starts[0] != 0 or np.any(starts[1:] != (starts + lengths)[:-1]))
                or int(lengths.sum()) != layout.num_pairs
            ):
                raise SafetyDatasetError(
                    f"{self.path}: episode_start / episode_length do not tile the {layout.num_pairs} pairs "
                    f"-- the file is damaged; {_RECOLLECT}"
                )
            if not np.array_equal(episode, np.repeat(np.arange(e), lengths)):
                raise SafetyDatasetError(
                    f"{self.path}: dataset 'episode' disagrees with episode_start / episode_length"
                )
            if len(set(seeds.tolist())) != e:
                raise SafetyDatasetError(f"{self.path}: dataset 'episode_seed' has duplicate seeds")

            keep = np.ones(e, dtype=bool)
            if families is not None:
                keep &= np.isin(fam, list(families))
            if split != "all":
                held = heldout_mask(seeds, heldout_fraction, split_seed)
                if split == "heldout" and not held.any():
                    raise SafetyDatasetError(
                        f"{self.path}: no held-out episode ({e} episode(s), "
                        f"heldout_fraction={heldout_fraction}); use --split all, or collect more episodes"
                    )
                keep &= held if split == "heldout" else ~held
            self.episode_rows = np.flatnonzero(keep)  # rows of the kept episodes in the file
            num_rows = int(lengths[self.episode_rows].sum())
            self.num_points = layout.num_points
            self.episode_seeds = seeds[self.episode_rows]
            self.scene_family = fam[self.episode_rows]
            self.goal_reached = f["goal_reached"][:e].astype(bool)[self.episode_rows]
            self.scene_params = [json.loads(_to_str(f["scene_params"][i])) for i in self.episode_rows]
            self.attrs = {k: _attr(v) for k, v in f.attrs.items()}

            def read(name: str) -> np.ndarray:
                ds = f[name]
                if num_rows == 0:
                    return np.zeros((0, *ds.shape[1:]), dtype=ds.dtype)
                parts = [ds[starts[i] : starts[i] + lengths[i]] for i in self.episode_rows]
                return np.concatenate(parts, axis=0)

            self.points = read("points").astype(POINTS_DTYPE, copy=False)  # (P, N, 3) float16
            self.points_valid = read("points_valid").astype(np.int64)  # (P,)
            self.proprio = read("proprio").astype(np.float32)  # (P, PROPRIO_DIM)
            self.action = read("action").astype(np.float32)  # (P, ACTION_DIM)
            self.labels = read("labels").astype(np.uint8)  # (P, K)
            self.step = read("step").astype(np.int64)  # (P,)
            # Index, within this split, of each pair's episode (0..len(episode_rows)-1).
            self.episode = np.repeat(np.arange(self.episode_rows.shape[0]), lengths[self.episode_rows])
        if np.any(self.labels > 1):
            raise SafetyDatasetError(f"{self.path}: dataset 'labels' holds values other than 0 and 1")

    @classmethod
    def concat(cls, parts: Sequence[SafetyDataset]) -> SafetyDataset:
        """One dataset of the pairs of ``parts`` in order (e.g. the same split of several files).

        Raises:
            SafetyDatasetError: no part, clouds of different sizes, or an episode seed in two parts
                (the same file given twice).
        """
        if not parts:
            raise SafetyDatasetError("no dataset to concatenate; give at least one file")
        if len(parts) == 1:
            return parts[0]
        sizes = {p.num_points for p in parts}
        if len(sizes) != 1:
            names = ", ".join(f"{p.path} ({p.num_points})" for p in parts)
            raise SafetyDatasetError(f"the files' clouds differ in size: {names}; collect them alike")
        seeds = np.concatenate([p.episode_seeds for p in parts])
        if len(set(seeds.tolist())) != seeds.shape[0]:
            raise SafetyDatasetError(
                "an episode appears in two of the files (" + ", ".join(str(p.path) for p in parts) + "); "
                "give each file once, each from its own collection seed"
            )
        out = cls.__new__(cls)
        out.path = parts[0].path
        out.paths = tuple(q for p in parts for q in p.paths)
        out.split = parts[0].split
        out.num_points = parts[0].num_points
        out.episode_rows = np.concatenate([p.episode_rows for p in parts])
        out.episode_seeds = seeds
        out.scene_family = np.concatenate([p.scene_family for p in parts])
        out.goal_reached = np.concatenate([p.goal_reached for p in parts])
        out.scene_params = [x for p in parts for x in p.scene_params]
        out.attrs = dict(parts[0].attrs)
        for name in ("points", "points_valid", "proprio", "action", "labels", "step"):
            setattr(out, name, np.concatenate([getattr(p, name) for p in parts], axis=0))
        offsets = np.cumsum([0] + [p.num_episodes for p in parts[:-1]])
        out.episode = np.concatenate([p.episode + o for p, o in zip(parts, offsets, strict=True)])
        return out

    def __len__(self) -> int:
        return int(self.labels.shape[0])

    @property
    def num_episodes(self) -> int:
        return int(self.episode_rows.shape[0])

    def positive_rate(self) -> np.ndarray:
        """(K,) fraction of pairs labelled as each failure (NaN for an empty split)."""
        if len(self) == 0:
            return np.full(NUM_FAILURE_MODES, math.nan)
        return self.labels.mean(axis=0, dtype=np.float64)

    def batch(self, index: np.ndarray | Sequence[int]) -> SafetyBatch:
        """The pairs at ``index`` (B,) as numpy arrays."""
        i = np.asarray(index, dtype=np.int64)
        return SafetyBatch(
            points=self.points[i].astype(np.float32),
            points_valid=self.points_valid[i],
            proprio=self.proprio[i],
            action=self.action[i],
            labels=self.labels[i],
        )

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        """Pair ``i`` as tensors: points (N, 3) float32, points_valid () int64, proprio (22,),
        action (10,) float32, labels (K,) int64."""
        return {
            "points": torch.from_numpy(self.points[i].astype(np.float32)),
            "points_valid": torch.tensor(int(self.points_valid[i])),
            "proprio": torch.from_numpy(self.proprio[i].copy()),
            "action": torch.from_numpy(self.action[i].copy()),
            "labels": torch.from_numpy(self.labels[i].astype(np.int64)),
        }

    def __repr__(self) -> str:
        where = str(self.path) if len(self.paths) == 1 else " + ".join(str(p) for p in self.paths)
        return (
            f"SafetyDataset({where!r}, split={self.split!r}: {len(self)} pairs, {self.num_episodes} episodes)"
        )


def _to_str(x: Any) -> str:
    return x.decode("utf-8") if isinstance(x, bytes) else str(x)


def _attr(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return [_attr(x) for x in v.tolist()]
    if isinstance(v, bytes):
        return v.decode("utf-8")
    if isinstance(v, np.generic):
        return v.item()
    return v


def read_scene_families(path: str | Path) -> frozenset[str]:
    """The scene families of the committed episodes of a dataset file (empty if it does not exist)."""
    p = Path(path)
    if not p.exists():
        return frozenset()
    with _open(p, "r") as f:
        layout = _validate(f, p, allow_extra_rows=True)
        return frozenset(_to_str(x) for x in f["scene_family"][: layout.num_episodes])


def read_episode_seeds(path: str | Path, scene_families: Iterable[str] | None = None) -> frozenset[int]:
    """Seeds of the committed episodes of a dataset file (empty if the file does not exist), only those
    of ``scene_families`` when given."""
    p = Path(path)
    if not p.exists():
        return frozenset()
    with _open(p, "r") as f:
        layout = _validate(f, p, allow_extra_rows=True)
        seeds = f["episode_seed"][: layout.num_episodes]
        if scene_families is None:
            return frozenset(int(s) for s in seeds)
        keep = set(scene_families)
        fams = [_to_str(x) for x in f["scene_family"][: layout.num_episodes]]
        return frozenset(int(s) for s, fam in zip(seeds, fams, strict=True) if fam in keep)
