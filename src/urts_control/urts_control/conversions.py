"""Message <-> numpy conversions that only the controller needs (the shared ones are urts_common.conversions).

* UAV measurement (nav_msgs/Odometry) -> the controller's x = [X; Theta] and
  x' = [X'; Theta'] (Euler rates from the body rates, eq. (3));
* urts_interfaces FaultEstimate and ControllerStatus from arrays.
"""

from __future__ import annotations

import numpy as np

from urts_common.conversions import make_header, odometry_to_arrays
from urts_common.frames import euler_from_quaternion, rotation_from_quaternion

from .core.agents import UavModel


def uav_state_from_odometry(msg):
    """(t, pose [x y z roll pitch yaw], rates [vx vy vz roll' pitch' yaw']) from an Odometry message; values that
    are not finite come back as they are (the controller answers them with a zero command and a reset)."""
    t, position, quaternion, velocity, angular_velocity = odometry_to_arrays(msg, finite=False)
    angles = euler_from_quaternion(quaternion)
    body_rates = rotation_from_quaternion(quaternion).T @ angular_velocity
    return t, np.concatenate((position, angles)), np.concatenate((velocity, UavModel.euler_rates(angles, body_rates)))


def make_fault_estimate(stamp, actuator_channels, actuator, sensor_channels, sensor):
    from urts_interfaces.msg import FaultEstimate

    return FaultEstimate(
        header=make_header(stamp, ""),
        actuator_channels=list(actuator_channels),
        actuator=[float(v) for v in actuator],
        sensor_channels=list(sensor_channels),
        sensor=[float(v) for v in sensor],
    )


def make_controller_status(
    stamp,
    mode: str,
    rho: float,
    hinf_norm: float,
    residual: float,
    tracking_error: float,
    saturated,
    missed_steps: int,
    step_time_ms: float,
):
    from urts_interfaces.msg import ControllerStatus

    saturated = np.asarray(saturated, dtype=bool)
    return ControllerStatus(
        header=make_header(stamp, ""),
        mode=mode,
        attenuation_level=float(rho),
        verified_hinf_norm=float(hinf_norm),
        observer_residual=float(residual),
        tracking_error=float(tracking_error),
        saturated=bool(saturated.any()),
        saturated_channels=int(saturated.sum()),
        missed_steps=int(missed_steps),
        step_time_ms=float(step_time_ms),
    )
