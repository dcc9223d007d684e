"""Ground-truth state of a pybullet body (rotation maths: urts_common.frames)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet

from urts_common.frames import rotation_from_quaternion


@dataclass(frozen=True)
class BodyState:
    """Ground truth of one agent's base, map (= pybullet world) frame.

    ``orientation`` is a unit quaternion (x, y, z, w); ``linear_velocity`` and
    ``angular_velocity`` are world-frame; :attr:`body_rates` is the angular
    velocity in the body frame (p, q, r of eq. (3)).
    """

    position: np.ndarray
    orientation: np.ndarray
    linear_velocity: np.ndarray
    angular_velocity: np.ndarray

    @property
    def rotation(self) -> np.ndarray:
        """Body-to-world rotation matrix R."""
        return rotation_from_quaternion(self.orientation)

    @property
    def body_rates(self) -> np.ndarray:
        return self.rotation.T @ self.angular_velocity

    @property
    def euler(self) -> np.ndarray:
        """(roll, pitch, yaw) with R = Rz(yaw) Ry(pitch) Rx(roll), as in eq. (3)."""
        return np.array(pybullet.getEulerFromQuaternion(self.orientation.tolist()))

    @property
    def tilt(self) -> float:
        """Angle (rad) between the body z axis and the world z axis."""
        return float(np.arccos(np.clip(self.rotation[2, 2], -1.0, 1.0)))


def read_base_state(client: int, body: int) -> BodyState:
    """Base pose and velocities; the URDFs put the base frame at the base CoM."""
    position, orientation = pybullet.getBasePositionAndOrientation(body, physicsClientId=client)
    linear, angular = pybullet.getBaseVelocity(body, physicsClientId=client)
    return BodyState(np.array(position), np.array(orientation), np.array(linear), np.array(angular))
