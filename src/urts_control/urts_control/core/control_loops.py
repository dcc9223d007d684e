"""What a deployed controller answers to the measurement of t_k: the per-agent policies around the control law.

The node (urts_control.node) converts messages and routes them; these classes hold everything it decides:

* :class:`UavLoop` -- the H-infinity FTC of the UAV (paper Section IV, eqs. (18), (21), (28)). Before the first
  reference a UAV on the ground keeps its motors off and an airborne one hovers where it was first measured; a
  landed UAV whose reference rests on the ground keeps its motors off too (the ground's support is not learnt as an
  actuator fault). The yaw reference goes on the branch of the unwrapped measured yaw, on which eq. (9)'s
  integral runs.
* :class:`TorqueJointLoop` -- the biped's joint-torque FTC; it holds the first measured posture before a reference.
* :class:`ServoLoop` -- a servo biped: joint position targets for t_k+1, the reference shifted by the balance
  stabilizer (urts_motion.core.stabilizer) and corrected by the FTC as the servos' outer loop
  (:mod:`.servo_outer_loop`).

A loop that meets a value that is not finite answers safely (zero efforts and a reset; a servo biped its last
targets) and says why in :attr:`LoopAnswer.warning`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from urts_common.frames import euler_from_quaternion, nearest_branch
from urts_common.urdf import QUAD_LANDING_HEIGHT

from .controller import SAME_INSTANT_S, ControlStep, sample_reference, yaw_on_branch

#: A UAV whose measured CoM height is below this is on the ground (its CoM rests at QUAD_LANDING_HEIGHT).
LANDED_HEIGHT = QUAD_LANDING_HEIGHT + 0.05


@dataclass
class LoopAnswer:
    """The answer to one measurement and what the controller's status reports of it.

    ``command`` holds efforts (UAV, torque biped) or joint position targets (servo biped); None: no answer (a servo
    biped whose first measurement is not finite has no posture to hold). ``step`` is the FTC's period (fault
    estimates, residual, saturation), None where no FTC ran.
    """

    command: np.ndarray | None
    mode: str
    step: ControlStep | None = None
    tracking_error: float = 0.0
    warning: str | None = None
    #: a servo biped's step adjustment: the landing move its stabilizer needs (urts_motion.core.step_adjustment)
    landing_request: object | None = None

    @property
    def residual(self) -> float:
        return self.step.residual if self.step is not None else (0.0 if self.mode == "hold" else float("nan"))

    def saturated(self, n: int) -> np.ndarray:
        return np.asarray(self.step.saturated, bool) if self.step is not None else np.zeros(n, dtype=bool)


NON_FINITE_COMMAND = "non-finite command (non-finite measurement or diverged loop): controller reset, zero command"


def _estimate_error(controller) -> float:
    """|e_hat|, the observer's tracking-error estimate (0 before its first period)."""
    pid = controller.pid
    return 0.0 if pid.estimate is None else float(np.linalg.norm(pid.error_estimate))


def _effort_answer(controller, integral_sensor, out, mode: str) -> LoopAnswer:
    """The efforts of ``out``, or zeros and a reset (controller and measured integral) when they are not finite."""
    if np.isfinite(out.command).all():
        return LoopAnswer(out.command, mode, out, _estimate_error(controller))
    controller.reset()
    if integral_sensor is not None:
        integral_sensor.reset()
    return LoopAnswer(np.zeros_like(out.command), mode, out, _estimate_error(controller), NON_FINITE_COMMAND)


class UavLoop:
    """The UAV's answer per period (module docstring): hold policy, yaw branch, eq. (9)'s measured integral."""

    def __init__(self, controller, mode: str, integral_sensor=None):
        self.controller = controller
        self.mode = mode
        self.integral_sensor = integral_sensor  # None: the controller integrates the measured position error
        self.reference = None  # (times, r, r', r'') with r = [x y z yaw]
        self.hold = None  # ("landed", None) or ("hover", [x y z yaw]): what is held until a reference arrives
        self.measured_yaw = None  # unwrapped along the run

    def set_reference(self, times, position, yaw, velocity, yaw_rate, acceleration, yaw_acc) -> None:
        """A reference as a message carries it: yaw wrapped (a quaternion's). Each window goes on the branch the
        vehicle is on: one that starts past +-pi (a look-around) would be off by 2 pi and wind the integral up."""
        yaw = np.unwrap(yaw) if self.measured_yaw is None else yaw_on_branch(yaw, self.measured_yaw)
        self.reference = (
            times,
            np.column_stack((position, yaw)),
            np.column_stack((velocity, yaw_rate)),
            np.column_stack((acceleration, yaw_acc)),
        )

    def measured_integral(self, t: float, pose, rates):
        """int x for eq. (9) from the measurements, or None: the controller integrates the position error."""
        return None if self.integral_sensor is None else self.integral_sensor.update(t, pose, rates)

    def step(self, t: float, pose: np.ndarray, rates: np.ndarray) -> LoopAnswer:
        """``pose`` = [x y z roll pitch yaw], ``rates`` = [x' y' z' roll' pitch' yaw'] measured at ``t``."""
        self.measured_yaw = pose[5] if self.measured_yaw is None else float(nearest_branch(pose[5], self.measured_yaw))
        integral = self.measured_integral(t, pose, rates)
        landed = pose[2] < LANDED_HEIGHT
        if self.reference is None:
            if self.hold is None:
                self.hold = ("landed", None) if landed else ("hover", pose[[0, 1, 2, 5]])
            (r, rd, rdd), mode = (self.hold[1], np.zeros(4), np.zeros(4)), "hold"
            on_ground = self.hold[0] == "landed"
        else:
            (r, rd, rdd), mode = sample_reference(*self.reference, t), self.mode
            on_ground = landed and r[2] < LANDED_HEIGHT and rd[2] <= 0.0
        if on_ground:
            self.controller.reset()
            return LoopAnswer(np.zeros(4), "hold", tracking_error=_estimate_error(self.controller))
        out = self.controller.step(pose, rates, r[:3], rd[:3], rdd[:3], r[3], rd[3], rdd[3], integral)
        answer = _effort_answer(self.controller, self.integral_sensor, out, mode)
        if answer.warning and self.integral_sensor is not None:
            self.measured_yaw = None  # int x restarts from the next measured pose, and the yaw branch with it
        return answer


class _JointReference:
    """The latest joint reference (times, q_r, q_r', q_r''), or the first measured posture held before one."""

    def __init__(self, mode: str):
        self.mode = mode
        self.reference = None
        self.hold = None

    def at(self, t: float):
        """((r, r', r'') at t, status mode)."""
        if self.reference is None:
            zeros = np.zeros_like(self.hold)
            return (self.hold, zeros, zeros), "hold"
        return sample_reference(*self.reference, t), self.mode


class TorqueJointLoop(_JointReference):
    """A biped under the joint-torque FTC (scenario ``control.biped_actuation: torque``)."""

    def __init__(self, controller, mode: str, integral_sensor=None):
        super().__init__(mode)
        self.controller = controller
        self.integral_sensor = integral_sensor

    def step(self, t: float, q: np.ndarray, qd: np.ndarray) -> LoopAnswer:
        if self.hold is None:
            self.hold = q.copy()
        (r, rd, rdd), mode = self.at(t)
        integral = None if self.integral_sensor is None else self.integral_sensor.update(t, q, qd)
        out = self.controller.step(q, qd, r, rd, rdd, integral)
        return _effort_answer(self.controller, self.integral_sensor, out, mode)


class ServoLoop(_JointReference):
    """A servo biped: each measurement t_k is answered with the joint position targets for t_k+1.

    The sim ramps each servo's target from the last command to this one over the period, so the answer is where
    the target must be at its end: q_r(t_k + T) shifted by the balance stabilizer (computed at t_k, from the
    measurement and q_r(t_k); the shift applies to the reference of both instants alike), plus the outer loop's
    correction c(t_k + T) when the FTC runs. With a ``landing_watch`` the answer carries the landing move the
    stabilizer needs once per step (step adjustment: the motion planner moves the reference from t_k + T on).
    Before any reference: the first measured posture. A measurement or
    reference that is not finite is not passed on: the last targets are sent again and the outer loop and the
    stabilizer restart.
    """

    def __init__(self, period: float, mode: str = "servo", balance=None, outer_loop=None, landing_watch=None):
        super().__init__(mode)
        self.period = period
        self.balance = balance  # urts_motion.core.stabilizer.BalanceStabilizer, or None
        self.outer_loop = outer_loop  # core.servo_outer_loop.ServoOuterLoop, or None
        self.landing_watch = landing_watch  # urts_motion.core.step_adjustment.LandingWatch (with balance), or None
        self.targets = None

    def reaches(self, t: float) -> bool:
        """Whether the reference covers t + T (the reference lockstep answers t_k only once it does)."""
        return self.reference is not None and self.reference[0][-1] >= t + self.period - SAME_INSTANT_S

    def step(self, t: float, q, qd, pelvis=None, zmp=None) -> LoopAnswer:
        """``pelvis`` = (position, quaternion) in the world (the stabilizer's input), ``zmp`` the measured ZMP in
        the world or None when the feet carry no load."""
        if self.hold is None:
            if not np.isfinite(q).all():
                return LoopAnswer(None, "hold", warning="non-finite first measurement: no posture to hold yet")
            self.hold = q.copy()
            self.targets = self.hold
        (r, rd, rdd), mode = self.at(t)
        ahead = self.at(t + self.period)[0][0]
        request = None
        if self.balance is not None and mode != "hold" and np.isfinite(np.concatenate((q, r, ahead))).all():
            # the stabilizer compares the measured body of t_k with the reference of t_k: given q_r(t_k + T)
            # instead, it read the next 10 ms of planned motion as an error (docs/decisions.md)
            balanced = self._balanced(r, q, pelvis, zmp)
            shift = balanced.q - r
            ahead, r = ahead + shift, r + shift
            if self.landing_watch is not None:
                request = self.landing_watch.update(t, balanced, self.reference[0], self.reference[1])
        out, target = None, ahead
        if self.outer_loop is not None and np.isfinite(np.concatenate((q, qd, r, rd, rdd))).all():
            out = self.outer_loop.step(q, qd, r, rd, rdd)
            target = ahead + self.outer_loop.correction_at(self.period)[0]
        warning = None
        if not np.isfinite(target).all():
            warning = "non-finite measurement or reference: holding the last targets"
            target, out, request = self.targets, None, None
            if self.outer_loop is not None:
                self.outer_loop.reset()
            if self.balance is not None:
                self.balance.reset()
        self.targets = target
        if out is None:
            error = target - q
            tracking = float(np.linalg.norm(error)) if np.isfinite(error).all() else float("nan")
            return LoopAnswer(target, "servo", None, tracking, warning, request)
        # the actuator channels are the servo targets (rad): the estimate of an offset on them is the correction
        # the loop has absorbed, not f1 (rad/s^2, nonzero only while it moves; core.servo_outer_loop)
        out = replace(out, actuator_fault=self.outer_loop.target_offset_estimate())
        return LoopAnswer(target, mode, out, _estimate_error(self.outer_loop.controller), warning, request)

    def _balanced(self, q_ref, q, pelvis, zmp):
        from urts_motion.core.stabilizer import relative_to_pelvis

        position, orientation = pelvis
        roll, pitch, yaw = euler_from_quaternion(orientation)
        local_zmp = None if zmp is None else relative_to_pelvis(zmp, position, yaw)
        return self.balance.step(q_ref, q, (roll, pitch), local_zmp)
