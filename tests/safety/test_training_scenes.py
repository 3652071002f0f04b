"""Training scenes: build and reset for several seeds, randomization changes the parameters, and the
collection never imports the evaluation tasks."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from safemimic.safety.training_scenes import FAMILIES, make_scene
from safemimic.world.robot.training_sim import TrainingSim

SRC = Path(__file__).resolve().parents[2] / "src" / "safemimic"


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_scenes_build_reset_and_randomize(family: str) -> None:
    params = []
    for seed in range(3):
        scene = make_scene(family)
        sim = TrainingSim(scene, seed=seed)
        obs = sim.reset(seed)
        assert obs.points.shape == (1024, 3)
        assert np.all(np.isfinite(obs.points))
        assert scene.params["family"] == family
        json.dumps(scene.params)  # JSON-serialisable (stored per episode)
        assert scene.layout is not None
        assert not scene.goal_reached(sim.model, sim.data, sim.holding)  # nothing achieved at reset
        params.append(json.dumps(scene.params, sort_keys=True))
    assert len(set(params)) == 3, "different seeds must give different scenes"
    again = make_scene(family)
    TrainingSim(again, seed=0)
    assert json.dumps(again.params, sort_keys=True) == params[0], "the same seed must give the same scene"


def test_unknown_family_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown scene family"):
        make_scene("kitchen")


def test_collection_never_imports_task_scenes() -> None:
    """Running episodes loads no evaluation task module beyond what ``import safemimic`` itself loads
    (the package registers its gym environments, which may load the task registry: not collection's
    doing), and the training worlds hold only training-scene bodies."""
    code = (
        "import sys\n"
        "import safemimic\n"
        "base = {m for m in sys.modules if m.startswith('safemimic.tasks')}\n"
        "from safemimic.safety.collect import CollectConfig, run_episode\n"
        "cfg = CollectConfig(max_states={'articulated': 1, 'pick_place': 1, 'navigation': 1, 'carry': 1})\n"
        "for fam in ('articulated', 'pick_place', 'navigation', 'carry'):\n"
        "    run_episode(fam, 1, cfg)\n"
        "import safemimic.cli.collect, safemimic.safety.planner, safemimic.safety.training_scenes\n"
        "now = {m for m in sys.modules if m.startswith('safemimic.tasks')}\n"
        "print(','.join(sorted(now - base)))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    assert out.stdout.strip() == "", f"collection imported task modules: {out.stdout.strip()}"
    for path in [
        *(SRC / "safety" / "training_scenes").glob("*.py"),
        SRC / "safety" / "collect.py",
        SRC / "safety" / "planner.py",
    ]:
        text = path.read_text()
        assert "safemimic.tasks" not in text.replace("never imports ``safemimic.tasks``", "").replace(
            "(``safemimic.tasks``)", ""
        ), f"{path.name} mentions safemimic.tasks"


def test_carry_planner_puts_the_object_in_the_hand_and_drives() -> None:
    """The carry set-up (a planned posture, the object between the fingers, the grip) leaves the object
    held, the goal needs it held, and the nominal steps after the set-up are base motions."""
    from safemimic.safety.planner import PlannerConfig, make_planner
    from safemimic.safety.training_scenes import CarryScene
    from safemimic.safety.training_scenes.carry import CarryConfig

    assert isinstance(make_scene("carry"), CarryScene)
    held = 0
    for seed in range(3):
        scene = CarryScene(CarryConfig(empty_hand=0.0))  # every episode grips (the default: 70 %)
        sim = TrainingSim(scene, seed=seed)
        sim.reset(seed)
        planner = make_planner(scene, sim, np.random.default_rng(seed), PlannerConfig(nav_reckless=0.0))
        step = planner.next_step()
        assert step is not None
        while step is not None and step.joints is not None:  # the carry posture (another if rejected)
            sim.move_joints(step.joints)
            step = planner.next_step()
        assert step is not None and step.action is not None and step.action.moves_base
        assert scene.params["gripped"] == (sim.holding == sim.model.body(scene.held.body).id)
        held += int(scene.params["gripped"])
        # The goal holds only at the goal and with the object in the hand.
        assert scene.layout is not None
        sim.data.qpos[sim.model.joint("base_x").qposadr[0]] = scene.layout.goal[0]
        sim.data.qpos[sim.model.joint("base_y").qposadr[0]] = scene.layout.goal[1]
        obj = sim.model.body(scene.held.body).id
        assert scene.goal_reached(sim.model, sim.data, obj)
        assert not scene.goal_reached(sim.model, sim.data, -1)
    assert held >= 2, "the grip should take in most episodes"


def test_carry_set_up_resting_in_a_failure_is_redone_or_the_episode_given_up() -> None:
    """A drive starts only from a set-up that rests clear of every failure: a posture whose arm or
    object rests in the furniture is replaced by another (seed 28: the second posture holds the object
    clear), and after ``setup_attempts`` the episode ends before its first pair (seeds 5 and 7: the left
    arm or the right arm rests on a piece of furniture whatever the posture)."""
    from safemimic.safety.planner import PlannerConfig, make_planner
    from safemimic.safety.training_scenes import CarryScene
    from safemimic.safety.training_scenes.carry import CarryConfig

    given_up = redone = 0
    for seed in (*range(8), 28):
        scene = CarryScene(CarryConfig(empty_hand=0.0))  # the draw is the scene's last: layouts as before
        sim = TrainingSim(scene, seed=seed)
        sim.reset(seed)
        planner = make_planner(scene, sim, np.random.default_rng(seed), PlannerConfig(nav_reckless=0.0))
        step = planner.next_step()
        moves = 0
        while step is not None and step.joints is not None:
            sim.move_joints(step.joints)
            moves += 1
            step = planner.next_step()
        rejected = scene.params.get("setup_rejected", 0)
        assert moves <= scene.carry_config.setup_attempts
        if step is None:
            given_up += 1
            assert rejected == scene.carry_config.setup_attempts
            assert planner.next_step() is None
            assert scene.params["gripped"] is False  # a given-up episode claims no grip
        else:
            assert step.action is not None and step.action.moves_base
            assert not sim.last_safety.unsafe, sim.last_safety.describe()
            assert rejected < scene.carry_config.setup_attempts
            if rejected:
                redone += 1
                assert scene.params["gripped"] and sim.holding == sim.model.body(scene.held.body).id
    assert given_up >= 1 and redone >= 1, "these seeds include set-ups given up and set-ups redone"


def test_navigation_start_resting_in_a_failure_gives_the_episode_up() -> None:
    """A navigation layout whose piece of furniture beside the base meets a gripper of the home posture
    (seeds 5 and 7) gives no pairs; one that starts clear (seed 8) drives."""
    from safemimic.safety import collect as C
    from safemimic.safety.planner import PlannerConfig, make_planner

    for seed, clear in ((5, False), (7, False), (8, True)):
        scene = make_scene("navigation")
        sim = TrainingSim(scene, C.robot_config(0.0, 0.25), seed=seed)
        sim.config = C.robot_config(0.0, scene.home_torso)
        sim.reset(seed)
        planner = make_planner(scene, sim, np.random.default_rng(seed), PlannerConfig())
        step = planner.next_step()
        assert (step is not None) == clear, sim.last_safety.describe()
        if clear:
            assert step is not None and step.action is not None and step.action.moves_base
        else:
            assert sim.last_safety.unsafe and planner.next_step() is None


def test_careful_pulls_follow_the_joint_and_stay_under_the_ft_limit() -> None:
    """With ``careful_pulls`` every held-handle state adds short steps along the drawer's joint; one
    executed from the state stays under the F/T limit at every substep (no label) and ends under 0.7 of
    it, while 3 cm across the joint's direction ends at more than half of it (the arm is stiff)."""
    from safemimic.safety import collect as C
    from safemimic.safety.planner import PlannerConfig
    from safemimic.world.action import Action
    from safemimic.world.failure_mode import FailureMode

    seed = 9  # a drawer the planner grips within a few steps
    scene_seed, sensor_seed, plan_seed, obs_seed = C._spawn(seed, 4)
    scene = make_scene("articulated")
    sim = TrainingSim(scene, C.robot_config(0.0, 0.25), seed=scene_seed)
    sim.config = C.robot_config(0.0, scene.home_torso)
    sim.reset(obs_seed)
    planner = C.make_planner(scene, sim, np.random.default_rng(plan_seed), PlannerConfig(careful_pulls=2))
    assert scene.params["kind"] == "drawer"
    for _ in range(60):
        step = planner.next_step()
        assert step is not None
        if step.phase == "pull":
            break
        if step.joints is not None:
            sim.move_joints(step.joints)
        else:
            assert step.action is not None and not step.extra
            sim.act(step.action)
    assert step.phase == "pull" and len(step.extra) == 2
    axis = planner.rot_to_base(sim.data.xaxis[planner._joint].copy()[:, None])[:, 0] * planner._sign
    snap = sim.snapshot()
    for a in step.extra:
        t = a.ee_translation
        assert 0.0 < float(np.linalg.norm(t)) <= 0.06
        off = t - axis * float(t @ axis)
        assert float(np.linalg.norm(off)) < 0.012  # millimetres off the joint's direction
        sim.restore(snap)
        sim.act(a)
        labels = sim.last_safety.labels()  # over every substep, as the collector labels
        assert labels[FailureMode.FORCE_TORQUE] == 0 and labels[FailureMode.GRASP_LOSS] == 0
        assert sim.monitor.ft.ratio(sim.monitor.wrench) < 0.7
    perp = np.cross(axis, [0.0, 0.0, 1.0])
    sim.restore(snap)
    sim.act(Action.ee(0.03 * perp / np.linalg.norm(perp)))
    assert sim.monitor.ft.ratio(sim.monitor.wrench) > 0.5  # end of the action: most of the limit


def test_an_empty_hand_carry_episode_drives_with_the_open_hand_in_its_posture() -> None:
    """``CarryConfig.empty_hand``: the set-up's posture, nothing gripped, the gripper open, a set-up at
    rest clear of every failure (or redone / given up as with an object); the goal is the drive's."""
    from safemimic.safety.planner import PlannerConfig, make_planner
    from safemimic.safety.training_scenes import CarryScene
    from safemimic.safety.training_scenes.carry import CarryConfig

    with pytest.raises(ValueError, match="empty_hand"):
        CarryConfig(empty_hand=1.5)
    drove = 0
    for seed in range(4):
        scene = CarryScene(CarryConfig(empty_hand=1.0))
        sim = TrainingSim(scene, seed=seed)
        sim.reset(seed)
        arm = [sim.model.joint(f"arm_right_{i}_joint").qposadr[0] for i in range(1, 8)]
        home = sim.data.qpos[arm].copy()
        planner = make_planner(scene, sim, np.random.default_rng(seed), PlannerConfig(nav_reckless=0.0))
        step = planner.next_step()
        while step is not None and step.joints is not None:
            sim.move_joints(step.joints)
            step = planner.next_step()
        assert scene.params["empty_hand"] is True and scene.params["gripped"] is False
        assert sim.holding == -1
        if step is None:
            continue  # given up: no set-up rested clear
        drove += 1
        assert step.action is not None and step.action.moves_base
        assert not sim.last_safety.unsafe, sim.last_safety.describe()
        assert float(np.max(np.abs(sim.data.qpos[arm] - home))) > 0.05  # the arm left its home posture
        assert scene.layout is not None
        sim.data.qpos[sim.model.joint("base_x").qposadr[0]] = scene.layout.goal[0]
        sim.data.qpos[sim.model.joint("base_y").qposadr[0]] = scene.layout.goal[1]
        assert scene.goal_reached(sim.model, sim.data, -1)
    assert drove >= 2
    assert CarryConfig().empty_hand == 0.3


def test_a_flap_turns_down_about_its_bottom_edge_stays_shut_untouched_and_opens() -> None:
    """The articulated family's bottom-hinged flap: a horizontal bar near its top edge; left alone it stays
    shut; turned by theta its handle keeps its distance to the hinge axis, comes towards the robot and goes
    down by r (cos phi - cos(phi + theta)) (phi: the handle's angle from vertical at the hinge); the
    scripted planner opens one."""
    import mujoco

    from safemimic.safety import collect as C
    from safemimic.safety.training_scenes.articulated import FLAP, ArticulatedConfig, ArticulatedScene

    for seed in range(3):
        scene = ArticulatedScene(ArticulatedConfig(kinds=(FLAP,), close_probability=0.0))
        sim = TrainingSim(scene, seed=seed)
        sim.reset(seed)
        m, d = sim.model, sim.data
        assert scene.params["kind"] == FLAP and scene.params["hinge_side"] == "bottom"
        qa, jid, hid = m.joint("part_joint").qposadr[0], m.joint("part_joint").id, m.geom("handle").id
        if scene.params["handle_shape"] != "knob":  # a bar: horizontal
            assert abs(float(d.geom_xmat[hid].reshape(3, 3)[2, 2])) < 1e-6
        for _ in range(500):
            mujoco.mj_step(m, d)
        assert abs(float(d.qpos[qa])) < 1e-3  # shut: its weight rests behind the hinge
        d.qpos[qa] = 0.0
        mujoco.mj_kinematics(m, d)
        anchor, axis = d.xanchor[jid].copy(), d.xaxis[jid].copy()
        assert abs(float(axis[2])) < 1e-9  # the hinge is horizontal
        h0 = d.geom_xpos[hid].copy()
        rel0 = h0 - anchor
        perp = rel0 - axis * (rel0 @ axis)  # (3,) the handle's offset across the hinge axis
        r = float(np.linalg.norm(perp))
        phi = float(np.arctan2(np.hypot(perp[0], perp[1]), perp[2]))
        theta = 0.6
        d.qpos[qa] = theta
        mujoco.mj_kinematics(m, d)
        h1 = d.geom_xpos[hid].copy()
        rel1 = h1 - anchor
        assert float(np.linalg.norm(rel1 - axis * (rel1 @ axis))) == pytest.approx(r, abs=1e-9)
        assert float(h0[2] - h1[2]) == pytest.approx(r * (np.cos(phi) - np.cos(phi + theta)), abs=1e-6)
        assert np.hypot(*h1[:2]) < np.hypot(*h0[:2])  # towards the robot (base at the origin)
    # Collected with the default settings: seed 1002's flap is opened (its goal reached).
    C_make = C.make_scene
    try:
        C.make_scene = lambda fam: ArticulatedScene(ArticulatedConfig(kinds=(FLAP,)))  # type: ignore[assignment]
        ep = C.run_episode("articulated", 1002)
    finally:
        C.make_scene = C_make  # type: ignore[assignment]
    assert ep.scene_params["kind"] == FLAP and ep.goal_reached and ep.num_pairs > 0
