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


def test_the_kinematic_check_belongs_to_the_safety_layer() -> None:
    """Direct execution has the kinematic check only with the SQF, and never the reachability filter
    (its grasp is the closest of all candidates, as the human's plan has it)."""
    for use_sqf in (False, True):
        dx = DirectExecutor(
            ToyRobot(),
            ZeroRisk(),
            PredicateSuccess({}),
            ExplorationConfig(),
            monitor=HumanMonitor.__new__(HumanMonitor),
            use_sqf=use_sqf,
        )
        assert dx.config.kinematic_check is use_sqf
        assert dx.config.grasp_reach_filter is False
