"""The baselines' executors."""

from safemimic.evaluation.methods import DirectExecutor
from safemimic.evaluation.monitor import HumanMonitor
from safemimic.exploration import ExplorationConfig, PredicateSuccess
from safemimic.exploration.risk import ZeroRisk
from tests.exploration.toy import ToyRobot


def test_direct_execution_has_no_sensed_failure_reflex() -> None:
    """Direct execution runs the plan as parsed, the grasp's own steps included: the reflex that ends a
    grasp attempt sensed failing is SafeMimic's, so the baseline runs without it whatever the config."""
    robot = ToyRobot()
    cfg = ExplorationConfig(sensed_failure_reflex=True)
    dx = DirectExecutor(
        robot,
        ZeroRisk(),
        PredicateSuccess({}),
        cfg,
        monitor=HumanMonitor.__new__(HumanMonitor),
        use_sqf=False,
    )
    assert dx.config.sensed_failure_reflex is False
    assert cfg.sensed_failure_reflex is True  # the caller's config is left as it was
