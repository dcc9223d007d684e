"""The H-infinity FTC as the outer loop of position-servoed joints (biped servo actuation).

Why: in pybullet the biped does not walk under joint torques from eq. (21),
whatever model the feedback linearization uses (docs/motion.md), but it walks
under joint position servos. Small humanoids are built that way: each joint's
servo closes its own stiff position loop. Here the paper's observer-based PID
FTC (16)-(18) runs on top of those servos, as the paper's controller runs on
top of the vehicle: eq. (21) is applied to the servoed joint, whose input is
the acceleration of its target trajectory, so M = I and H = 0 (what the servo
does not deliver -- lag, sag under load, a weak joint -- is the actuator fault
f1 that the observer estimates and the law cancels).

Per control period k, with (r, r', r'') the walking reference and y the
measured joints:

    v_k = r''_k + u_fb,k        u_fb = K xhat (eq. (18)), eq. (21) with M = I, H = 0
    c'' = u_fb over the period (the correction of the target, from c = c' = 0)
    servo target q_s(t) = r(t) + c(t),  q_s'(t) = r'(t) + c'(t)

so the target's acceleration is v and the error e = q - r follows e'' = u_fb + f1
as in the linearised error system (27). Only the correction is integrated, not
r'', so nothing drifts from the reference the pattern planned.

A constant offset d on a servo's target (an actuator fault of the servoed joint, in rad) makes e jump by d
and is then absorbed by the correction: c settles at -d, while f1 = e'' - u_fb is nonzero only during the
transient. So the loop's estimate of such a fault, in the units of the servo's input, is
:meth:`ServoOuterLoop.target_offset_estimate`, -c (it also holds what the servo sags under load).
"""

from __future__ import annotations

import numpy as np

from .controller import ControlStep, JointTrackingController


class ServoedJointModel:
    """M = I, H = 0: a joint whose input is the acceleration of its servo target."""

    def __init__(self, n_dof: int):
        self.n_dof = n_dof
        self._identity = np.eye(n_dof)
        self._zero = np.zeros(n_dof)

    def mass_matrix(self, q) -> np.ndarray:
        return self._identity

    def bias_forces(self, q, qd) -> np.ndarray:
        return self._zero


class ServoOuterLoop:
    """JointTrackingController over a ServoedJointModel, plus the target correction c (see the module doc)."""

    def __init__(self, design, period: float, acceleration_limit: float = 2000.0, correction_limit: float = 0.5):
        n = design.aug.n_dof
        self.controller = JointTrackingController(
            ServoedJointModel(n), design, period, acceleration_limit, feedforward="reference"
        )
        self.period = float(period)
        self.correction_limit = float(correction_limit)
        self.correction = np.zeros(n)
        self.correction_rate = np.zeros(n)
        self._feedback = None  # u_fb of the last period; None until the first step (and after a reset)

    def reset(self) -> None:
        self.controller.reset()
        self.correction[:] = 0.0
        self.correction_rate[:] = 0.0
        self._feedback = None

    def step(self, position, velocity, reference, reference_rate, reference_acceleration) -> ControlStep:
        """Period k: move c, c' on by the period just ended, then fold in the measurement; the correction
        then runs with this period's u_fb until the next call."""
        if self._feedback is not None:
            self.correction, self.correction_rate = self.correction_at(self.period)
        out = self.controller.step(position, velocity, reference, reference_rate, reference_acceleration)
        # the realised u_fb (after the acceleration limit) is what the target gets
        self._feedback = out.command - np.asarray(reference_acceleration, dtype=float)
        return out

    def target_offset_estimate(self) -> np.ndarray:
        """The offset on each servo's target that the loop has absorbed, rad: -c (see the module docstring)."""
        return -self.correction

    def correction_at(self, elapsed: float) -> tuple[np.ndarray, np.ndarray]:
        """(c, c') ``elapsed`` seconds after the last step, under its constant u_fb."""
        tau = float(np.clip(elapsed, 0.0, self.period))
        feedback = 0.0 if self._feedback is None else self._feedback
        c = self.correction + self.correction_rate * tau + 0.5 * feedback * tau * tau
        return np.clip(c, -self.correction_limit, self.correction_limit), self.correction_rate + feedback * tau
