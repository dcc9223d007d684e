"""core.walk_sequencer: final windows, take-over times from the decisions' stamps, deferral, late decisions."""

import numpy as np
import pytest

from urts_motion.core.footsteps import FootstepErrorCode
from urts_motion.core.walk_sequencer import (
    OTHER_FAILURE,
    TURN,
    WALK,
    Decision,
    SequencerParams,
    WalkSequencer,
    failed_decision,
    from_frame,
    stand_up,
    to_frame,
)
from urts_motion.core.walking import WalkingModel, WalkingPattern

PERIOD = 0.01  # the control period: odometry stamps
#: Odometry every period, and on the motion planner's 0.1 s grid (its odom/planning)
ODOMETRY_GRIDS = pytest.mark.parametrize("odometry_every", [1, 10], ids=["every_period", "planning_grid"])
CROUCH = np.tile([0.0, 0.0, -0.3, 0.6, -0.3, 0.0], 2)  # the sim's spawn posture


@pytest.fixture(scope="module")
def model():
    return WalkingModel()


def pelvis_of(seq, t, drift=(0.0, 0.0, 0.0)):
    """Odometry of a robot that follows its reference's pelvis exactly, in a world ``drift`` (x, y, yaw) off the
    pattern's frame of the last plan from standing; at the origin before the first walk."""
    plan = seq.plan
    if not isinstance(plan, WalkingPattern):
        return np.zeros(2), 0.0
    k = plan.index_at(t)
    return from_frame(np.asarray(drift), plan.pelvis[k : k + 1, :2])[0], float(plan.pelvis_yaw[k] + drift[2])


def run(model, decisions, until, arrive_after=0.0, params=SequencerParams(), odometry=pelvis_of, odometry_every=1):
    """Step a lockstep: odometry every ``odometry_every`` periods (``odometry(seq, t)``: by default the pelvis of
    the reference, tracked exactly), each decision handed in ``arrive_after`` s (sim) after its stamp, and the sim
    advances only while the latest window reaches t + PERIOD (as the controller node's reference_lockstep).
    Returns (sequencer, windows, logs)."""
    logs = []
    seq = WalkSequencer(
        model, params, lambda level, text: logs.append((level, text)), odometry_period=odometry_every * PERIOD
    )
    seq.start(0.0, CROUCH)
    windows, queue = [], sorted(decisions, key=lambda d: d.stamp)
    for k in range(int(round(until / PERIOD)) + 1):
        t = k * PERIOD
        while queue and queue[0].stamp + arrive_after <= t + 1e-9:
            seq.decide(queue.pop(0))
        if k % odometry_every == 0:
            seq.add_odometry(t, *odometry(seq, t))
        window = seq.window(t)
        if window is not None:
            windows.append(window)
        assert windows and windows[-1].t[-1] >= t + PERIOD - 1e-9, f"the reference does not reach {t + PERIOD:.2f} s"
    return seq, windows, logs


def samples(windows):
    """{time (5 ms grid index): q} over every window, checking that windows agree where they overlap."""
    seen = {}
    for w in windows:
        for t, q in zip(w.t, w.q):
            key = int(round(t / 0.005))
            if key in seen:
                assert np.allclose(seen[key], q, atol=1e-12), f"the sample at {t:.3f} s changed after it was handed out"
            seen[key] = q
    return seen


def test_stand_up_blends_from_the_measured_posture_to_the_walking_posture_at_rest(model):
    p = stand_up(CROUCH, model.standing_q, 2.0, 1.0, 0.005)
    assert p.t[0] == 2.0 and p.t[-1] == pytest.approx(3.0)
    assert np.allclose(p.q[0], CROUCH) and np.allclose(p.q[-1], model.standing_q)
    assert np.allclose(p.qd[[0, -1]], 0.0) and np.allclose(p.qdd[[0, -1]], 0.0)
    assert np.allclose(np.gradient(p.q, 0.005, axis=0)[5:-5], p.qd[5:-5], atol=1e-3)


@ODOMETRY_GRIDS
def test_a_walk_takes_over_at_its_stamp_plus_the_lead_and_windows_are_never_changed(model, odometry_every):
    path = np.array([[0.0, 0.0], [1.5, 0.0]])
    splice = np.array([[0.3, 0.0], [1.3, 0.55]])  # from about where the robot is at its stamp, 29 deg to the left
    seq, windows, logs = run(
        model,
        [Decision(1.2, WALK, path, name="walk"), Decision(3.3, WALK, splice, name="turn left")],
        until=6.0,
        odometry_every=odometry_every,
    )
    got = samples(windows)
    lead = SequencerParams().decision_lead
    plans = [text for level, text in logs if text.startswith("walk of")]
    assert len(plans) == 2 and "from standing" in plans[0] and f"spliced at {3.3 + lead:.2f} s" in plans[1]
    assert seq.plan.t[0] == pytest.approx(1.2 + lead)
    assert np.allclose(got[int(round(1.0 / 0.005))], model.standing_q, atol=1e-9)  # stood up by 1 s
    assert max(got) * 0.005 >= 6.0
    assert not [text for level, text in logs if level != "info"]


@ODOMETRY_GRIDS
def test_the_reference_depends_on_the_stamps_not_on_when_the_decisions_arrive(model, odometry_every):
    decisions = [
        Decision(0.5, WALK, np.array([[0.0, 0.0], [0.6, 0.2]]), name="a"),
        Decision(2.6, WALK, np.array([[0.2, 0.0], [0.9, -0.2]]), name="b"),
    ]
    prompt = samples(run(model, decisions, until=5.0, odometry_every=odometry_every)[1])
    params = SequencerParams()
    slack = params.decision_lead - params.window - params.commit_margin  # how late a decision may come
    slow = samples(run(model, decisions, until=5.0, arrive_after=0.5 * slack, odometry_every=odometry_every)[1])
    assert prompt.keys() == slow.keys()
    assert max(np.abs(prompt[k] - slow[k]).max() for k in prompt) == 0.0


def test_a_late_decision_is_reported_and_taken_over_where_the_reference_ends(model):
    seq, windows, logs = run(
        model, [Decision(1.0, WALK, np.array([[0.0, 0.0], [0.5, 0.0]]), name="late")], until=3.0, arrive_after=0.4
    )
    samples(windows)  # still final
    warnings = [text for level, text in logs if level == "warn"]
    assert len(warnings) == 1 and "no longer reproducible" in warnings[0]
    assert seq.plan.t[0] > 1.0 + SequencerParams().decision_lead


@ODOMETRY_GRIDS
def test_a_turn_stops_the_running_walk_and_starts_from_standing_at_its_end(model, odometry_every):
    walk = Decision(0.5, WALK, np.array([[0.0, 0.0], [3.0, 0.0]]), name="walk")
    turn = Decision(3.0, TURN, np.zeros((0, 2)), target_yaw=1.2, name="turn")
    seq, windows, logs = run(model, [walk, turn], until=9.0, odometry_every=odometry_every)
    samples(windows)
    texts = [text for _, text in logs]
    stopped = [t for t in texts if "stopped" in t]
    assert len(stopped) == 1 and f"walk stopped at {3.0 + SequencerParams().decision_lead:.2f} s" in stopped[0]
    assert "from standing" in texts[-1] and seq.plan.path.length < 0.1  # the turn's 5 cm path
    feet_yaw = [f.yaw for f in seq.plan.footholds]
    assert feet_yaw[-1] == pytest.approx(1.2, abs=0.05)


@ODOMETRY_GRIDS
@pytest.mark.parametrize("stamp", [0.5, 0.8, 1.4])
def test_a_walk_after_a_turn_takes_over_without_the_reference_stopping(model, odometry_every, stamp):
    """The walk waits for the turn's end and takes over ``handover_lead`` after it, off the odometry's grid: on
    the planning grid, the odometry before that end already tells the pose there (the stream stopped short of the
    take-over at 26 of 34 stamps when the sequencer waited for odometry at or after it)."""
    turn = Decision(stamp, TURN, np.zeros((0, 2)), target_yaw=1.0, name="turn")
    walk = Decision(stamp + 0.2, WALK, np.array([[0.0, 0.0], [0.5, 0.9]]), name="walk after the turn")
    seq, windows, logs = run(model, [turn, walk], until=stamp + 8.0, odometry_every=odometry_every)
    samples(windows)
    assert seq.plan.path.length > 0.5 and not [text for level, text in logs if level != "info"]


@ODOMETRY_GRIDS
def test_a_path_that_leaves_far_off_the_walks_heading_stops_the_walk_and_is_walked_from_standing(model, odometry_every):
    """No separate turn: the walk from standing turns on the spot in its first steps."""
    walk = Decision(0.5, WALK, np.array([[0.0, 0.0], [3.0, 0.0]]), name="walk")
    away = Decision(3.0, WALK, np.array([[0.6, 0.0], [0.6, 1.5]]), name="left")  # 90 deg off
    seq, windows, logs = run(model, [walk, away], until=10.0, odometry_every=odometry_every)
    samples(windows)
    texts = [text for _, text in logs]
    assert any("leaves 90 deg off" in t for t in texts), texts
    assert "from standing" in texts[-1] and not [text for level, text in logs if level != "info"]
    assert seq.plan.footholds[-1].yaw == pytest.approx(np.pi / 2, abs=0.05)


def test_a_lead_shorter_than_the_window_is_refused():
    with pytest.raises(ValueError, match="decision_lead"):
        SequencerParams(window=0.5, decision_lead=0.4)


def test_frames_map_points_there_and_back():
    frame = np.array([0.4, -0.2, 0.3])
    points = np.array([[1.0, 2.0], [-0.5, 0.1]])
    np.testing.assert_allclose(to_frame(frame, from_frame(frame, points)), points, atol=1e-12)
    np.testing.assert_allclose(from_frame(frame, [[0.0, 0.0]]), [[0.4, -0.2]])


@ODOMETRY_GRIDS
def test_a_walk_whose_robot_drifts_is_spliced_back_onto_its_route(model, odometry_every):
    """The robot walks its pattern turned by 4 deg about the start (its heading drifted): the sequencer splices
    the same route again, in the frame that puts the pattern where the robot is, and the new pattern leads the
    robot back to the route's end."""
    drift = np.array([0.0, 0.0, np.radians(4.0)])
    route = np.array([[0.0, 0.0], [2.0, 0.0]])
    frames = {}

    def drifting(seq, t):
        # the drift applies to the first walk from standing; each correction's frame undoes it from there on
        plan = seq.plan
        if isinstance(plan, WalkingPattern):
            frames.setdefault("first", plan)
        return pelvis_of(seq, t, drift if "first" in frames else (0.0, 0.0, 0.0))

    seq, windows, logs = run(
        model, [Decision(1.0, WALK, route, name="walk")], until=6.0, odometry=drifting, odometry_every=odometry_every
    )
    samples(windows)
    corrections = [text for level, text in logs if "spliced" in text and "pattern frame" in text]
    assert corrections, logs
    np.testing.assert_allclose(seq.frame[2], drift[2], atol=0.01)  # the frame found is the drift
    end = from_frame(seq.frame, seq.plan.pelvis[-1:, :2])[0]  # where the robot ends, in the world
    assert np.linalg.norm(end - route[-1]) < 0.05


def test_a_drift_check_does_not_depend_on_whether_a_later_decision_came_before_its_odometry(model):
    """A drift check at 2.0 s, and a decision stamped 2.05 s that reaches the sequencer before the odometry of
    2.0 s (the planner's queue lags the sim) or after it: the same reference either way. Before, a decision
    already pending made the check skip, so wall timing decided whether the correction was made."""
    drift = np.array([0.0, 0.0, np.radians(4.0)])
    route = np.array([[0.0, 0.0], [2.0, 0.0]])

    def drifting(seq, t):
        return pelvis_of(seq, t, drift)

    decisions = [Decision(1.0, WALK, route, name="walk"), Decision(2.05, WALK, route + [0.0, 0.05], name="new path")]
    runs = {lag: run(model, decisions, until=4.0, arrive_after=lag, odometry=drifting) for lag in (0.0, -0.1)}
    plans = {lag: [text for level, text in logs if text.startswith("walk of")] for lag, (_, _, logs) in runs.items()}
    assert any("drift correction" in text for text in plans[0.0]), plans[0.0]
    assert plans[0.0] == plans[-0.1]
    prompt, early = (samples(runs[lag][1]) for lag in (0.0, -0.1))
    assert max(np.abs(prompt[k] - early[k]).max() for k in prompt.keys() & early.keys()) == 0.0


def test_an_abandoned_walk_stops_and_its_drift_is_no_longer_corrected(model):
    """A fallen robot (the behaviour's exception): the walk is stopped where a decision would take over, and
    the odometry, now far off the pattern, starts no drift correction."""
    route = np.array([[0.0, 0.0], [2.0, 0.0]])
    fell = {"at": None}

    def falling(seq, t):
        if t >= 2.0 and fell["at"] is None:
            fell["at"] = t
            seq.abandon(t, "FALLEN")
        return pelvis_of(seq, t, (0.3, 0.2, 1.0) if t >= 2.0 else (0.0, 0.0, 0.0))  # lying off its pattern

    seq, windows, logs = run(model, [Decision(1.0, WALK, route, name="walk")], until=6.0, odometry=falling)
    samples(windows)  # still final
    texts = [text for level, text in logs]
    assert any(text.startswith("FALLEN: walk stopped at") for text in texts), texts
    assert not any("drift correction" in text for text in texts), texts
    assert seq.plan.t[-1] < 1.0 + SequencerParams().decision_lead + 12 * 0.36  # stopped, not the whole route


def test_a_back_walk_is_walked_facing_away_from_its_path_and_a_forward_path_after_it_waits_for_standing(model):
    """walk_facing reads the behaviour layer's target yaw (a back walk's: the path's end heading + pi); the walk
    steps backward with the body kept facing +x, and a forward path arriving mid-walk stops it first."""
    from urts_motion.core.walk_sequencer import walk_facing

    behind = np.array([[0.0, 0.0], [-0.8, 0.0]])
    assert walk_facing(behind, 0.0) == pytest.approx(np.pi) and walk_facing(behind, np.pi) == 0.0
    back = Decision(1.0, WALK, behind, 0.0, "back", facing=walk_facing(behind, 0.0))
    ahead = np.array([[-0.5, 0.0], [-2.0, 0.0]])
    forward = Decision(2.5, WALK, ahead, np.pi, "on", facing=walk_facing(ahead, np.pi))
    seq, windows, logs = run(model, [back, forward], until=5.5)
    walks = [p for p in seq.take_new_plans() if isinstance(p, WalkingPattern)]
    first = walks[1]  # the back walk as stopped (walks[0]: as planned)
    assert walks[0].facing == first.facing == pytest.approx(np.pi)
    assert np.all(np.abs(first.pelvis_yaw) < 0.05)  # the body keeps facing +x while it walks to -x
    xs = [f.position[0] for f in first.footholds]
    assert xs[2:5] == pytest.approx([-0.11, -0.22, -0.33], abs=1e-6)  # stepping back
    assert xs[-1] == pytest.approx(xs[-2]) and xs[-1] < -0.25  # then stopped, standing
    assert any("facing 0 deg from its heading, the running walk 180; stopping" in text for _, text in logs), logs
    assert walks[-1].facing == 0.0 and walks[-1].t[0] >= first.t[-1] - 1e-9  # walked from standing, forward


def test_walk_facing_snaps_the_target_yaw_off_the_path_to_quarter_turns():
    from urts_motion.core.walk_sequencer import walk_facing

    path = np.array([[0.0, 0.0], [0.5, 0.0], [0.5, 0.5]])  # ends heading +y
    assert walk_facing(path, np.pi / 2 + 0.3) == 0.0
    assert walk_facing(path, 0.0) == pytest.approx(-np.pi / 2)  # body +x, path to +y: side steps to its left
    assert walk_facing(path, np.pi) == pytest.approx(np.pi / 2)
    assert walk_facing(path, -np.pi / 2) == pytest.approx(np.pi)
    assert walk_facing(np.zeros((1, 2)), 1.0) == 0.0


def test_a_decision_older_than_the_planner_walks_from_where_the_robot_stands_when_it_started(model):
    """A motion planner started again mid-run (crash policy respawn) gets the behaviour's latched decision,
    stamped seconds before it started: the walk starts from the odometry of its start, not of that stamp."""
    logs = []
    seq = WalkSequencer(model, SequencerParams(), lambda level, text: logs.append((level, text)))
    for k in range(0, 101):  # odometry from 4.0 s: the robot stood at x = 0 until 5 s, at x = 0.3 since
        t = 4.0 + k * PERIOD
        seq.odometry.append((t, np.array([0.0 if t < 5.0 - 1e-9 else 0.3, 0.0]), 0.0))
    seq.start(5.0, CROUCH)
    seq.decide(Decision(3.6, WALK, np.array([[0.3, 0.0], [1.3, 0.0]]), 0.0, "old"))
    for k in range(101, 400):
        t = 4.0 + k * PERIOD
        seq.add_odometry(t, [0.3, 0.0], 0.0)
        seq.window(t)
    walks = [p for p in seq.take_new_plans() if isinstance(p, WalkingPattern)]
    assert walks and walks[0].footholds[0].position[0] == pytest.approx(0.3, abs=1e-6)
    assert any("before this planner started at 5.000 s" in text for _, text in logs)


def test_a_decision_and_odometry_before_the_first_posture_wait_for_the_stand_up(model):
    """A respawned motion planner may get the latched decision and the sim's re-published odometry before its
    first joint measurement: nothing is planned before start(), and the walk then starts after the stand-up, not
    at the old stamp plus the lead (a pattern already seconds under way: the biped fell, session 11)."""
    logs = []
    seq = WalkSequencer(model, SequencerParams(), lambda level, text: logs.append((level, text)))
    seq.decide(Decision(1.0, WALK, np.array([[0.3, 0.0], [1.3, 0.0]]), 0.0, "old"))
    seq.add_odometry(6.15, [0.3, 0.0], 0.0)
    assert seq.take_new_plans() == [] and seq.window(6.15) is None
    seq.start(6.15, CROUCH)
    for k in range(0, 300):
        t = 6.15 + k * PERIOD
        seq.add_odometry(t, [0.3, 0.0], 0.0)
        seq.window(t)
    walks = [p for p in seq.take_new_plans() if isinstance(p, WalkingPattern)]
    assert walks and walks[0].t[0] >= 6.15 + SequencerParams().stand_up - 1e-9
    assert walks[0].footholds[0].position[0] == pytest.approx(0.3, abs=1e-6)


def test_a_correction_that_would_take_over_in_the_closing_step_is_left_out(model):
    """Spliced into the swing of a walk's closing step, a drift correction added two steps of 1-2 cm in place and
    the biped fell (a mission, 2 runs in 5; the same splice replayed in pybullet fell at 10.29 s): from the start of
    the last step on, the walk ends as planned."""
    path = np.array([[0.0, 0.0], [1.2, 0.0]])
    seq, _, logs = run(model, [Decision(0.5, WALK, path, name="walk")], until=3.0)
    closing = seq.plan.timeline.steps[-1]
    lead = SequencerParams().decision_lead
    planned = seq.plan
    t = 3.0
    while t < closing.t_start - lead + 0.1:  # the correction's take-over falls 0.1 s into the closing step
        t = round(t + PERIOD, 9)
        seq.add_odometry(t, *pelvis_of(seq, t))
        seq.window(t)
    seq.decide(Decision(t, WALK, path, name="drift correction (2.0 cm, 1.0 deg)", correction=True))
    assert seq.plan is planned and not [p for p in seq.take_new_plans() if p is not planned]


def test_a_long_route_is_walked_in_parts_extended_as_it_goes_with_bounded_plans(model):
    """A 12 m route under a 4 m planning horizon: the first walk is planned over the part ahead only, extended
    (spliced along the route's next part) every time less than 2 m of it is left, and the robot reaches the
    route's end; every plan stays the size of a part plus the history kept, not of the route. Without a horizon
    the same route is one plan."""
    route = np.array([[0.0, 0.0], [6.0, 0.0], [12.0, 0.0]])
    params = SequencerParams(plan_horizon=4.0, extend_within=2.0, splice_history=1.0)
    sizes = []

    def tracked(seq, t):
        if isinstance(seq.plan, WalkingPattern):
            sizes.append(len(seq.plan.t))
        return pelvis_of(seq, t)

    seq, windows, logs = run(
        model, [Decision(1.0, WALK, route, name="walk")], until=50.0, params=params, odometry=tracked
    )
    samples(windows)  # nothing handed out was changed by an extension
    plans = [text for level, text in logs if text.startswith("walk of")]
    extensions = [text for text in plans if "route extension" in text]
    assert len(extensions) >= 3, plans
    assert float(plans[0].split(" over ")[1].split(" m")[0]) < 5.0, plans[0]
    assert not [text for level, text in logs if level != "info"], logs
    np.testing.assert_allclose(seq.plan.pelvis[-1, :2], route[-1], atol=0.05)
    part_samples = len(model_plan_over(model, 4.5).t)
    history_samples = int(round(params.splice_history / model.params.dt))
    assert max(sizes) < 1.5 * (part_samples + history_samples), (max(sizes), part_samples, history_samples)

    whole_route = SequencerParams(plan_horizon=0.0)
    _, _, whole_logs = run(model, [Decision(1.0, WALK, route, name="walk")], until=3.0, params=whole_route)
    whole_plans = [text for level, text in whole_logs if text.startswith("walk of")]
    assert len(whole_plans) == 1 and " over 12.0" in whole_plans[0], whole_plans


def model_plan_over(model, length: float) -> WalkingPattern:
    from urts_motion.core.walking import plan_walk

    return plan_walk(model, np.array([[0.0, 0.0], [length, 0.0]]))


def test_on_a_grid_the_latest_odometry_stands_for_the_grid_period_after_it_and_off_the_grid_only_for_itself(model):
    seq = WalkSequencer(model, odometry_period=0.1)
    seq.add_odometry(6.2, (1.0, 0.0), 0.0)
    assert seq._odometry_at(6.29) is not None and seq._odometry_at(6.3) is None  # the grid's next one is due
    seq.add_odometry(6.25, (1.1, 0.0), 0.0)  # t_k published again for a planner that started between grid points
    assert seq._odometry_at(6.25)[0][0] == 1.1 and seq._odometry_at(6.26) is None


def test_a_decision_that_cannot_be_walked_is_reported_once_with_its_stamp_and_code(model):
    """Kept for the behaviour layer (take_failures, once), besides the log; the robot keeps standing."""
    far = Decision(1.0, WALK, np.array([[0.0, 3.0]]), name="WALKING")  # no safe first step 3 m beside the feet
    seq, windows, logs = run(model, [far], until=2.0)
    failures = seq.take_failures()
    assert [(f.decided_at, f.name, f.code) for f in failures] == [(1.0, "WALKING", FootstepErrorCode.NO_SAFE_FOOTHOLD)]
    assert "no safe foothold" in failures[0].reason and not seq.take_failures()
    assert [level for level, _ in logs].count("error") == 1
    assert np.allclose(samples(windows)[int(round(2.0 / 0.005))], model.standing_q, atol=1e-9)
    good, _, _ = run(model, [Decision(1.0, WALK, np.array([[0.0, 0.0], [0.5, 0.0]]), name="WALKING")], until=2.0)
    assert not good.take_failures()


def test_a_failure_that_is_not_the_footstep_planners_has_code_other():
    assert failed_decision(2.0, "WALKING", ValueError("the legs do not reach the footholds")).code == OTHER_FAILURE


def test_the_failure_codes_are_the_motion_failure_messages():
    msg = pytest.importorskip("urts_interfaces.msg", reason="urts_interfaces not built (./urts setup)")
    assert {code.name: getattr(msg.MotionFailure, code.name) for code in FootstepErrorCode} == {
        code.name: code.value for code in FootstepErrorCode
    }
    assert msg.MotionFailure.OTHER == OTHER_FAILURE


def test_an_amended_landing_replaces_the_reference_from_its_time_and_only_a_walk_in_swing_takes_one(model):
    """Step adjustment in the stream (amend_landing): the window of the moved landing starts at its time, agrees
    with what was handed out before it, reaches the committed end, and the walk goes on from the moved foot."""
    path = np.array([[0.0, 0.0], [1.5, 0.0]])
    seq, windows, _ = run(model, [Decision(1.2, WALK, path, name="walk")], until=3.0, odometry_every=10)
    walk = seq.plan
    step = next(s for s in walk.timeline.steps if s.t_lift > 3.0)
    t_from = round(step.t_land - 0.1, 2)  # a control period's
    assert seq.amend_landing(step.t_start + 0.01, [-0.02, 0.0])[0] is None  # double support: nothing in swing
    assert "past the reference" in seq.amend_landing(seq.committed_end + 0.5, [-0.02, 0.0])[2]
    t = round(3.0 + PERIOD, 2)
    while seq.committed_end < t_from:  # the stream handed out past the landing's decision, as in a run
        seq.add_odometry(t, *pelvis_of(seq, t))
        seq.window(t)
        t = round(t + 10 * PERIOD, 2)
    committed = seq.committed_end
    window, applied, why = seq.amend_landing(t_from, [-0.02, 0.0])
    assert why == "" and applied == pytest.approx([-0.02, 0.0], abs=1e-9)
    assert window.t[0] == pytest.approx(t_from) and window.t[-1] == pytest.approx(committed)
    moved = seq.plan
    assert moved is not walk and moved.timeline.steps[walk.timeline.steps.index(step)].planned_to is step.swing_to
    k = walk.index_at(t_from)
    np.testing.assert_array_equal(moved.q[:k], walk.q[:k])
    assert not np.allclose(window.q[-1], walk.q[walk.index_at(committed)])  # the swing goes elsewhere
    assert "moved already" in seq.amend_landing(t_from + 0.02, [-0.02, 0.0])[2]
