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

from urts_common.robots import QuadrotorParams
from urts_common.urdf import QUAD_LANDING_HEIGHT, quadrotor_urdf_file

from .rigid import BodyState, read_base_state, yaw_quaternion

#: ActuatorCommand.name for a UAV, in order.
UAV_COMMAND_NAMES = ("thrust", "torque_x", "torque_y", "torque_z")
#: Measurement vector channels for a UAV: pose (Euler angles of eq. (3)),
#: world-frame velocity and body rates.
UAV_MEASUREMENT_NAMES = ("x", "y", "z", "roll", "pitch", "yaw", "vx", "vy", "vz", "p", "q", "r")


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
        self._drag_force = np.asarray(params.drag_force, dtype=float)
        self._drag_torque = np.asarray(params.drag_torque, dtype=float)

    @staticmethod
    def resting_height() -> float:
        """CoM height when the quadrotor sits on flat ground."""
        return QUAD_LANDING_HEIGHT

    def saturate(self, command) -> np.ndarray:
        """Clip [F, tau_x, tau_y, tau_z] to the actuator limits."""
        return np.clip(np.asarray(command, dtype=float), self._lower, self._upper)

    def state(self) -> BodyState:
        return read_base_state(self.client, self.body)

    def apply(self, command, wind_force=np.zeros(3)) -> None:
        """Apply eq. (3)'s thrust, torques, damping and wind for the next physics step."""
        u = self.saturate(command)
        s = self.state()
        rotation = s.rotation
        force = rotation[:, 2] * u[0] - self._drag_force * s.linear_velocity + wind_force
        torque_body = u[1:] - self._drag_torque * (rotation.T @ s.angular_velocity)
        pybullet.applyExternalForce(
            self.body, -1, force.tolist(), s.position.tolist(), pybullet.WORLD_FRAME, physicsClientId=self.client
        )
        # World frame on purpose: LINK_FRAME torques on a multibody base are unreliable across pybullet versions.
        pybullet.applyExternalTorque(
            self.body, -1, (rotation @ torque_body).tolist(), pybullet.WORLD_FRAME, physicsClientId=self.client
        )

    def measurement(self) -> np.ndarray:
        """Vector in UAV_MEASUREMENT_NAMES order (true values; faults are added by the caller)."""
        s = self.state()
        return np.concatenate([s.position, s.euler, s.linear_velocity, s.body_rates])
