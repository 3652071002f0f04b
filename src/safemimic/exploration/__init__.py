"""Safe exploration with backtracking (paper Sec. III-B, Algorithm 1) and grasp modes."""

from safemimic.exploration.config import ExplorationConfig
from safemimic.exploration.explorer import ExplorationResult, Explorer, SegmentGoal
from safemimic.exploration.grasp_modes import GraspCandidate, GraspModeSampler
from safemimic.exploration.risk import RiskModel, ZeroRisk
from safemimic.exploration.success import PredicateSuccess, SuccessDetector
from safemimic.exploration.trace import Trace

__all__ = [
    "ExplorationConfig",
    "ExplorationResult",
    "Explorer",
    "GraspCandidate",
    "GraspModeSampler",
    "PredicateSuccess",
    "RiskModel",
    "SegmentGoal",
    "SuccessDetector",
    "Trace",
    "ZeroRisk",
]
