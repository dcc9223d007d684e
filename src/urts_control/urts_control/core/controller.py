"""Per-agent tracking controller: observer (28), PID FTC law (18), feedback linearization (21).

Modes (same structure, same weights, so a comparison isolates the fault model):

* ``ftc`` -- the paper's controller: the augmented system (16) carries the
  actuator fault F1 on every input and the sensor faults F2 on the chosen
  measurement rows; u_fb = K xhat with K = [K_I K_P K_D K_F1 K_F2].
* ``baseline`` -- the same observer-based PID computed-torque controller
  without F1, F2 (a plain Luenberger observer of [int e; e; e']).

Per control period (agent-agnostic part in :class:`ObserverPid`):

1. e_m = x_m - r, e_m' = x_m' - r' from the measurement and the reference;
   int e from :class:`~.observer.ErrorIntegrator`; y = (C0 (x) I_n) [int e; e; e'] (eq. (26));
2. xhat from the discretized observer (28), u_fb = K xhat (eq. (18));
3. u = M(x_e)(r'' + u_fb) + H(x_e, x_e') with x_e = r + e_hat (eq. (21)), or
   M(r), H(r, r') when ``feedforward="reference"``;
4. actuator limits; the u_fb that the saturated input realizes drives the
   observer at the next period, and conditional integration stops windup.

The UAV adds Section IV.C (see reference_generator): the force rows of u are
turned into thrust and the roll/pitch references, which are command-filtered
so that r, r', r'' of the attitude channels are consistent.

Gains come from :func:`.design.design_gains` (A1's synthesis, core/synthesis.py),
cached on disk by a hash of the :class:`.design.DesignSpec`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from urts_common.frames import nearest_branch, wrap_angle

from .agents import BipedModel, UavModel, feedback_linearization, realized_feedback, thrust_axis
from .design import GainDesign
from .observer import DiscreteObserver, ErrorIntegrator, windup_mask
from .reference_generator import AttitudeCommandFilter, ThrustGuard, thrust_and_attitude

FEEDFORWARDS = ("estimated", "reference")


def yaw_on_branch(yaw, near: float) -> np.ndarray:
    """Wrapped yaw samples (a quaternion's) unwrapped, then moved by a multiple of 2 pi so the first
    lies within pi of ``near``: the unwrapped measured yaw, on which the yaw error's integral of
    eq. (9) runs."""
    yaw = np.unwrap(np.asarray(yaw, dtype=float))
    return yaw - yaw[0] + nearest_branch(yaw[0], near)


#: Points this close (s) to a sampling instant count as at it (sample_reference).
SAME_INSTANT_S = 1e-6


def sample_reference(times, values, rates, accelerations, t: float):
    """(r, r', r'') at ``t`` from trajectory points (t_i, r_i, r'_i, r''_i).

    The last point at or before t, advanced by its own derivatives
    (r_i + r'_i dt + r''_i dt^2 / 2, r'_i + r''_i dt, r''_i), so the three stay
    consistent between points; before the first point, the first point; after
    the last, its value held at rest (a stale reference stops the agent, it
    does not extrapolate it away). A point within ``SAME_INSTANT_S`` of t
    counts as at t: message times carry nanoseconds, and the same sample
    rebuilt from two windows with different header stamps differs in the
    last bits, which would otherwise pick the point before it (extrapolated)
    in one window and the point itself in the other.
    """
    times = np.asarray(times, dtype=float)
    if times.size == 0:
        raise ValueError("empty reference")
    if t >= times[-1] - SAME_INSTANT_S:
        return (
            np.array(values[-1], dtype=float),
            np.zeros_like(values[-1], dtype=float),
            np.zeros_like(values[-1], dtype=float),
        )
    i = max(int(np.searchsorted(times, t + SAME_INSTANT_S, side="right")) - 1, 0)
    dt = max(t - times[i], 0.0)
    r, rd, rdd = (np.asarray(v[i], dtype=float) for v in (values, rates, accelerations))
    return r + rd * dt + 0.5 * rdd * dt * dt, rd + rdd * dt, rdd


# ------------------------------------------------------------------ observer + PID (agent-agnostic)


class ObserverPid:
    """Eqs. (26), (28), (18) at the control period, in error coordinates, with anti-windup."""

    def __init__(self, design: GainDesign, period: float, anti_windup: bool = True):
        aug = design.aug
        n = aug.n_dof
        self.design = design
        self.n_dof = n
        self.period = float(period)
        self.observer = DiscreteObserver.from_continuous(aug.A, aug.B, aug.C, design.L, period)
        self.K = np.asarray(design.K, dtype=float)
        self.C = aug.C
        self.measurement_map = aug.C[:, aug.plant]  # C0 (x) I_n
        self._plant_pinv = np.linalg.pinv(self.measurement_map)
        self._integral_gain = np.diag(self.K[:, :n]).copy()  # K_I,ii
        self._f1_selector = aug.C1  # f1 = C1 F1
        self._f1 = aug.f1
        self._f2 = slice(aug.f2.start, aug.f2.start + aug.n_sensor_faults)  # f2(t) is the window's first block
        self.integrator = ErrorIntegrator(n, period)
        self.anti_windup = anti_windup
        self.reset()

    def reset(self) -> None:
        self.integrator.reset()
        self.estimate = None
        self.residual = 0.0
        self._applied_feedback = np.zeros(self.n_dof)
        self._last_sensor = None  # (int x, r) of the previous period, for a measured integral

    def update(self, error: np.ndarray, error_rate: np.ndarray, state_integral=None, reference=None) -> np.ndarray:
        """u_fb = K xhat_k (eq. (18)) after folding in the measurement of period k.

        ``state_integral`` is int x from an integral sensor (eq. (9)); then the
        integral row is int x - int r (eq. (26)) with int r integrated here from
        ``reference``. Without it, the measured error is integrated.
        """
        n = self.n_dof
        increment = None
        if state_integral is not None:
            state_integral = np.asarray(state_integral, dtype=float)
            if self._last_sensor is not None:
                last_integral, last_reference = self._last_sensor
                increment = state_integral - last_integral - 0.5 * self.period * (reference + last_reference)
            self._last_sensor = (state_integral, np.array(reference, dtype=float))
        integral = self.integrator.update(error, increment)
        y = self.measurement_map @ np.concatenate((integral, error, error_rate))
        if self.estimate is None:  # first sample: plant error from y, faults unknown (zero)
            self.estimate = np.zeros(self.K.shape[1])
            self.estimate[: 3 * n] = self._plant_pinv @ y
        else:
            self.estimate = self.observer.step(self.estimate, self._applied_feedback, y)
            frozen = self.integrator.frozen
            if frozen.any():
                self.estimate[:n][frozen] = integral[frozen]
        self.residual = float(np.linalg.norm(y - self.C @ self.estimate))
        return self.K @ self.estimate

    def commit(self, commanded: np.ndarray, realized: np.ndarray, error: np.ndarray, clipped: np.ndarray) -> None:
        """Record the u_fb the actuators delivered and decide which integrals freeze next period."""
        self._applied_feedback = realized
        if self.anti_windup:
            self.integrator.frozen = windup_mask(commanded, realized, self._integral_gain * error) & clipped

    @property
    def error_estimate(self) -> np.ndarray:
        return self.estimate[self.n_dof : 2 * self.n_dof]

    @property
    def error_rate_estimate(self) -> np.ndarray:
        return self.estimate[2 * self.n_dof : 3 * self.n_dof]

    @property
    def actuator_fault(self) -> np.ndarray:
        """f1 estimate in the linearized input channel (acceleration units, d3 of eq. (24))."""
        if self._f1.stop == self._f1.start:
            return np.zeros(self.n_dof)
        return self._f1_selector @ self.estimate[self._f1]

    @property
    def sensor_fault(self) -> np.ndarray:
        return self.estimate[self._f2].copy()


# ------------------------------------------------------------------ agents


@dataclass
class ControlStep:
    """One period's output. ``actuator_fault`` is d1 of eq. (10) in input units (-M f1_hat)."""

    command: np.ndarray
    virtual_input: np.ndarray
    feedback: np.ndarray
    reference: np.ndarray
    reference_rate: np.ndarray
    reference_acceleration: np.ndarray
    state_estimate: np.ndarray
    rate_estimate: np.ndarray
    actuator_fault: np.ndarray
    sensor_fault: np.ndarray
    residual: float
    saturated: np.ndarray
    guarded: bool = False
    extras: dict = field(default_factory=dict)


def _check_choice(name, value, allowed):
    if value not in allowed:
        raise ValueError(f"{name} must be one of {allowed}, got {value!r}")


class _TrackingController:
    """What both agents' controllers share: the observer PID, the point the feedforward is taken at (step 3 of
    the module doc) and the period's :class:`ControlStep`."""

    def __init__(self, model, design: GainDesign, period: float, feedforward: str, anti_windup: bool):
        _check_choice("feedforward", feedforward, FEEDFORWARDS)
        self.model = model
        self.pid = ObserverPid(design, period, anti_windup)
        self.feedforward = feedforward

    def reset(self) -> None:
        self.pid.reset()

    def _linearize(self, r: np.ndarray, rd: np.ndarray):
        """(x_e, x_e', M, H) of eq. (21) for the reference ``r``, ``rd`` once the PID has folded in the period's
        measurement; M and H at the estimate or at the reference as ``feedforward`` says."""
        x_e = r + self.pid.error_estimate
        xd_e = rd + self.pid.error_rate_estimate
        at, at_rate = (x_e, xd_e) if self.feedforward == "estimated" else (r, rd)
        return x_e, xd_e, self.model.mass_matrix(at), self.model.bias_forces(at, at_rate)

    def _output(self, r, rd, rdd, x_e, xd_e, mass, **step) -> ControlStep:
        """The period's ControlStep once the PID has committed it (its fault estimates are the updated ones);
        ``step``: the agent's own fields (command, virtual input, feedback, saturation ...)."""
        return ControlStep(
            reference=r,
            reference_rate=rd,
            reference_acceleration=rdd,
            state_estimate=x_e,
            rate_estimate=xd_e,
            actuator_fault=-(mass @ self.pid.actuator_fault),
            sensor_fault=self.pid.sensor_fault,
            residual=self.pid.residual,
            **step,
        )


class JointTrackingController(_TrackingController):
    """Fully actuated agent (the biped's joints): the reference generator is the identity."""

    def __init__(
        self,
        model: BipedModel,
        design: GainDesign,
        period: float,
        effort_limit,
        feedforward: str = "estimated",
        anti_windup: bool = True,
    ):
        super().__init__(model, design, period, feedforward, anti_windup)
        self.effort_limit = np.broadcast_to(np.asarray(effort_limit, dtype=float), (model.n_dof,)).copy()

    def step(
        self, position, velocity, reference, reference_rate, reference_acceleration, position_integral=None
    ) -> ControlStep:
        """``position_integral``: int q from an integral sensor (eq. (9)), if there is one."""
        r, rd, rdd = (np.asarray(v, dtype=float) for v in (reference, reference_rate, reference_acceleration))
        error = np.asarray(position, dtype=float) - r
        error_rate = np.asarray(velocity, dtype=float) - rd
        feedback = self.pid.update(error, error_rate, position_integral, r)
        x_e, xd_e, mass, bias = self._linearize(r, rd)
        torque = feedback_linearization(mass, bias, rdd, feedback)
        command = np.clip(torque, -self.effort_limit, self.effort_limit)
        clipped = command != torque
        realized = realized_feedback(mass, bias, rdd, command) if clipped.any() else feedback
        self.pid.commit(feedback, realized, error, clipped)
        return self._output(
            r, rd, rdd, x_e, xd_e, mass, command=command, virtual_input=torque, feedback=feedback, saturated=clipped
        )


class UavTrackingController(_TrackingController):
    """Quadrotor: eq. (21) on x = [X; Theta], then Section IV.C to thrust and roll/pitch references.

    DOFs [x y z roll pitch yaw]; the reference gives position and yaw with
    their first two derivatives, roll and pitch come from the command filter.
    Commands are [F, tau_x, tau_y, tau_z], clipped to QuadrotorParams limits.
    """

    def __init__(
        self,
        model: UavModel,
        design: GainDesign,
        period: float,
        feedforward: str = "estimated",
        attitude_bandwidth: float = 25.0,
        guard: ThrustGuard | None = None,
        anti_windup: bool = True,
    ):
        super().__init__(model, design, period, feedforward, anti_windup)
        p = model.params
        self.guard = guard or ThrustGuard(min_lift=0.1 * p.mass * p.gravity)
        self.attitude_filter = AttitudeCommandFilter(attitude_bandwidth, period)
        self.lower = np.array([p.thrust_min, *(-np.asarray(p.torque_max))])
        self.upper = np.array([p.thrust_max, *p.torque_max])
        self._started = False

    def reset(self) -> None:
        super().reset()
        self._started = False

    def step(
        self,
        pose,
        rates,
        position_ref,
        velocity_ref,
        acceleration_ref,
        yaw_ref: float,
        yaw_rate_ref: float = 0.0,
        yaw_acceleration_ref: float = 0.0,
        pose_integral=None,
    ) -> ControlStep:
        """``pose`` = [x y z roll pitch yaw], ``rates`` = its time derivative (Euler rates, see UavModel.euler_rates).

        ``pose_integral``: int of the (unwrapped) pose from an integral sensor (eq. (9)), if there is one.
        """
        pose = np.asarray(pose, dtype=float)
        rates = np.asarray(rates, dtype=float)
        if not self._started:
            self.attitude_filter.reset(pose[3:5])  # start the tilt reference where the vehicle is
            self._started = True
        tilt, tilt_rate, _ = self.attitude_filter.output(self.attitude_filter.state[:, 0])
        r = np.concatenate((position_ref, tilt, (yaw_ref,)))
        rd = np.concatenate((velocity_ref, tilt_rate, (yaw_rate_ref,)))
        error = pose - r
        error[5] = wrap_angle(error[5])
        error_rate = rates - rd
        feedback = self.pid.update(error, error_rate, pose_integral, r)

        x_e, xd_e, mass, bias = self._linearize(r, rd)
        force = mass[:3, :3] @ (np.asarray(acceleration_ref) + feedback[:3]) + bias[:3]
        body_z = thrust_axis(x_e[3], x_e[4], x_e[5])
        solved = thrust_and_attitude(force, yaw_ref, self.guard, body_z)
        raw_tilt = (solved.roll, solved.pitch)
        _, _, tilt_acceleration = self.attitude_filter.output(raw_tilt)
        rdd = np.concatenate((acceleration_ref, tilt_acceleration, (yaw_acceleration_ref,)))
        torque = mass[3:, 3:] @ (rdd[3:] + feedback[3:]) + bias[3:]
        self.attitude_filter.advance(raw_tilt)

        wanted = np.concatenate(((solved.thrust,), torque))
        command = np.minimum(np.maximum(wanted, self.lower), self.upper)
        clipped_channels = command != wanted
        # u_fb the actuators deliver (eq. (21) inverted): the force is the thrust along the current
        # axis, so a tilt lag is known input, not fault; M is block diagonal
        realized = feedback.copy()
        realized[:3] = (body_z * command[0] - bias[:3]) / mass[0, 0] - rdd[:3]
        if clipped_channels[1:].any():
            realized[3:] = np.linalg.solve(mass[3:, 3:], command[1:] - bias[3:]) - rdd[3:]
        position_clipped = bool(clipped_channels[0] or solved.guarded)
        clipped = np.array([position_clipped] * 3 + list(clipped_channels[1:]))
        self.pid.commit(feedback, realized, error, clipped)
        return self._output(
            r,
            rd,
            rdd,
            x_e,
            xd_e,
            mass,
            command=command,
            virtual_input=np.concatenate((force, torque)),
            feedback=feedback,
            saturated=clipped_channels,
            guarded=solved.guarded,
            extras={"raw_tilt": raw_tilt},
        )
