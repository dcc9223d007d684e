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


class StepAdjuster:
    """Decides each step's landing once, from the stabilizer's output, and keeps the walk it gives.

    ``pattern`` is the walk being played; :meth:`update` returns the adjusted one when it moved a landing.
    """

    def __init__(self, model, pattern, omega: float, params: StepAdjustmentParams = StepAdjustmentParams()):
        self.model = model
        self.pattern = pattern
        self.omega = omega
        self.params = params
        self.decided = set()  # (t_land of) steps whose landing was decided
        self.moves = []  # (t, step index, world xy move) of the landings moved

    def update(self, t: float, stabilized, pelvis_yaw: float):
        """The walk after this control period at time ``t``: a new pattern if a landing moved, else None.

        ``stabilized``: the stabilizer's StabilizerOutput of this period; ``pelvis_yaw``: the measured yaw that
        turns its yaw-aligned frame into the world's.
        """
        from .walking import move_landing

        pattern = self.pattern
        k = pattern.index_at(t)
        i = int(pattern.gait.step_index[k])
        if not 0 <= i < len(pattern.timeline.steps):
            return None
        step = pattern.timeline.steps[i]
        if stabilized.support == "double" or not step.t_lift <= t < step.t_land or step.t_land in self.decided:
            return None
        if t < step.t_land - self.params.decision_lead:
            return None
        self.decided.add(step.t_land)
        error = predicted_dcm_error(stabilized.dcm_error, stabilized.desired_zmp, self.omega, step.t_land - t)
        move = self.params.gain * yaw_to_world(error, pelvis_yaw)
        if np.linalg.norm(move) < self.params.deadband:
            return None
        steps = pattern.timeline.steps
        following = steps[i + 1].swing_to if i + 1 < len(steps) else None
        landing, carried = fitted_landing(
            step.stance,
            step.swing_to,
            following,
            move,
            self.params,
            self.model.params.footsteps,
            self.model.robot,
            self.model.ground,
        )
        if landing is None:
            return None
        self.pattern = move_landing(self.model, pattern, t, landing, carried)
        self.moves.append((t, i, landing.position[:2] - step.swing_to.position[:2]))
        return self.pattern
