"""Rotations in the paper's convention, numpy only.

R(Theta) = R_z(psi) R_y(theta) R_x(phi) (eq. (3)): intrinsic z-y'-x'' Euler
angles, which is also the roll-pitch-yaw convention of REP 103.
Quaternions are (x, y, z, w), as in geometry_msgs and pybullet.
"""

from __future__ import annotations

import numpy as np


def rotation_from_euler(phi: float, theta: float, psi: float) -> np.ndarray:
    """R = R_z(psi) R_y(theta) R_x(phi), eq. (3)."""
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    return np.array(
        [
            [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
            [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
            [-st, ct * sf, ct * cf],
        ]
    )


def euler_from_rotation(R: np.ndarray) -> np.ndarray:
    """(phi, theta, psi) with theta in [-pi/2, pi/2]."""
    theta = -np.arcsin(np.clip(R[2, 0], -1.0, 1.0))
    phi = np.arctan2(R[2, 1], R[2, 2])
    psi = np.arctan2(R[1, 0], R[0, 0])
    return np.array([phi, theta, psi])


def quaternion_from_euler(phi: float, theta: float, psi: float) -> np.ndarray:
    """(x, y, z, w) of R_z(psi) R_y(theta) R_x(phi)."""
    cf, sf = np.cos(phi / 2), np.sin(phi / 2)
    ct, st = np.cos(theta / 2), np.sin(theta / 2)
    cp, sp = np.cos(psi / 2), np.sin(psi / 2)
    return np.array(
        [
            sf * ct * cp - cf * st * sp,
            cf * st * cp + sf * ct * sp,
            cf * ct * sp - sf * st * cp,
            cf * ct * cp + sf * st * sp,
        ]
    )


def rotation_from_quaternion(q) -> np.ndarray:
    x, y, z, w = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def euler_from_quaternion(q) -> np.ndarray:
    return euler_from_rotation(rotation_from_quaternion(q))


def yaw_quaternion(psi: float) -> np.ndarray:
    return np.array([0.0, 0.0, np.sin(psi / 2), np.cos(psi / 2)])


def tilt_angle(q) -> float:
    """Angle (rad) between the body z axis and the world z axis."""
    return float(np.arccos(np.clip(rotation_from_quaternion(q)[2, 2], -1.0, 1.0)))


def wrap_angle(a):
    """Wrap to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def nearest_branch(a, near):
    """``a`` moved by a multiple of 2 pi to within pi of ``near``: an angle on the branch of an unwrapped one."""
    return near + wrap_angle(np.asarray(a) - near)
