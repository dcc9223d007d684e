"""Quadrotor body in pybullet, driven by the Newton-Euler model of eq. (3).

Inputs are the total thrust F along body z and the body torques tau
(ActuatorCommand order: thrust, torque_x, torque_y, torque_z), saturated at
the limits of :class:`QuadrotorParams`. Every physics step we apply, at the
CoM,

    f   = R(Theta) [0 0 F]^T - K_F Xdot + f_wind     (world frame)
    tau = tau_cmd - K_tau omega_b                    (body frame)

and pybullet adds gravity f_g and the gyroscopic term omega x J omega, so
the body obeys m Xddot = f + f_g and J omegadot + omega x J omega = tau:
eq. (3) with the body rates omega_b in place of Thetadot (the usual reading
of the paper's compact notation; the two agree near hover). External forces
in pybullet last one step, hence the per-step call.
"""

from __future__ import annotations

import numpy as np
import pybullet

from urts_common.frames import yaw_quaternion
from urts_common.robots import QuadrotorParams
from urts_common.urdf import QUAD_LANDING_HEIGHT, quadrotor_urdf_file

from .rigid import BodyState, read_base_state


class Quadrotor:
    """One quadrotor: spawn, saturate inputs, apply eq. (3) forces, read state."""

    def __init__(self, client: int, params: QuadrotorParams, position, yaw: float = 0.0):
        self.client = client
        self.params = params
        self.body = pybullet.loadURDF(
            quadrotor_urdf_file(params),
            list(position),
            yaw_quaternion(yaw).tolist(),
            flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=client,
        )
        # Bullet's default velocity damping (0.04) would add to K_F and K_tau: eq. (3) has only those.
        pybullet.changeDynamics(self.body, -1, linearDamping=0.0, angularDamping=0.0, physicsClientId=client)
        self._lower = np.array([params.thrust_min, *(-np.asarray(params.torque_max))])
        self._upper = np.array([params.thrust_max, *params.torque_max])
        self._drag_force = tuple(float(k) for k in params.drag_force)
        self._drag_torque = tuple(float(k) for k in params.drag_torque)

    @staticmethod
    def resting_height() -> float:
        """CoM height when the quadrotor sits on flat ground."""
        return QUAD_LANDING_HEIGHT

    def saturate(self, command) -> np.ndarray:
        """Clip [F, tau_x, tau_y, tau_z] to the actuator limits."""
        return np.clip(np.asarray(command, dtype=float), self._lower, self._upper)

    def state(self) -> BodyState:
        return read_base_state(self.client, self.body)

    def apply(self, command, wind_force=(0.0, 0.0, 0.0)) -> None:
        """Apply eq. (3)'s thrust, torques, damping and wind for the next physics step."""
        self.apply_saturated(self.saturate(command).tolist(), wind_force)

    def apply_saturated(self, u, wind_force) -> None:
        """:meth:`apply` for an input already within the limits (plain floats: this runs every physics step)."""
        c = self.client
        position, orientation = pybullet.getBasePositionAndOrientation(self.body, physicsClientId=c)
        v, w = pybullet.getBaseVelocity(self.body, physicsClientId=c)
        r = pybullet.getMatrixFromQuaternion(orientation)  # row-major R, body to world
        kf, kt = self._drag_force, self._drag_torque
        thrust = u[0]
        force = [r[3 * i + 2] * thrust - kf[i] * v[i] + wind_force[i] for i in range(3)]
        rates = [r[i] * w[0] + r[3 + i] * w[1] + r[6 + i] * w[2] for i in range(3)]  # omega_b = R^T omega
        torque_body = [u[1 + i] - kt[i] * rates[i] for i in range(3)]
        torque = [
            r[3 * i] * torque_body[0] + r[3 * i + 1] * torque_body[1] + r[3 * i + 2] * torque_body[2] for i in range(3)
        ]
        pybullet.applyExternalForce(self.body, -1, force, position, pybullet.WORLD_FRAME, physicsClientId=c)
        # World frame on purpose: LINK_FRAME torques on a multibody base are unreliable across pybullet versions.
        pybullet.applyExternalTorque(self.body, -1, torque, pybullet.WORLD_FRAME, physicsClientId=c)

    def measurement(self) -> np.ndarray:
        """Vector in urts_common.robots.UAV_MEASUREMENT_NAMES order (true values; faults are added by the caller)."""
        s = self.state()
        return np.concatenate([s.position, s.euler, s.linear_velocity, s.body_rates])
