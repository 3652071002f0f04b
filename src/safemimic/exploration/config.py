"""Hyperparameters of safe exploration; defaults are the paper's (Appendix A, Table of hyperparameters)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from safemimic.world.action import MAX_BASE_TRANSLATION, MAX_EE_ROTATION, MAX_EE_TRANSLATION
from safemimic.world.observation import NUM_FT_BINS


@dataclass(frozen=True)
class ExplorationConfig:
    epsilon: float = 0.7  # SQF threshold: candidates with Q_safe > epsilon are dropped
    sigma: float = 0.05  # std of the Gaussian around the human actions (m, rad)
    num_samples: int = 8  # m, action sequences sampled per segment (not given in the paper)
    max_actions_per_mode: int = 50  # actions without success before backtracking to the grasp segment
    num_grasp_modes: int = 3  # grasp candidates clustered with K-medoids into this many modes
    # Only the grasp candidates the arm reaches from where the base stands (IK from the present posture,
    # with ``grasp_joint_margin``; all of them if it reaches none) are clustered (ours, not in the paper):
    # shelving seed 300 had 61 of 599 candidates from the front (the side grasp its gap needs) and no
    # mode among them; its third mode came from the left, out of the right arm's reach.
    grasp_reach_filter: bool = True
    max_segment_attempts: int = 2  # resampled attempts of a segment with no grasp to fall back to
    carry_height_match: bool = True  # not in the paper: a manipulation segment that finds a carried
    # object lower than the human's was at its start (heights measured from the grasp) first raises it
    # (explorer ``_height_matched``): the search's lowest-risk picks lift less than the human did
    carry_height_tolerance: float = 0.03  # m of height difference left as it is
    carry_height_step: float = 0.05  # m, at most, per vertical step (like the translation's spacing)
    carry_height_track: bool = True  # not in the paper: in a segment so raised, every step's candidates
    # also get the tool's height error to the human sequence's height profile added (the search's random
    # walk drifts: shelving seed 100 sank 5 cm on the way in and pushed the item into the board's edge)
    # Place alignment (ours, not in the paper): a place segment's hand deltas put the object where the
    # human did only if it starts where the human's was relative to the target. The robot's grasp, pick
    # and drive leave it elsewhere (seen at the place's start on seeds 100-107: 10-30 cm off in x, y on
    # boxing's failed seeds, shelving and store_in_drawer). So the segment first moves the carried object,
    # by SQF-checked steps sampled like the rest, to the human's offset from the target as both are seen
    # (``Explorer._place_alignment``); ``place_align_min_points`` points of each at least, corrections
    # from ``place_align_tolerance`` to ``place_align_max`` m, in steps of at most ``place_align_step``.
    # Where the aligned sequence fails, the human's unaligned one follows with an action budget of its
    # own (a place may then take twice ``max_actions_per_mode``). 8 cm: at 3 cm (within the search's own
    # noise) fill_pot lost its place on development seeds that kept it without the alignment.
    place_align: bool = True
    place_align_min_points: int = 8
    place_align_tolerance: float = 0.08  # m
    place_align_max: float = 0.4  # m
    place_align_step: float = 0.08  # m, like ``cartesian_step``
    # The horizontal steps go between a rise and an equal descent where the points they sweep under the
    # object's top come within this of its bottom (boxing seed 105: the package 17 cm short of the box,
    # its bottom under the near wall's rim, was pushed into the wall); a rise over ``place_align_max_rise``
    # gives up the alignment
    place_align_budget: int = 0  # explored actions the aligned attempt may take (0: max_actions_per_mode)
    place_align_clearance: float = 0.03  # m
    place_align_max_rise: float = 0.15  # m
    place_align_look: bool = True  # ours: where the carried object is barely in the default view (it
    # hangs beside or under it: boxing seed 114's package, 0 points), the head turns to the tool for a
    # second view whose points are merged in (trace event look), then back to the default view
    check_success_every_action: bool = False  # the pseudocode checks success at trajectory ends only; True
    # also checks after every manipulation action and stops as soon as the goal holds (this leaves the arm
    # wherever the goal first held, e.g. a package barely lifted before driving off, so it is off by default)
    risk_tie: float = 0.1  # candidates within this of the lowest Q_safe left count as equal when sorting,
    # the one nearest the human's first (not in the paper: without it the safety model's small differences
    # between safe candidates decide, and the robot drifts from the human)
    pregrasp_distance: float = 0.12  # m the gripper stands back along its approach before grasping
    # The pre-grasp posture is reached by a joint-space move to a point ``transit_distance`` back along
    # the approach (farther from the object than the pre-grasp, so the joint sweep, which the SQF does not
    # score, ends clear of it), then the approach runs as end-effector actions of at most
    # ``approach_step``, each filtered by the SQF like any other action (not in the paper, whose grasp
    # execution is not detailed; one 12 cm push into the object's neighbourhood is far from the short
    # actions the SQF was trained on).
    transit_distance: float = 0.22
    transit_lift: float = 0.12  # m above that point (then a checked straight descent), the second choice:
    # the first is the point itself, unless its joint sweep meets the cloud (a lift first put the hand
    # above an oven's or a fridge's front edge, where the descent was predicted unsafe)
    approach_step: float = 0.05
    # The transit's joint-space sweep is checked against the dense cloud (forward kinematics of the open
    # hand every ``transit_check_step`` rad along the straight joint path); if it meets a point, the hand
    # first rises ``transit_clear_lift`` m by an SQF-checked action and the sweep is checked again (not in
    # the paper; unchecked, the sweep from a carry pose beside the object pushed the fingers through it:
    # boxing, wrist F/T at 2.3x its limit).
    transit_check: bool = True
    transit_check_step: float = 0.05
    transit_clear_lift: float = 0.12
    # If the joint sweep still meets the cloud after the rise, the transit goes as a straight line in the
    # tool's pose space instead (not in the paper): end-effector actions of at most these, each SQF-checked;
    # about half the action limits (0.15 m, 0.6 rad), so each step stays like the short actions the SQF
    # was trained on
    cartesian_step: float = 0.08  # m
    cartesian_turn: float = 0.3  # rad
    # A rise before a blocked joint transit that is predicted unsafe gives way to that straight-line
    # transit from where the hand is (ours; before, the mode was given up; measured only together with
    # the grasp steps' reflex, docs/exploration.md: in the runs traced it was tried and then filtered)
    transit_without_rise: bool = True
    transit_posture_weight: float = 0.2  # IK preference for postures near the current one (short sweeps)
    # Fewer target points than this in the default view: the head pans over ``look_pans`` (rad) and the
    # views are merged for grasp detection (the human stood elsewhere, so the target may be off-camera).
    min_target_points: int = 40
    look_pans: tuple[float, ...] = (-0.6, 0.6)
    grasp_joint_margin: float = 0.05  # rad/m a planned transit (and grasp) posture keeps from range ends
    # (0.15 let a fridge handle grasp hold in one run, but the benchmark lost boxing's grasps: 9 actions)
    plan_from_grasp_posture: bool = False  # plan the grasp posture first (with that margin) and the
    # transit posture in its IK branch (ours): a transit planned alone, with its margin, had the straight
    # descent turn the wrist (arm joint 7) into its limit (shelving's top-down grasp). A grasp with no
    # such posture, or whose branch reaches no transit, falls back to the transit planned alone, after
    # the grasps (and twins) planned in branch. Off by default: measured (SafeMimic, shipped checkpoint,
    # seeds 100-101, runs/bench12_oldck vs runs/bench13) shelving seed 100 went 1 -> 4 of 5 stages but
    # seed 101 made 80 unsafe actions instead of 9, and fill_pot seed 101 lost its saucepan grasp (6 -> 1
    # of 8 stages); unsafe actions over shelving, erase_whiteboard and fill_pot 65 -> 107.
    # Before a navigation segment that follows arm work (a pick, a place, an opening), the hand rises
    # this much by an SQF-checked action, and comes back down the same once the segment succeeded (kept
    # up if that is predicted unsafe; undone if the segment fails). Not in the paper, whose navigation
    # is base motion only: a hand left where the human's was (a package lifted just to the box wall's
    # height, a hand just above the counter after a place) was driven into the wall / along the counter.
    # 0 turns it off.
    drive_hand_lift: float = 0.1  # m
    # After letting go of a handle the open fingers still straddle it: lifting drives a finger into the
    # bar and driving away drags them along it (load_oven seed 100: 3-11x the F/T limit). The hand
    # first backs out this far along its approach (SQF-checked, as a person steps the hand back), and
    # stays back once the drive succeeds (a failed drive undoes it with its own steps, so a retry backs
    # out once more from the same place). 0 turns it off; at most 0.15 m (one action). Not in the paper.
    drive_back_off: float = 0.1  # m; not in the paper: a failed drive is tried once more after the base
    # steps back this far (SQF-checked, trace event drive_base; forward again after a success, undone
    # with the drive if the retry fails too); 0 turns it off
    drive_back_off_max_ft_bin: int = 1  # only while the wrist's F/T bin is at most this (of 0-5: under a
    # quarter of the limit, a carried object's weight): a hand touching furniture is not dragged along
    handle_back_out: float = 0.12  # m
    # Not in the paper: a hand step before a drive (the back-out, the lift) that the kinematic check
    # vetoes with the hand open is tried again with the tool turned about each of its axes by these
    # angles, both signs (rad, each at most one action's 0.6), at most ``hand_step_tries`` of them,
    # lowest Q_safe first; () turns it off. Not for a step the safety model refuses (measured worse).
    # After load_oven's opening the wrist rests at its limits and every straight back-out is vetoed.
    # (0.3, 0.6) measured worse than 0.3 alone (docs/exploration.md, with the first version, which turned
    # refused steps too: 15 / 70 and 313 stages against 16 / 70 and 314): the 0.6 turns left the hand
    # twisted for the segment after the drive. For these turned steps the joint-limit head is replaced
    # by the kinematic check's verdict where the check clears them, whatever ``kinematic_replaces_head``
    # says (the head scored every step from that posture 0.8-1.0).
    hand_step_turns: tuple[float, ...] = (0.3,)
    hand_step_tries: int = 3
    # Not in the paper: a grasp's rise before its transit that is refused straight (predicted unsafe or
    # vetoed), where the straight-line transit from there fails too, is tried with the tool turned by
    # ``hand_step_turns`` (after an opening's pull the elbow rests near its limit and every straight rise
    # was vetoed: store_in_drawer 103, 105, 107); only with ``transit_without_rise`` and some
    # ``hand_step_turns``. Off: measured no better on store_in_drawer and
    # load_oven's 20 development trials (112 stages either way, 194 instead of 191 unsafe actions: three
    # grasps held that had not, two trials lost stages elsewhere; docs/exploration.md).
    turned_grasp_rise: bool = False
    release_back_out: bool = True  # not in the paper: where the drive's hand lift is refused (predicted
    # unsafe or sensed failing) and the hand is open (it let an object go), the hand backs out
    # ``handle_back_out`` along its approach (SQF-checked) and the lift is tried again from there
    released_opening: float = 0.08  # m: a gripper opened wider counts as open (fully open: 0.09); a
    # manipulation segment whose goal held before its planned release still releases (not in the paper)
    max_total_actions: int = 400  # hard cap per run, so a hopeless task ends
    # Sensed-failure reflex (not in the paper, whose Algorithm 1 backtracks only when no candidate is
    # safe): an explored action after which the robot's own sensors report trouble -- the wrist F/T in
    # its top bin (over the limit), a motion blocked (tracking error more than ``blocked_tolerance``
    # beyond the IK residual: a base or an arm pressed against something), or a torso/arm joint moved
    # to within ``sensed_joint_margin`` of its range end (the encoders and the model's joint ranges) --
    # is undone at once and the next candidate tried. Without it one collision the SQF missed left the
    # robot pressed against the furniture for the rest of the segment (shelving: 36 base-collision
    # actions against the counter). The grasp's own steps (base repositioning, rise, descent, approach,
    # straight-line transit) and the drive's hand lift/lower and the late release have the reflex too:
    # a grasp step sensed failing ends that grasp mode (unwound, next mode), a lift/lower/release is
    # undone and counts as not done. Before, shelving's top-down approach kept descending with the wrist
    # in its limit (4 joint-limit actions, then 14 more unwinding the pick from there).
    sensed_failure_reflex: bool = True
    # The reflex remembers what it undid (not in the paper): a candidate within ``sensed_action_tolerance``
    # (norm of the (10,) action difference) of one whose execution was sensed failing, from a state within
    # ``sensed_state_tolerance`` (in one norm over the base's x, y in m and yaw in rad, and in another over
    # the tool position in the base frame, m), with the same grasp attempt, is not executed again. The key
    # is the robot's state only: a world that changed meanwhile (a drawer opened) does not lift it. Without
    # it the recursion re-tried the same drive into the box wall from the same spot after every backtrack
    # (boxing: 24 unsafe actions).
    remember_sensed_failures: bool = True
    # Base assist (ours, not in the paper): while the hand is closed on a handle (an opening or closing), a
    # manipulation candidate that the kinematic check vetoes (the arm would run a joint into its limit)
    # and that moves the hand at least ``base_assist_min`` m horizontally is replaced by its whole-body
    # twin: the base makes the hand's horizontal translation as a straight step, the arm only its vertical
    # one and its turn, so the hand moves the same in the world (its inverse is still ``-a``). The twin is
    # scored (SQF, kinematic check) like any candidate and kept only if the check passes it (trace:
    # ``base_assist`` on the candidate). A person steps closer when the arm is short; on the development
    # seeds the arm at its reach ran out 5-8 cm before store_in_drawer's drawer was shut (arm_right_1 and
    # torso vetoes on every step after). Not for places and picks: measured on the 70 development trials
    # of seeds 100-109, twins there walked boxing's package into the box wall (seeds 104, 106 lost) and
    # raised the unsafe actions from 6.4 % to 7.7 %.
    base_assist: bool = True
    base_assist_min: float = 0.01  # m
    # A drive candidate after which the wrist reads a wrench over its limit (the sensed-failure reflex;
    # the hand met furniture while the base moved) ends that depth of the search once undone (ours): the
    # other candidates there are the same motion resampled, and each one and its undo dragged the fingers
    # along the same table edge (load_oven seed 301 after its opening: 38 arm-collision actions, undos at
    # 4.5x the F/T limit). The depth then counts as a dead end like any other.
    drive_contact_stop: bool = True
    # Dead-end memory (ours, not in the paper): ``safe_explore`` called at depth t of a sample set from a
    # state within ``sensed_state_tolerance`` of one from which that depth of the same sample set already
    # failed (every candidate filtered or failed below it), with the same grasp attempt, fails at once
    # instead of searching the same subtree again (trace: backtrack "known dead end"). Every depth's
    # candidates are the same m samples, and in a tracked segment (``_path_tracked``) they aim at the same
    # absolute tool positions, so different branches meet in the same states: shelving seed 100's aligned
    # place reached its 0.5, -0.39, 1.06 m dead end 5 times in 50 actions.
    remember_dead_ends: bool = True
    # Undo in joint space (ours, not in the paper, whose undo executes the inverse action): an arm motion
    # is undone by a joint move back to the joint command it started from, not by ``-a`` through IK. The
    # differential IK is not path-reversible and the admittance may have yielded meanwhile, so ``-a`` ends
    # elsewhere and can cross a joint's limit zone; a straight joint path between two postures outside
    # every zone never enters one. Off: measured worse (70 development trials: 8 instead of 15 successes,
    # 285 instead of 315 stages, 4.4 % instead of 6.1 % unsafe; docs/exploration.md).
    undo_joint_space: bool = False
    dead_end_tolerance: float = 0.03  # m and rad, the sensed memory's. A later step's candidates are
    # relative motions except on tracked axes, so a state up to 3 cm off searches a subtree shifted by
    # that much, which the sampling noise (sigma 0.05) dwarfs; measured tighter on the 73 development
    # trials: 1 cm 15 / 73 and 6.8 % unsafe, 1 cm off the tracked axes 16 / 73 and 6.8 %, against 16 / 73
    # and 6.2 % at 3 cm (docs/exploration.md)
    sensed_state_tolerance: float = 0.03
    sensed_action_tolerance: float = 0.03
    blocked_tolerance: float = 0.01  # m (free motions track within 1.3 mm: arm and base, measured)
    sensed_ft_bin: int = 5  # F/T bin at or above which the wrench counts as a sensed failure
    sensed_joint_margin: float = 0.02  # rad (m for the torso lift) from a range end; the same zone as the
    # simulator's joint-limit detector (a real robot's soft limit would be set there too)
    # With ``sensed_joint_rest`` a joint that ends an arm motion inside that zone without having moved out
    # of it by more than 1 mm also counts (ours; not a gripper command or a drive, which cannot move it
    # out): a posture resting in the zone (entered by an unchecked joint transit or an undo) made every
    # later action a joint-limit event (erase_whiteboard, seed 102, capped calibration: 174 of them while
    # wiping). Measured on the unseen seeds 300-304 (everything else the same): SafeMimic 273 unsafe
    # actions with it, 350 without (runs/bench_full4 vs runs/bench_full5; erase_whiteboard seed 300, whose
    # wipe starts with arm joint 2 and the torso at their range ends, 61 against 138); identical on seeds
    # 100-103. Where no arm motion moves the joint out each action is still undone, and the undo is a
    # joint-limit event too.
    sensed_joint_rest: bool = True
    # Kinematic joint-limit check (ours, not in the paper; exploration/kinematic_check.py): an arm action
    # whose joint path, as the controller's IK plans it from here (nothing moves), takes a torso/arm joint
    # into the reflex's zone (``sensed_joint_margin``) plus ``kinematic_buffer`` for the prediction's error
    # (measured 5-9 mrad against the encoders), or that ends an arm motion with a joint resting in the
    # zone itself (with ``sensed_joint_rest``), is not executed: explored candidates are skipped (traced
    # as ``kinematic``), the drive's hand lift, lower and back-out and the grasp's checked steps (rise,
    # straight-line transit, descent, approach) count as predicted unsafe. Undo actions (inverses of the
    # stack's steps) are never checked. The paper's proprioception (end-effector pose, F/T) does not show
    # the joints, and the joint-limit Q-function missed most joint-limit events (unseen seeds: 170 of 312
    # unsafe actions).
    # The baselines without the SQF run without it.
    kinematic_check: bool = True
    kinematic_buffer: float = 0.01  # rad (m for the torso lift)
    # With the check, the joint-limit head's risk of an arm motion the robot can plan is replaced by the
    # check's verdict (1 vetoed, 0 clear) rather than only raised to 1 where vetoed (ours): a joint limit
    # is the robot's own kinematics, which the plan predicts, while the learned head sees no joint
    # positions (it scored erase_whiteboard's and shelving's 10 cm hand lifts before a drive 0.95-0.98).
    kinematic_replaces_head: bool = False
    # Base sweep (ours, not in the paper; exploration/base_sweep.py; off: measured worse, see
    # docs/exploration.md): a pure base motion with the hand open gets the base-collision head's risk
    # replaced by 0 where the base's round footprint, carried along the motion's arc, stays
    # ``base_sweep_clearance`` clear of every seen point from the floor to ``base_sweep_max_height``
    # (each taken as a column down to the floor), the open hand carried along meets none of them, and
    # at least ``base_sweep_viewed`` of the swept ground lay in some earlier view's wedge (a map of the
    # run's views in the odometry frame). The head was the highest risk over epsilon for 61 % of the
    # filtered base motions on the development trials, while base collisions occurred once in 4,164
    # actions of exploration without a safety model (unseen grid).
    base_sweep: bool = False
    base_sweep_clearance: float = 0.05  # m between the swept footprint (and hand) and the nearest point
    base_sweep_max_height: float = 1.3  # m; the torso column's top with the lift raised
    base_sweep_viewed: float = 1.0  # share of the swept ground's 4 cm cells some view looked at
    # Release check (ours, not in the paper): in a manipulation segment, an explored candidate that opens
    # the gripper on a carried object (not a handle) is executed only if the success detector says that
    # letting go now reaches the segment's goal (``success.ready_name``: the object in, or up to 25 cm
    # above, its target region; a VLM is asked the same). A release is the one action whose inverse does
    # not undo it: a closed gripper does not pick the fallen object up again (shelving seed 300: the
    # item let go beside the shelf fell to the floor, and the backtrack to the other grasp modes found it
    # there, out of reach). Goals the detector has no such question for are not checked. Off by default:
    # boxing's human lets the package go with its centre beside the box's inner region (seed 102: 4 to
    # 20 cm outside it in y) and it still ends in the box, so the check refused the releases that
    # succeed without it (seeds 101 and 102: success -> failure).
    release_check: bool = False
    # Base offsets (dx, dy in m, base frame) tried, nearest first, when a grasp mode is out of the arm's
    # reach from where the robot stands (not in the paper: a mobile manipulator may step to fit a grasp).
    # A base repositioning predicted unsafe or sensed failing (the reflex; undone) gives way to the next
    # offset that reaches the grasp, up to this many repositionings per grasp (ours: the first offset that
    # reached the faucet in fill_pot ran the base into the counter, and the mode was given up).
    grasp_base_tries: int = 3
    # Follow a moved target (ours, not in the paper): from a grasp segment's second mode on (a later
    # segment's failure brought the search back, or a mode failed), the target object (not a handle) is
    # seen afresh, and if its points' centroid moved ``regrasp_follow_min`` to ``regrasp_follow_max`` m
    # since it was first seen, the mode is first planned from the base moved by that much (an
    # SQF-checked repositioning, as for an unreachable mode, one of the ``grasp_base_tries``), so the
    # object is where it stood relative to the robot then. A release is the one action the backtrack
    # does not undo: boxing's place let the package go beside the box, and the top-down modes were then
    # planned for a package 21-28 cm to the robot's left (development seeds 116, 125, 129), where the
    # arm's joints vetoed them.
    regrasp_follow: bool = True
    regrasp_follow_min: float = 0.1  # m (the seen points' centroid shifts a few cm with the view)
    regrasp_follow_max: float = 0.3  # m: as far as the grasp's base offsets go along an axis
    grasp_base_offsets: tuple[tuple[float, float], ...] = tuple(
        sorted(
            ((0.1 * i, 0.1 * j) for i in range(-3, 4) for j in range(-3, 4) if (i, j) != (0, 0)),
            key=lambda o: (o[0] ** 2 + o[1] ** 2, o),
        )
    )

    def __post_init__(self) -> None:
        if self.carry_height_tolerance < 0 or not 0 < self.carry_height_step <= MAX_EE_TRANSLATION:
            raise ValueError(
                "carry_height_tolerance must be >= 0 and carry_height_step in (0, "
                f"{MAX_EE_TRANSLATION}] m (one end-effector action), got {self.carry_height_tolerance} "
                f"and {self.carry_height_step}"
            )
        if not 0 < self.place_align_step <= MAX_EE_TRANSLATION:
            raise ValueError(
                f"place_align_step must be in (0, {MAX_EE_TRANSLATION}] m (one end-effector action), "
                f"got {self.place_align_step}"
            )
        if not 0 < self.place_align_tolerance <= self.place_align_max:
            raise ValueError(
                "place_align_tolerance must be > 0 and <= place_align_max (m), got "
                f"{self.place_align_tolerance} and {self.place_align_max}"
            )
        if self.place_align_budget < 0:
            raise ValueError(
                f"place_align_budget must be >= 0 (0: max_actions_per_mode), got {self.place_align_budget}"
            )
        if self.place_align_min_points < 1 or self.place_align_clearance < 0 or self.place_align_max_rise < 0:
            raise ValueError(
                "place_align_min_points must be >= 1, place_align_clearance and place_align_max_rise "
                f">= 0; got {self.place_align_min_points}, {self.place_align_clearance}, "
                f"{self.place_align_max_rise}"
            )
        if not (
            self.base_sweep_clearance >= 0
            and self.base_sweep_max_height > 0.02
            and 0 <= self.base_sweep_viewed <= 1
            and math.isfinite(self.base_sweep_clearance + self.base_sweep_max_height)
        ):
            raise ValueError(
                "base_sweep_clearance must be >= 0, base_sweep_max_height > 0.02 (m: the floor's points "
                f"are cropped there) and base_sweep_viewed in [0, 1]; got {self.base_sweep_clearance}, "
                f"{self.base_sweep_max_height} and {self.base_sweep_viewed}"
            )
        if not (self.base_assist_min >= 0 and math.isfinite(self.base_assist_min)):
            raise ValueError(f"base_assist_min must be >= 0 (m), got {self.base_assist_min}")
        if not (self.dead_end_tolerance >= 0 and math.isfinite(self.dead_end_tolerance)):
            raise ValueError(f"dead_end_tolerance must be >= 0 (m, rad), got {self.dead_end_tolerance}")
        if self.kinematic_buffer < 0:
            raise ValueError(f"kinematic_buffer must be >= 0 (rad, m), got {self.kinematic_buffer}")
        if not 0.0 <= self.drive_back_off <= 0.25:
            raise ValueError(f"drive_back_off must be in [0, 0.25] m (a step), got {self.drive_back_off}")
        if not 0 <= self.drive_back_off_max_ft_bin < NUM_FT_BINS:
            raise ValueError(
                f"drive_back_off_max_ft_bin must be an F/T bin in [0, {NUM_FT_BINS - 1}], "
                f"got {self.drive_back_off_max_ft_bin}"
            )
        if not all(0.0 < t <= MAX_EE_ROTATION for t in self.hand_step_turns) or (self.hand_step_tries < 1):
            raise ValueError(
                f"hand_step_turns must be angles in (0, {MAX_EE_ROTATION}] rad and hand_step_tries >= 1; "
                f"got {self.hand_step_turns} and {self.hand_step_tries}"
            )
        if not 0.0 < self.regrasp_follow_min <= self.regrasp_follow_max <= MAX_BASE_TRANSLATION:
            raise ValueError(
                "regrasp_follow_min and regrasp_follow_max must satisfy 0 < min <= max <= "
                f"{MAX_BASE_TRANSLATION} m (one base action), got {self.regrasp_follow_min} and "
                f"{self.regrasp_follow_max}"
            )
        if not 0.0 <= self.handle_back_out <= 0.15:
            raise ValueError(
                f"handle_back_out must be in [0, 0.15] m (one end-effector action), "
                f"got {self.handle_back_out}"
            )
