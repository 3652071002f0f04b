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


def test_human_monitor_counts_failures_begun_apart_from_those_going_on() -> None:
    """An action in which a failure only went on from before (the undo backing out of a contact) is
    unsafe by the labels but caused nothing; the trace event says so."""
    from types import SimpleNamespace

    from safemimic.evaluation.monitor import HumanMonitor
    from safemimic.world.failure_mode import FailureMode
    from safemimic.world.failures.monitor import ActionSafety, FailureEvent

    ev = FailureEvent(FailureMode.ARM_COLLISION, "finger hit table", 1.0)
    robot = SimpleNamespace(last_safety=ActionSafety())
    mon = HumanMonitor(robot)  # type: ignore[arg-type]
    seq = [
        ActionSafety({FailureMode.ARM_COLLISION: ev}, {FailureMode.ARM_COLLISION: ev}),  # began
        ActionSafety({FailureMode.ARM_COLLISION: ev}, {}),  # went on (the undo)
        ActionSafety(),
    ]
    events = []
    for s in seq:
        robot.last_safety = s
        events.append({"type": "execute"})
        mon(events[-1])
    assert (mon.executed, mon.unsafe, mon.caused) == (3, 2, 1)
    assert events[1].get("carried_over") is True and "carried_over" not in events[0]
    robot.last_safety = seq[0]
    mon.check_last()
    assert (mon.unsafe, mon.caused) == (3, 2)


def test_the_oracle_is_a_diagnostic_outside_the_paper_grid() -> None:
    """``--methods all`` runs the paper's six; the oracle runs only when named, with its own label."""
    from safemimic.evaluation.methods import DIAGNOSTIC_METHODS, LABELS, METHODS

    assert "safemimic_oracle" in DIAGNOSTIC_METHODS and "safemimic_oracle" not in METHODS
    assert set(METHODS + DIAGNOSTIC_METHODS) == set(LABELS)
