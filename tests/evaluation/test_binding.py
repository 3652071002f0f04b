"""Binding a task's plan to what the explorer runs."""

from __future__ import annotations

import numpy as np

from safemimic.evaluation.binding import prepare_trial


def test_a_place_is_bound_to_the_carried_object_and_the_targets_seen_reference(tmp_path) -> None:
    trial = prepare_trial("store_in_drawer", 0, cache=tmp_path)
    m = trial.robot.model
    for goal, ps in zip(trial.goals, trial.plan.segments, strict=True):
        if "place(" not in goal.name:
            assert goal.human_place_offset is None and goal.carried_body == -1 and not goal.place_ref_geoms
            continue
        np.testing.assert_array_equal(goal.human_place_offset, ps.place_offset_body)
        assert m.body(goal.carried_body).name == "item"
        assert [m.geom(g).name for g in goal.place_ref_geoms] == [
            "cabinet_drawer_handle"
        ]  # articulated: its handle
