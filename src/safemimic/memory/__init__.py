"""Policy memory (paper Sec. III-C): learn successful grasps and action sequences from exploration, and
bias later exploration with them (Algorithm 1's pi_mem). See ``docs/memory.md``."""

from safemimic.memory.augment import AugmentConfig, Transform, augment
from safemimic.memory.dataset import (
    FirstSuccess,
    MemoryRecord,
    SegmentStartRecorder,
    extract_segments,
    first_success,
    load_records,
    post_grasp_scope,
    records_from_trace,
    save_records,
    segment_text,
    segment_texts,
)
from safemimic.memory.model import HashEncoder, MemoryConfig, MemoryNet, MiniLMEncoder, TextEmbedder
from safemimic.memory.policy import PolicyMemory, UnknownSegmentError, apply_memory
from safemimic.memory.train import (
    MemoryCheckpointError,
    MemoryTrainConfig,
    load_memory,
    save_memory,
    train_memory,
)

__all__ = [
    "AugmentConfig",
    "FirstSuccess",
    "HashEncoder",
    "MemoryCheckpointError",
    "MemoryConfig",
    "MemoryNet",
    "MemoryRecord",
    "MemoryTrainConfig",
    "MiniLMEncoder",
    "PolicyMemory",
    "SegmentStartRecorder",
    "TextEmbedder",
    "Transform",
    "UnknownSegmentError",
    "apply_memory",
    "augment",
    "extract_segments",
    "first_success",
    "load_memory",
    "load_records",
    "post_grasp_scope",
    "records_from_trace",
    "save_memory",
    "save_records",
    "segment_text",
    "segment_texts",
    "train_memory",
]
