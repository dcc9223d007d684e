"""UAV reference generator, paper Section IV.C.

The tracking law (21) treats the UAV as fully actuated: it returns a virtual
input u = [f_x f_y f_z tau_x tau_y tau_z]. The real actuators are the thrust F
along body z and the three torques, so the force part is realized by tilting:
solve f = R(Theta) [0 0 F]^T with Theta = [phi_r theta_r psi_r] for F, phi_r
and theta_r given psi_r (three equations, three unknowns). phi_r and theta_r
become the roll and pitch references of the attitude channels, whose
derivatives enter r, r' and r'' of eq. (21); :class:`AttitudeCommandFilter`
supplies them consistently.

Solving the paper's equations exactly. With R = Rz(psi) Ry(theta) Rx(phi) and
f' = Rz(-psi) f = [a b c],

    Ry(theta) Rx(phi) e3 = [sin(theta) cos(phi), -sin(phi), cos(theta) cos(phi)] = f'/|f|,

so theta_r = atan2(a, c) and phi_r = atan2(-b, sqrt(a^2 + c^2)). This gives
the same b3 = f/|f| as the b3/c1/b2/b1 construction of the shared notes, but
that construction's R has a ZYX yaw that differs from psi_r at second order
in the tilt; the closed form keeps psi_r exact, as the paper asks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm


@dataclass(frozen=True)
class ThrustGuard:
    """Limits that keep f = R(Theta) [0 0 F] solvable and the vehicle upright.

    ``min_lift`` (N) is the least upward component of the commanded force: a
    non-positive or horizontal f has no upright attitude that realizes it, so
    f_z is raised to ``min_lift``. ``max_tilt`` (rad) bounds the angle between
    f and the vertical by shrinking the horizontal part (altitude has
    priority over lateral motion).
    """

    min_lift: float
    max_tilt: float = math.radians(60.0)

    def __post_init__(self):
        if self.min_lift <= 0:
            raise ValueError(f"min_lift must be positive, got {self.min_lift}")
        if not 0 < self.max_tilt < math.pi / 2:
            raise ValueError(f"max_tilt must be in (0, pi/2), got {self.max_tilt}")


@dataclass(frozen=True)
class ThrustAttitude:
    thrust: float  # F >= 0 (N), before actuator saturation
    roll: float  # phi_r (rad)
    pitch: float  # theta_r (rad)
    force: tuple  # the force the attitude realizes (f after the guard), world frame
    guarded: bool  # True when the guard changed f


def thrust_and_attitude(force, yaw: float, guard: ThrustGuard, body_z=None) -> ThrustAttitude:
    """Map the virtual force f (world frame) and psi_r to F, phi_r, theta_r (Section IV.C).

    ``body_z`` is the current thrust axis R(Theta) e3 (estimated attitude); when
    given, F = f . body_z, the component of f the rotors can produce now
    (a tilt lag then costs thrust instead of pushing sideways). Without it,
    F = |f|, the thrust once the attitude reaches its reference.
    """
    fx, fy, fz = (float(v) for v in force)
    guarded = False
    if fz < guard.min_lift:
        fz, guarded = guard.min_lift, True
    horizontal = math.hypot(fx, fy)
    max_horizontal = fz * math.tan(guard.max_tilt)
    if horizontal > max_horizontal:
        scale = max_horizontal / horizontal
        fx, fy, guarded = fx * scale, fy * scale, True
    c_psi, s_psi = math.cos(yaw), math.sin(yaw)
    a = c_psi * fx + s_psi * fy  # f in the yaw frame
    b = -s_psi * fx + c_psi * fy
    pitch = math.atan2(a, fz)
    roll = math.atan2(-b, math.hypot(a, fz))
    if body_z is None:
        thrust = math.sqrt(fx * fx + fy * fy + fz * fz)
    else:
        thrust = max(0.0, fx * body_z[0] + fy * body_z[1] + fz * body_z[2])
    return ThrustAttitude(thrust, roll, pitch, (fx, fy, fz), guarded)


class AttitudeCommandFilter:
    """Second-order command filter giving phi_r, theta_r with exact derivatives.

    The raw angles of :func:`thrust_and_attitude` depend on the feedback term,
    so they have no analytic derivatives and differencing them would amplify
    noise. Each channel instead passes through

        a'' = omega^2 (a_raw - a) - 2 zeta omega a',

    discretized exactly with a_raw held over the control period (zero-order
    hold), so (a, a', a'') are the value and true derivatives of one C^1
    signal: the r, r', r'' that enter eq. (21) and the error state agree with
    each other. ``bandwidth`` omega must sit above the position loop and below
    the attitude loop; its lag is a disturbance the position loop absorbs.
    """

    def __init__(self, bandwidth: float, period: float, damping: float = 1.0, channels: int = 2):
        if bandwidth <= 0 or period <= 0 or damping <= 0:
            raise ValueError("bandwidth, period and damping must be positive")
        self.omega2 = bandwidth**2
        self.two_zeta_omega = 2.0 * damping * bandwidth
        continuous = np.array([[0.0, 1.0, 0.0], [-self.omega2, -self.two_zeta_omega, self.omega2], [0.0, 0.0, 0.0]])
        step = expm(continuous * period)
        self._transition = step[:2, :2].copy()
        self._input = step[:2, 2].copy()
        self.state = np.zeros((channels, 2))  # per channel: [a, a']

    def reset(self, angles) -> None:
        """Start at rest at ``angles``."""
        self.state[:, 0] = angles
        self.state[:, 1] = 0.0

    def output(self, raw) -> tuple:
        """(a, a', a'') now, with ``raw`` the input held over the coming period."""
        angle, rate = self.state[:, 0], self.state[:, 1]
        acceleration = self.omega2 * (np.asarray(raw) - angle) - self.two_zeta_omega * rate
        return angle.copy(), rate.copy(), acceleration

    def advance(self, raw) -> None:
        """Propagate one control period with ``raw`` held (exact ZOH)."""
        self.state = self.state @ self._transition.T + np.outer(raw, self._input)
