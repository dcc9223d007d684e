"""Step adjustment: the landing moved by the DCM error that the stance foot cannot absorb (issue 10, item 1).

The balance stabilizer (stabilizer.py) steers the DCM with the centre of pressure, which cannot leave the
stance sole: a DCM error larger than the sole absorbs keeps growing whatever the ankle does. The swing foot can
still go where the DCM goes. Once a step, ``decision_lead`` before its planned landing, the DCM error is
predicted at the landing under the DCM dynamics xi' = omega (xi - p) with the centre of pressure held where
the stabilizer wants it (Englsberger et al., "Three-dimensional bipedal walking control based on divergent
component of motion", IEEE T-RO 2015, eq. (3) integrated over the rest of the step):

    xi_e(T) = (p_d - p_r) + (xi_e(t) - (p_d - p_r)) exp(omega (T - t)),

and the landing is moved by that error, so the DCM keeps its planned offset from the new stance foot (the
capture-point rule of Pratt et al., "Capture point: a step toward humanoid push recovery", Humanoids 2006).
The move is clipped to what the footstep planner accepts from the stance foot (no sole overlap, the legs'
reach, for this step and the next); errors under ``deadband`` move nothing, so an unpushed walk is the planned
one. The timing stays (walking.move_landing); the later footholds take the move's part along the walk (a step
back costs the walk that much ground: the stride is near its limit, no later step can catch up) and not its
sideways part (the next step goes back to the path).

Two halves, for the two nodes of the integrated run: :class:`LandingWatch` decides (the controller's, which has the
measured state and a joint reference only: it finds the landing in the joints), :func:`adjust_landing` applies (the
motion planner's, which has the footholds; core.walk_sequencer.amend_landing). :class:`StepAdjuster` runs both over
one pattern for the pybullet harness.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .footsteps import Foothold, make_foothold, step_is_safe, within_stride


@dataclass(frozen=True)
class StepAdjustmentParams:
    """When and how far a landing is moved."""

    decision_lead: float = 0.12  # s before the planned landing at which the landing is decided
    deadband: float = 0.01  # m: predicted DCM errors shorter than this move nothing
    gain: float = 1.0  # landing moved by this times the predicted DCM error
    max_move: float = 0.06  # m, longest move
    move_resolution: int = 12  # moves tried between none and the full one when the full one does not fit


def predicted_dcm_error(dcm_error, cop_offset, omega: float, horizon: float) -> np.ndarray:
    """The DCM error ``horizon`` seconds ahead with the centre of pressure held ``cop_offset`` off its reference
    (both in the same frame): xi_e(T) = c + (xi_e - c) exp(omega T) (the module docstring)."""
    cop_offset = np.asarray(cop_offset, float)
    return cop_offset + (np.asarray(dcm_error, float) - cop_offset) * np.exp(omega * horizon)


def yaw_to_world(vector_xy, yaw: float) -> np.ndarray:
    """A vector of the pelvis' yaw-aligned frame (the stabilizer's) in world axes."""
    c, s = np.cos(yaw), np.sin(yaw)
    x, y = np.asarray(vector_xy, float)[:2]
    return np.array([c * x - s * y, s * x + c * y])


def along(vector_xy, yaw: float) -> np.ndarray:
    """The part of ``vector_xy`` along the heading ``yaw``."""
    heading = np.array([np.cos(yaw), np.sin(yaw)])
    return float(np.dot(vector_xy, heading)) * heading


def fitted_landing(
    stance: Foothold,
    planned: Foothold,
    following: Foothold | None,
    move_xy,
    params: StepAdjustmentParams,
    footsteps,
    robot,
    ground,
):
    """(landing, carried): ``planned`` moved as near to ``move_xy`` (capped at ``max_move``) as the footstep
    planner's rules allow beside ``stance``, and the move's part along the stance foot's heading, which the
    later footholds take too (walking.move_landing); (None, None) when no move toward it fits.

    The ``following`` foothold (the next step's, if any), carried, must still be a step the rules accept from
    the landing. The moves tried scale each component of the wanted move on its own (a grid of
    ``move_resolution`` fractions per axis): the legs' reach cuts a sideways move long before a backward one,
    so a push back and sideways still gets its step back when the step sideways does not fit.
    """
    move = np.asarray(move_xy, float)
    length = float(np.linalg.norm(move))
    if length > params.max_move:
        move = move * (params.max_move / length)
    fractions = np.linspace(0.0, 1.0, params.move_resolution + 1)[1:]
    candidates = np.stack(np.meshgrid(fractions, fractions), -1).reshape(-1, 2) * move
    candidates = candidates[np.argsort(np.linalg.norm(candidates - move, axis=1), kind="stable")]
    for shift in candidates:
        foot = make_foothold(planned.side, planned.position[:2] + shift, planned.yaw, planned.path_s, ground)
        carried = along(shift, stance.yaw)
        steps = [(stance, foot)]
        if following is not None:
            steps.append(
                (
                    foot,
                    make_foothold(
                        following.side, following.position[:2] + carried, following.yaw, following.path_s, ground
                    ),
                )
            )
        if all(step_is_safe(a, b, footsteps, robot) and within_stride(a, b, footsteps, robot) for a, b in steps):
            return foot, carried
    return None, None


@dataclass(frozen=True)
class LandingRequest:
    """A landing move the stabilizer needs: decided at ``t`` for the step landing at ``landing_time``, ``move``
    (m) in the pelvis' yaw-aligned frame (the stabilizer's)."""

    t: float
    landing_time: float
    move: np.ndarray


class LandingWatch:
    """The deciding half of step adjustment (the controller's, which has the measured state): once per step,
    ``decision_lead`` before its landing, the DCM error predicted at the landing; a request when that is more than
    ``deadband``. ``body`` (a stabilizer.BodyModel) finds the landing in a joint reference (:meth:`update`)."""

    def __init__(self, body, omega: float, params: StepAdjustmentParams = StepAdjustmentParams()):
        self.body = body
        self.omega = omega
        self.params = params
        self.decided = -np.inf  # landing time of the last step decided

    def update(self, t: float, stabilized, times, q) -> LandingRequest | None:
        """:meth:`decide` with the landing found in the reference ``times``, ``q`` (landing_ahead)."""
        lead = self.params.decision_lead
        return self.decide(t, stabilized, landing_ahead(self.body, times, q, t, stabilized.support, lead))

    def decide(self, t: float, stabilized, landing_time: float | None) -> LandingRequest | None:
        """The request of the period ``t`` (``stabilized``: its stabilizer.StabilizerOutput), for the swing that
        lands at ``landing_time`` (None: no landing within the lead), or None."""
        if landing_time is None or stabilized.support == "double" or not t < landing_time:
            return None
        if t < landing_time - self.params.decision_lead - 1e-9 or abs(landing_time - self.decided) < 1e-6:
            return None
        self.decided = landing_time
        error = predicted_dcm_error(stabilized.dcm_error, stabilized.desired_zmp, self.omega, landing_time - t)
        move = self.params.gain * error
        if np.linalg.norm(move) < self.params.deadband:
            return None
        return LandingRequest(t, landing_time, move)


#: A swing ankle this close (m) to the stance ankle's height has landed (stabilizer.SWING_CLEARANCE, 2 mm, already
#: counts a swing ending 33 ms before its planned landing as double support)
LANDED_CLEARANCE = 1e-4


def landing_ahead(body, times, q, t: float, support: str, lead: float) -> float | None:
    """The first time of the joint reference (``times``, ``q``) after ``t`` at which the swing under way at ``t``
    (``support``: the stance side) has landed, if that is within ``lead``; else None. A bisection over the
    reference's samples (a few leg FKs, once per step)."""
    if support == "double":
        return None
    swing = "left" if support == "right" else "right"

    def swinging(k: int) -> bool:
        ankles = body.state(q[k]).ankles
        return ankles[swing][2] - ankles[support][2] > LANDED_CLEARANCE

    times = np.asarray(times, float)
    lo = int(np.searchsorted(times, t + 1e-9)) - 1
    hi = min(int(np.searchsorted(times, t + lead + 1e-9)), len(times)) - 1
    if hi <= lo or swinging(hi):
        return None
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if swinging(mid):
            lo = mid
        else:
            hi = mid
    return float(times[hi])


def adjust_landing(model, pattern, t_from: float, move, params: StepAdjustmentParams = StepAdjustmentParams()):
    """(pattern, applied move, "") with the landing of the step in swing at ``t_from`` moved as near to ``move``
    (m, the pelvis' yaw-aligned frame at ``t_from``) as the footstep rules allow, from ``t_from`` on
    (walking.move_landing), or (None, None, why not). The applying half of step adjustment (the motion
    planner's, which has the footholds)."""
    from .walking import move_landing

    k = pattern.index_at(t_from)
    steps = pattern.timeline.steps
    i = int(pattern.gait.step_index[k])
    if not (0 <= i < len(steps) and steps[i].t_lift <= float(pattern.t[k]) < steps[i].t_land):
        return None, None, f"no step is in swing at {t_from:.3f} s"
    if steps[i].planned_to is not None:
        return None, None, f"the landing of the step in swing at {t_from:.3f} s was moved already"
    step, yaw = steps[i], float(pattern.pelvis_yaw[k])
    following = steps[i + 1].swing_to if i + 1 < len(steps) else None
    footsteps, robot, ground = model.params.footsteps, model.robot, model.ground
    landing, carried = fitted_landing(
        step.stance, step.swing_to, following, yaw_to_world(move, yaw), params, footsteps, robot, ground
    )
    if landing is None:
        return None, None, "no landing toward the move fits the footstep rules"
    moved = move_landing(model, pattern, t_from, landing, carried)
    return moved, yaw_to_world(landing.position[:2] - step.swing_to.position[:2], -yaw), ""


class StepAdjuster:
    """Both halves over one pattern (the pybullet harness), as in the integrated run: each period's stabilizer
    output and the pattern's joints decide (:class:`LandingWatch`), and a move applies ``delay`` later (the
    controller's request at t_k moves the reference from t_k + T on).

    ``pattern`` is the walk being played; :meth:`update` returns the adjusted one when it moved a landing.
    """

    def __init__(
        self, model, pattern, omega: float, params: StepAdjustmentParams = StepAdjustmentParams(), delay: float = 0.0
    ):
        from .stabilizer import BodyModel

        self.model = model
        self.pattern = pattern
        self.params = params
        self.delay = delay
        self.watch = LandingWatch(BodyModel(model.robot), omega, params)
        self.moves = []  # (t, step index, pattern-frame xy move) of the landings moved

    def update(self, t: float, stabilized):
        """The walk after this control period at time ``t``: a new pattern if a landing moved, else None.
        ``stabilized``: the stabilizer's StabilizerOutput of this period."""
        pattern = self.pattern
        request = self.watch.update(t, stabilized, pattern.t, pattern.q)
        if request is None:
            return None
        moved, _, _ = adjust_landing(self.model, pattern, t + self.delay, request.move, self.params)
        if moved is None:
            return None
        self.pattern = moved
        i = int(pattern.gait.step_index[pattern.index_at(t)])
        self.moves.append(
            (t, i, moved.timeline.steps[i].swing_to.position[:2] - pattern.timeline.steps[i].swing_to.position[:2])
        )
        return moved
