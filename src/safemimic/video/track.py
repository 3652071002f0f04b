"""The human track file: what a body/hand tracker extracts from one third-person demonstration video.

A :class:`HumanTrack` is what the parser reads. It can be written by the simulated demonstrator of
this project, by :mod:`safemimic.video.synthetic`, or by an adapter around a real tracker (HaMeR /
SLAHMR body and hand tracking, a hand-object contact detector, an object detector with depth).
The on-disk layout (HDF5, one file per video) is documented in ``docs/human_track.md``; the summary:

World frame ``W``: the floor frame of the third-person camera, z up, metres, radians. ``T`` frames,
``M`` detected objects, ``K`` keyframes.

=============================  ============  ===================================================
dataset / attribute            shape, dtype  meaning
=============================  ============  ===================================================
``/`` attr ``format_version``  int           :data:`FORMAT_VERSION`
``/`` attr ``fps``             float         nominal frame rate (30 by default)
``/timestamps``                (T,) f8       seconds, strictly increasing
``/human/hip``                 (T, 4) f8     hip x, y, z, yaw in W (yaw = facing direction)
``/human/wrist``               (T, 7) f8     right wrist position (3) + quaternion wxyz (4) in W
``/human/contact``             (T,) f8       hand-object contact probability in [0, 1]
``/human/contact_object``      (T,) i4       optional: index of the object in contact, or -1
``/objects/names``             (M,) str      unique detection names (e.g. ``cup``, ``mug_2``)
``/objects/categories``        (M,) str      detector class (e.g. ``cup``, ``shelf``, ``drawer``)
``/objects/articulated``       (M,) bool     True for objects with a moving part
``/objects/positions``         (M, T, 3) f8  object (for articulated: fixed body) position in W,
                                             NaN where not detected
``/objects/part_positions``    (M, T, 3) f8  optional: moving part (handle) position, NaN if none
``/objects/extents``           (M, 3) f8     optional: axis-aligned box size (m), NaN if unknown
``/keyframes/rgb``             (K,H,W,3) u1  optional RGB keyframes
``/keyframes/depth``           (K, H, W) f4  optional depth (m) of the keyframes
``/keyframes/frame_index``     (K,) i8       frame of each keyframe, increasing, in [0, T)
``/metadata`` attrs            scalars       task, style, layout, seed, noise_* ... (free)
``/ground_truth/*``            (S,) ...      optional ground-truth segments (evaluation only)
=============================  ============  ===================================================

The parser never reads ``/ground_truth`` or ``/metadata``: they exist for evaluation and provenance.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from safemimic.video.geometry import quat_mul, quat_normalize, rotvec_to_quat, wrap_angle
from safemimic.video.segment import LabelError, ParsedSegment

FORMAT_VERSION = 1
SUPPORTED_VERSIONS: tuple[int, ...] = (1,)
DEFAULT_FPS = 30.0
_QUAT_TOL = 1e-3
_DOC = "see docs/human_track.md"

MetaValue = str | int | float | bool


class TrackFormatError(ValueError):
    """A human track that cannot be read or is inconsistent; the message says what to fix."""


def _frames_list(mask: np.ndarray, limit: int = 8) -> str:
    idx = np.flatnonzero(mask)
    head = ", ".join(str(int(i)) for i in idx[:limit])
    return f"[{head}{', ...' if len(idx) > limit else ''}] ({len(idx)} in all)"


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class HumanTrack:
    """One parsed-ready human demonstration (see the module docstring for frames and units).

    Arrays are copied and made read-only on construction, and everything is validated: a bad
    argument raises :class:`TrackFormatError` saying what is wrong.

    Attributes:
        timestamps: (T,) seconds, strictly increasing.
        hip: (T, 4) hip x, y, z (m) and yaw (rad) in the camera floor frame W.
        wrist: (T, 7) right wrist position (m) and unit quaternion wxyz in W.
        contact: (T,) hand-object contact probability in [0, 1].
        object_names: (M,) unique names of the detected objects (distractors included).
        object_categories: (M,) detector classes.
        object_articulated: (M,) bool.
        object_positions: (M, T, 3) positions in W, NaN where undetected. For articulated objects
            this is the fixed body (cabinet, fridge) and the moving part is in ``object_part_positions``.
        object_part_positions: optional (M, T, 3) moving-part (handle) positions, NaN where none.
        object_extents: optional (M, 3) axis-aligned box sizes in W (m), NaN rows if unknown.
        contact_object: optional (T,) int index into the objects of the object in contact, -1 if none.
        keyframes: optional (K, H, W, 3) uint8 RGB images.
        keyframe_indices: (K,) frame of each keyframe (required with ``keyframes``).
        keyframe_depth: optional (K, H, W) float32 depth in m (needs ``keyframes``).
        fps: nominal frame rate.
        metadata: free scalar attributes (task, style, layout, seed, noise parameters, ...).
        ground_truth: optional ground-truth segments (for the accuracy harness only).
        format_version: the format version the track follows.
    """

    timestamps: np.ndarray
    hip: np.ndarray
    wrist: np.ndarray
    contact: np.ndarray
    object_names: tuple[str, ...]
    object_categories: tuple[str, ...]
    object_articulated: np.ndarray
    object_positions: np.ndarray
    object_part_positions: np.ndarray | None = None
    object_extents: np.ndarray | None = None
    contact_object: np.ndarray | None = None
    keyframes: np.ndarray | None = None
    keyframe_indices: np.ndarray | None = None
    keyframe_depth: np.ndarray | None = None
    fps: float = DEFAULT_FPS
    metadata: Mapping[str, MetaValue] = field(default_factory=dict)
    ground_truth: tuple[ParsedSegment, ...] | None = None
    format_version: int = FORMAT_VERSION

    def __post_init__(self) -> None:
        s = object.__setattr__
        s(self, "timestamps", _readonly(np.asarray(self.timestamps, dtype=np.float64)))
        s(self, "hip", _readonly(np.asarray(self.hip, dtype=np.float64)))
        s(self, "wrist", _readonly(np.asarray(self.wrist, dtype=np.float64)))
        s(self, "contact", _readonly(np.asarray(self.contact, dtype=np.float64)))
        s(self, "object_names", tuple(str(n) for n in self.object_names))
        s(self, "object_categories", tuple(str(c) for c in self.object_categories))
        s(self, "object_articulated", _readonly(np.asarray(self.object_articulated, dtype=bool).reshape(-1)))
        s(self, "object_positions", _readonly(np.asarray(self.object_positions, dtype=np.float64)))
        for name, dtype in (
            ("object_part_positions", np.float64),
            ("object_extents", np.float64),
            ("keyframe_depth", np.float32),
        ):
            v = getattr(self, name)
            if v is not None:
                s(self, name, _readonly(np.asarray(v, dtype=dtype)))
        if self.contact_object is not None:
            co = np.asarray(self.contact_object)
            if not np.issubdtype(co.dtype, np.integer):
                raise TrackFormatError(
                    f"contact_object must hold integers (object index or -1), got {co.dtype}"
                )
            s(self, "contact_object", _readonly(co.astype(np.int32)))
        if self.keyframes is not None:
            kf = np.asarray(self.keyframes)
            if kf.dtype != np.uint8:
                raise TrackFormatError(f"keyframes must be uint8 RGB (K, H, W, 3), got dtype {kf.dtype}")
            s(self, "keyframes", _readonly(kf))
        if self.keyframe_indices is not None:
            ki = np.asarray(self.keyframe_indices)
            if ki.size and not np.issubdtype(ki.dtype, np.integer):
                raise TrackFormatError(f"keyframe frame indices must be integers, got {ki.dtype}")
            s(self, "keyframe_indices", _readonly(ki.astype(np.int64)))
        meta: dict[str, MetaValue] = {}
        for k, v in dict(self.metadata).items():
            if isinstance(v, np.generic):
                v = v.item()
            if not isinstance(v, str | int | float | bool):
                raise TrackFormatError(
                    f"metadata {k!r} must be a str, int, float or bool, got {type(v).__name__}; "
                    "encode structured values as JSON strings"
                )
            meta[str(k)] = v
        s(self, "metadata", meta)
        if self.ground_truth is not None:
            s(self, "ground_truth", tuple(self.ground_truth))
        s(self, "fps", float(self.fps))
        s(self, "format_version", int(self.format_version))
        self._validate()

    # -- validation -----------------------------------------------------------------------------
    def _validate(self) -> None:
        if self.format_version not in SUPPORTED_VERSIONS:
            raise TrackFormatError(
                f"format_version {self.format_version} is not supported; this safemimic reads versions "
                f"{list(SUPPORTED_VERSIONS)}; upgrade safemimic or rewrite the file ({_DOC})"
            )
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise TrackFormatError(f"fps must be a positive number, got {self.fps}")
        ts = self.timestamps
        if ts.ndim != 1 or ts.shape[0] < 2:
            raise TrackFormatError(f"timestamps must have shape (T,) with T >= 2 frames, got {ts.shape}")
        n = ts.shape[0]
        _check_finite("timestamps", ts)
        bad = np.diff(ts) <= 0
        if bad.any():
            i = int(np.flatnonzero(bad)[0]) + 1
            raise TrackFormatError(
                f"timestamps must be strictly increasing; frame {i} (t={ts[i]:.4f} s) is not after frame "
                f"{i - 1} (t={ts[i - 1]:.4f} s); sort the frames or drop duplicates"
            )
        _check_shape("hip", self.hip, (n, 4), "x, y, z, yaw")
        _check_finite("hip", self.hip)
        _check_shape("wrist", self.wrist, (n, 7), "x, y, z, qw, qx, qy, qz")
        _check_finite("wrist", self.wrist)
        qn = np.linalg.norm(self.wrist[:, 3:7], axis=1)
        badq = np.abs(qn - 1.0) > _QUAT_TOL
        if badq.any():
            i = int(np.flatnonzero(badq)[0])
            raise TrackFormatError(
                f"wrist quaternions must have unit norm; frame {i} has norm {qn[i]:.4f} (frames "
                f"{_frames_list(badq)}); normalize them (wxyz order)"
            )
        _check_shape("contact", self.contact, (n,), "probability per frame")
        _check_finite("contact", self.contact)
        if (self.contact < 0).any() or (self.contact > 1).any():
            badc = (self.contact < 0) | (self.contact > 1)
            raise TrackFormatError(
                f"contact probabilities must lie in [0, 1]; frames {_frames_list(badc)} do not; clip them"
            )
        m = len(self.object_names)
        if len(set(self.object_names)) != m:
            dup = sorted({x for x in self.object_names if self.object_names.count(x) > 1})
            raise TrackFormatError(
                f"object names must be unique; repeated: {dup}; suffix them (e.g. 'mug_2')"
            )
        if any(not x.strip() for x in self.object_names):
            raise TrackFormatError("object names must be non-empty strings")
        if len(self.object_categories) != m:
            raise TrackFormatError(
                f"there are {m} object names but {len(self.object_categories)} categories; "
                "give one category per object"
            )
        if self.object_articulated.shape != (m,):
            raise TrackFormatError(
                f"articulated flags have shape {self.object_articulated.shape}; "
                f"expected ({m},), one per object"
            )
        _check_shape(
            "object positions", self.object_positions, (m, n, 3), "object, frame, xyz; NaN if undetected"
        )
        if np.isinf(self.object_positions).any():
            raise TrackFormatError("object positions contain inf; use NaN for undetected frames")
        if self.object_part_positions is not None:
            _check_shape("object part positions", self.object_part_positions, (m, n, 3), "object, frame, xyz")
            if np.isinf(self.object_part_positions).any():
                raise TrackFormatError(
                    "object part positions contain inf; use NaN for undetected/absent parts"
                )
        if self.object_extents is not None:
            _check_shape("object extents", self.object_extents, (m, 3), "box size x, y, z per object")
            ext = self.object_extents
            if (np.isfinite(ext) & (ext < 0)).any() or np.isinf(ext).any():
                raise TrackFormatError("object extents must be non-negative sizes in m (NaN if unknown)")
        if self.contact_object is not None:
            _check_shape("contact_object", self.contact_object, (n,), "object index or -1 per frame")
            co = self.contact_object
            badi = (co < -1) | (co >= m)
            if badi.any():
                raise TrackFormatError(
                    f"contact_object must be -1 or an object index in [0, {m}); frames {_frames_list(badi)} "
                    "are out of range"
                )
        self._validate_keyframes(n)
        if self.ground_truth is not None:
            for i, seg in enumerate(self.ground_truth):
                if not isinstance(seg, ParsedSegment):
                    raise TrackFormatError(f"ground_truth[{i}] is {type(seg).__name__}, not a ParsedSegment")
                if seg.end_frame > n:
                    raise TrackFormatError(
                        f"ground-truth segment {i} ({seg.label.text}) ends at frame {seg.end_frame} > T = {n}"
                    )

    def _validate_keyframes(self, n: int) -> None:
        kf, ki, kd = self.keyframes, self.keyframe_indices, self.keyframe_depth
        if kf is None:
            if ki is not None and len(ki) > 0:
                raise TrackFormatError(
                    "keyframe indices given without keyframe images; drop them or add images"
                )
            if kd is not None:
                raise TrackFormatError(
                    "keyframe depth given without RGB keyframes; add the images (K, H, W, 3)"
                )
            return
        if kf.ndim != 4 or kf.shape[3] != 3:
            raise TrackFormatError(f"keyframes must have shape (K, H, W, 3) uint8 RGB, got {kf.shape}")
        k = kf.shape[0]
        if ki is None:
            raise TrackFormatError("keyframes need their frame indices (K,); set keyframe_indices")
        _check_shape("keyframe indices", ki, (k,), "one frame index per keyframe")
        if ((ki < 0) | (ki >= n)).any():
            raise TrackFormatError(f"keyframe indices must lie in [0, {n}); got {ki.tolist()}")
        if (np.diff(ki) <= 0).any():
            raise TrackFormatError(f"keyframe indices must be strictly increasing; got {ki.tolist()}")
        if kd is not None:
            _check_shape("keyframe depth", kd, (k, kf.shape[1], kf.shape[2]), "K, H, W in m")

    # -- convenience ----------------------------------------------------------------------------
    @property
    def num_frames(self) -> int:
        return int(self.timestamps.shape[0])

    @property
    def num_objects(self) -> int:
        return len(self.object_names)

    @property
    def duration(self) -> float:
        return float(self.timestamps[-1] - self.timestamps[0])

    def object_index(self, name: str) -> int:
        """Index of the object called ``name``; raises KeyError listing the names if absent."""
        try:
            return self.object_names.index(name)
        except ValueError:
            raise KeyError(f"no object {name!r} in this track; objects: {list(self.object_names)}") from None

    def replace(self, **changes: Any) -> HumanTrack:
        """A validated copy with some fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    # -- I/O ------------------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write the track to ``path`` (HDF5, overwritten). Returns the path."""
        import h5py

        path = Path(path)
        sdt = h5py.string_dtype(encoding="utf-8")
        with h5py.File(path, "w") as f:
            f.attrs["format_version"] = np.int64(self.format_version)
            f.attrs["fps"] = np.float64(self.fps)
            f.attrs["producer"] = "safemimic.video.track"
            f.create_dataset("timestamps", data=self.timestamps)
            h = f.create_group("human")
            h.create_dataset("hip", data=self.hip)
            h.create_dataset("wrist", data=self.wrist)
            h.create_dataset("contact", data=self.contact)
            if self.contact_object is not None:
                h.create_dataset("contact_object", data=self.contact_object.astype(np.int32))
            o = f.create_group("objects")
            o.create_dataset("names", data=np.array(self.object_names, dtype=object), dtype=sdt)
            o.create_dataset("categories", data=np.array(self.object_categories, dtype=object), dtype=sdt)
            o.create_dataset("articulated", data=self.object_articulated.astype(bool))
            o.create_dataset("positions", data=self.object_positions)
            if self.object_part_positions is not None:
                o.create_dataset("part_positions", data=self.object_part_positions)
            if self.object_extents is not None:
                o.create_dataset("extents", data=self.object_extents)
            if self.keyframes is not None and self.keyframe_indices is not None:
                k = f.create_group("keyframes")
                k.create_dataset("rgb", data=self.keyframes, compression="gzip", compression_opts=4)
                k.create_dataset("frame_index", data=self.keyframe_indices.astype(np.int64))
                if self.keyframe_depth is not None:
                    k.create_dataset(
                        "depth", data=self.keyframe_depth, compression="gzip", compression_opts=4
                    )
            md = f.create_group("metadata")
            for key, val in self.metadata.items():
                md.attrs[key] = val
            if self.ground_truth is not None:
                g = f.create_group("ground_truth")
                gt = self.ground_truth
                g.create_dataset("type", data=np.array([s.type.value for s in gt], dtype=object), dtype=sdt)
                g.create_dataset("verb", data=np.array([s.verb.value for s in gt], dtype=object), dtype=sdt)
                g.create_dataset(
                    "objects",
                    data=np.array([json.dumps(list(s.objects)) for s in gt], dtype=object),
                    dtype=sdt,
                )
                g.create_dataset("start_frame", data=np.array([s.start_frame for s in gt], dtype=np.int64))
                g.create_dataset("end_frame", data=np.array([s.end_frame for s in gt], dtype=np.int64))
        return path

    @classmethod
    def load(cls, path: str | Path) -> HumanTrack:
        """Read and validate a track file; raises :class:`TrackFormatError` saying what to fix."""
        import h5py

        path = Path(path)
        if path.is_dir():
            raise TrackFormatError(f"{path} is a folder; give the path of a human track file (.h5)")
        if not path.is_file():
            raise TrackFormatError(f"{path}: no such file; give the path of a human track (.h5)")
        try:
            f = h5py.File(path, "r")
        except OSError as exc:
            raise TrackFormatError(
                f"{path}: not a readable HDF5 file ({exc}); a human track is an HDF5 file ({_DOC})"
            ) from None
        try:
            with f:
                return cls._from_h5(f, path)
        except TrackFormatError as exc:
            raise TrackFormatError(f"{path}: {exc}") from None
        except (OSError, KeyError, TypeError, ValueError) as exc:
            raise TrackFormatError(
                f"{path}: unreadable track ({type(exc).__name__}: {exc}); {_DOC}"
            ) from None

    @classmethod
    def _from_h5(cls, f: Any, path: Path) -> HumanTrack:
        import h5py

        if "format_version" not in f.attrs:
            raise TrackFormatError(
                "missing root attribute 'format_version'; this is not a SafeMimic human track "
                f"(write it with HumanTrack.save, {_DOC})"
            )
        version = int(f.attrs["format_version"])
        if version not in SUPPORTED_VERSIONS:
            raise TrackFormatError(
                f"format_version {version} is not supported; this safemimic reads versions "
                f"{list(SUPPORTED_VERSIONS)}; upgrade safemimic or rewrite the file"
            )
        fps = float(f.attrs.get("fps", DEFAULT_FPS))

        def req(name: str, what: str) -> np.ndarray:
            if name not in f or not isinstance(f[name], h5py.Dataset):
                raise TrackFormatError(f"missing dataset '/{name}' ({what}); {_DOC}")
            return np.asarray(f[name][()])

        def opt(name: str) -> np.ndarray | None:
            if name not in f:
                return None
            if not isinstance(f[name], h5py.Dataset):
                raise TrackFormatError(f"'/{name}' must be a dataset, found a group")
            return np.asarray(f[name][()])

        def strings(name: str, what: str) -> tuple[str, ...]:
            a = req(name, what)
            return tuple(x.decode("utf-8") if isinstance(x, bytes) else str(x) for x in a.reshape(-1))

        timestamps = req("timestamps", "(T,) seconds")
        hip = req("human/hip", "(T, 4) hip x, y, z, yaw")
        wrist = req("human/wrist", "(T, 7) wrist position + quaternion wxyz")
        contact = req("human/contact", "(T,) contact probability")
        names = strings("objects/names", "(M,) object names")
        cats = strings("objects/categories", "(M,) object categories")
        art = req("objects/articulated", "(M,) bool")
        pos = req("objects/positions", "(M, T, 3) object positions")
        if pos.size == 0 and len(names) == 0:
            pos = pos.reshape(0, len(timestamps), 3)
        kwargs: dict[str, Any] = {}
        rgb = opt("keyframes/rgb")
        if rgb is not None:
            kwargs["keyframes"] = rgb
            kwargs["keyframe_indices"] = req("keyframes/frame_index", "(K,) frame index of each keyframe")
            kwargs["keyframe_depth"] = opt("keyframes/depth")
        md: dict[str, MetaValue] = {}
        if "metadata" in f:
            for k, v in f["metadata"].attrs.items():
                md[k] = (
                    v.decode("utf-8")
                    if isinstance(v, bytes)
                    else v.item()
                    if isinstance(v, np.generic)
                    else v
                )
        gt: tuple[ParsedSegment, ...] | None = None
        if "ground_truth" in f:
            g = f["ground_truth"]
            try:
                verbs = [x.decode() if isinstance(x, bytes) else str(x) for x in g["verb"][()]]
                objs = [json.loads(x.decode() if isinstance(x, bytes) else x) for x in g["objects"][()]]
                starts = g["start_frame"][()]
                ends = g["end_frame"][()]
                gt = tuple(
                    ParsedSegment.from_dict(
                        {
                            "verb": v,
                            "objects": o,
                            "start_frame": int(s),
                            "end_frame": int(e),
                            "source": "ground_truth",
                        }
                    )
                    for v, o, s, e in zip(verbs, objs, starts, ends, strict=True)
                )
            except (KeyError, ValueError, LabelError) as exc:
                raise TrackFormatError(
                    f"'/ground_truth' is malformed ({exc}); it needs datasets verb, objects (JSON lists), "
                    "start_frame, end_frame of equal length"
                ) from None
        return cls(
            timestamps=timestamps,
            hip=hip,
            wrist=wrist,
            contact=contact,
            contact_object=opt("human/contact_object"),
            object_names=names,
            object_categories=cats,
            object_articulated=art,
            object_positions=pos,
            object_part_positions=opt("objects/part_positions"),
            object_extents=opt("objects/extents"),
            fps=fps,
            metadata=md,
            ground_truth=gt,
            format_version=version,
            **kwargs,
        )


def _check_shape(name: str, a: np.ndarray, expected: tuple[int, ...], meaning: str) -> None:
    if a.shape != expected:
        raise TrackFormatError(
            f"{name} has shape {a.shape}; expected {expected} ({meaning}) with T = frames in timestamps"
            + (f", M = {expected[0]} objects" if name.startswith("object") else "")
        )


def _check_finite(name: str, a: np.ndarray) -> None:
    bad = ~np.isfinite(a)
    if bad.any():
        rows = bad.reshape(bad.shape[0], -1).any(axis=1)
        raise TrackFormatError(
            f"{name} has NaN/inf at frames {_frames_list(rows)}; required arrays must be finite: "
            "fill tracker "
            "gaps (hold or interpolate) before writing; only object detections may be NaN"
        )


# -------------------------------------------------------------------------------------------------
# Noise model for synthetic and simulated demonstrations
# -------------------------------------------------------------------------------------------------
DISTRACTOR_CATEGORIES: tuple[str, ...] = (
    "mug",
    "bottle",
    "apple",
    "book",
    "can",
    "plate",
    "sponge",
    "remote",
    "phone",
    "plant",
    "towel",
    "spray_bottle",
)


@dataclass(frozen=True)
class TrackNoise:
    """Tracker-like corruption of a clean track (the demo generators use it; all defaults = clean).

    :meth:`apply` does, in this order (all random draws from ``numpy.random.default_rng(seed)``):

    1. jitter: i.i.d. Gaussian noise per frame on hip x, y, z (``hip_position_std``, m) and yaw
       (``hip_yaw_std``, rad); on wrist position (``wrist_position_std``) and orientation (a random
       rotation vector of std ``wrist_rotation_std`` per axis, applied on the left); on object
       detections (``detection_std``, m; articulated parts too).
    2. distractors: ``num_distractors`` static detections of household categories, each placed at
       0.15-0.8 m from a randomly chosen existing object (height within +-0.1 m of it) and at least
       ``distractor_min_distance`` from every other object. Names are the category, suffixed if taken.
    3. dropouts: each frame is lost by the tracker with probability ``dropout_rate``; on a lost frame
       hip and wrist hold the last tracked value (as a gap-filling tracker would), the contact
       probability is 0.5 (no information), ``contact_object`` is -1 and every detection is NaN.
       Besides, each object detection is missed independently with probability ``detection_miss_rate``.
    4. contact: with probability ``contact_flicker_rate`` per frame the probability flips to ``1 - p``
       (lighting-like detector errors), then Gaussian noise of std ``contact_noise_std`` is added and
       the result clipped to [0, 1]. ``contact_object`` flips to -1 on frames whose contact flipped off.

    The noise parameters and the seed are written into the track's metadata as ``noise_*``.
    """

    hip_position_std: float = 0.0
    hip_yaw_std: float = 0.0
    wrist_position_std: float = 0.0
    wrist_rotation_std: float = 0.0
    detection_std: float = 0.0
    dropout_rate: float = 0.0
    detection_miss_rate: float = 0.0
    contact_flicker_rate: float = 0.0
    contact_noise_std: float = 0.0
    num_distractors: int = 0
    distractor_min_distance: float = 0.12

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not np.isfinite(v) or v < 0:
                raise ValueError(f"TrackNoise.{f.name} must be a finite non-negative number, got {v}")
        for name in ("dropout_rate", "detection_miss_rate", "contact_flicker_rate"):
            if getattr(self, name) > 1:
                raise ValueError(f"TrackNoise.{name} is a probability in [0, 1], got {getattr(self, name)}")

    def to_metadata(self) -> dict[str, MetaValue]:
        return {f"noise_{f.name}": getattr(self, f.name) for f in dataclasses.fields(self)}

    def apply(self, track: HumanTrack, seed: int) -> HumanTrack:
        """A corrupted copy of ``track`` (see the class docstring); deterministic in ``seed``."""
        rng = np.random.default_rng(seed)
        n = track.num_frames
        hip = track.hip.copy()
        wrist = track.wrist.copy()
        pos = track.object_positions.copy()
        parts = None if track.object_part_positions is None else track.object_part_positions.copy()
        # 1. jitter
        hip[:, :3] += rng.normal(0.0, self.hip_position_std, (n, 3)) if self.hip_position_std else 0.0
        if self.hip_yaw_std:
            hip[:, 3] = wrap_angle(hip[:, 3] + rng.normal(0.0, self.hip_yaw_std, n))
        if self.wrist_position_std:
            wrist[:, :3] += rng.normal(0.0, self.wrist_position_std, (n, 3))
        if self.wrist_rotation_std:
            dq = rotvec_to_quat(rng.normal(0.0, self.wrist_rotation_std, (n, 3)))
            wrist[:, 3:] = quat_normalize(quat_mul(dq, wrist[:, 3:]))
        if self.detection_std:
            pos += rng.normal(0.0, self.detection_std, pos.shape)
            if parts is not None:
                parts += rng.normal(0.0, self.detection_std, parts.shape)
        # 2. distractors
        names = list(track.object_names)
        cats = list(track.object_categories)
        art = list(track.object_articulated.tolist())
        extents = None if track.object_extents is None else track.object_extents.copy()
        if self.num_distractors:
            new_pos, new_names, new_cats = self._distractors(track, rng)
            names += new_names
            cats += new_cats
            art += [False] * len(new_names)
            d = new_pos[:, None, :] + (
                rng.normal(0.0, self.detection_std, (len(new_names), n, 3)) if self.detection_std else 0.0
            )
            pos = np.concatenate([pos, np.broadcast_to(d, (len(new_names), n, 3))], axis=0)
            if parts is not None:
                parts = np.concatenate([parts, np.full((len(new_names), n, 3), np.nan)], axis=0)
            if extents is not None:
                extents = np.concatenate([extents, np.full((len(new_names), 3), 0.08)], axis=0)
        # 3. dropouts
        contact = track.contact.copy()
        co = None if track.contact_object is None else track.contact_object.copy()
        if self.dropout_rate:
            lost = rng.random(n) < self.dropout_rate
            lost[0] = False  # a hold needs a first tracked frame
            keep = np.where(~lost, np.arange(n), 0)
            last = np.maximum.accumulate(keep)
            hip = hip[last]
            wrist = wrist[last]
            contact[lost] = 0.5
            pos[:, lost] = np.nan
            if parts is not None:
                parts[:, lost] = np.nan
            if co is not None:
                co[lost] = -1
        if self.detection_miss_rate and pos.shape[0]:
            miss = rng.random(pos.shape[:2]) < self.detection_miss_rate
            pos[miss] = np.nan
        # 4. contact
        if self.contact_flicker_rate:
            flip = rng.random(n) < self.contact_flicker_rate
            contact[flip] = 1.0 - contact[flip]
            if co is not None:
                co[flip & (contact < 0.5)] = -1
        if self.contact_noise_std:
            contact = contact + rng.normal(0.0, self.contact_noise_std, n)
        contact = np.clip(contact, 0.0, 1.0)
        meta = dict(track.metadata)
        meta.update(self.to_metadata())
        meta["noise_seed"] = int(seed)
        return track.replace(
            hip=hip,
            wrist=wrist,
            contact=contact,
            contact_object=co,
            object_names=tuple(names),
            object_categories=tuple(cats),
            object_articulated=np.asarray(art, dtype=bool),
            object_positions=pos,
            object_part_positions=parts,
            object_extents=extents,
            metadata=meta,
        )

    def _distractors(
        self, track: HumanTrack, rng: np.random.Generator
    ) -> tuple[np.ndarray, list[str], list[str]]:
        """(D, 3) static positions, names and categories of the distractor detections."""
        first = np.array([_first_valid(track.object_positions[i]) for i in range(track.num_objects)]).reshape(
            -1, 3
        )
        anchors = first[np.all(np.isfinite(first), axis=1)]
        if len(anchors) == 0:
            anchors = np.array([[track.hip[0, 0] + 1.0, track.hip[0, 1], 0.8]])
        taken = set(track.object_names)
        placed: list[np.ndarray] = []
        names: list[str] = []
        cats: list[str] = []
        for _ in range(self.num_distractors):
            cat = str(rng.choice(DISTRACTOR_CATEGORIES))
            p = None
            for _try in range(50):
                a = anchors[rng.integers(len(anchors))]
                r = rng.uniform(0.15, 0.8)
                th = rng.uniform(-np.pi, np.pi)
                cand = a + np.array([r * np.cos(th), r * np.sin(th), rng.uniform(-0.1, 0.1)])
                others = np.concatenate([anchors, np.array(placed).reshape(-1, 3)], axis=0)
                if np.min(np.linalg.norm(others - cand, axis=1)) >= self.distractor_min_distance:
                    p = cand
                    break
            if p is None:
                p = cand
            name, k = cat, 2
            while name in taken:
                name, k = f"{cat}_{k}", k + 1
            taken.add(name)
            placed.append(p)
            names.append(name)
            cats.append(cat)
        return np.array(placed).reshape(-1, 3), names, cats


def _first_valid(x: np.ndarray) -> np.ndarray:
    """First finite row of (T, 3), or NaN (3,)."""
    ok = np.all(np.isfinite(x), axis=1)
    return x[int(np.argmax(ok))] if ok.any() else np.full(3, np.nan)
