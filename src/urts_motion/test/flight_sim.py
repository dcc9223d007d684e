"""pybullet closed loop for the UAV flight checks, without ROS.

The vehicle is urts_sim_bridge's quadrotor (eq. (3) forces applied every
physics step, core/quadrotor.py), the controller urts_control's
UavTrackingController with the gains the controller node designs for a UAV
(urts_control.core.deployment.design_spec with the node's default parameters, so the
same H-infinity design and on-disk gain cache). The loop is the node's: every
control period the controller reads the pose and Euler rates (as
urts_control.conversions derives them from odometry) and samples the
reference with urts_control's ``sample_reference``, the way it samples the
rolling reference window the motion planner publishes; the command is held
over the period's physics steps (zero-order hold, as the sim bridge does).

Physics dt and control period are the sim bridge's defaults (1 ms, 10 ms).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from urts_common.robots import QUADROTOR_PRESETS
from urts_control.core.agents import UavModel
from urts_control.core.controller import UavTrackingController, sample_reference
from urts_control.core.deployment import ControllerParams, design_spec
from urts_control.core.design import check_sampled_loop, design_gains
from urts_sim_bridge.core.quadrotor import Quadrotor
from urts_sim_bridge.core.world import PhysicsOptions


@dataclass
class FlightRecord:
    t: np.ndarray  # (T,) control instants
    pose: np.ndarray  # (T, 6) measured [x y z roll pitch yaw]
    reference: np.ndarray  # (T, 4) [x y z yaw] tracked at t
    command: np.ndarray  # (T, 4) [F, tau_x, tau_y, tau_z] after saturation
    saturated: np.ndarray  # (T,) any channel clipped
    step_time: np.ndarray  # (T,) s, wall time of controller.step
    diverged: bool

    @property
    def position_error(self) -> np.ndarray:
        """(T,) |X - X_r| (m)."""
        return np.linalg.norm(self.pose[:, :3] - self.reference[:, :3], axis=1)

    @property
    def yaw_error(self) -> np.ndarray:
        return np.abs((self.pose[:, 5] - self.reference[:, 3] + np.pi) % (2 * np.pi) - np.pi)

    def rms(self, values) -> float:
        return float(np.sqrt(np.mean(np.square(values))))


def node_design(mode: str = "ftc"):
    """The DesignSpec a UAV controller node builds with its default parameters, and its gains."""
    spec, _ = design_spec("uav", ControllerParams.for_kind("uav", mode=mode))
    return design_gains(spec)


def fly(
    reference,
    design,
    duration: float | None = None,
    physics: PhysicsOptions = PhysicsOptions(),
    params=QUADROTOR_PRESETS["default"],
    plant_params=None,
    max_error: float = 5.0,
) -> FlightRecord:
    """Fly ``reference`` (a flight.FlightReference) from hover at its start for ``duration`` (default: all of it
    plus 2 s of hover); stops early when the position error exceeds ``max_error`` (diverged).

    ``params`` is the controller's model, ``plant_params`` the simulated vehicle (default: the same).
    """
    period = physics.dt * physics.steps_per_control
    check_sampled_loop(design, period)
    node = ControllerParams.for_kind("uav")  # the controller node's defaults
    controller = UavTrackingController(
        UavModel(params, node.rotational_model), design, period, node.feedforward, node.attitude_bandwidth
    )
    client = pb.connect(pb.DIRECT)
    try:
        pb.setGravity(0, 0, -(plant_params or params).gravity, physicsClientId=client)
        pb.setPhysicsEngineParameter(
            fixedTimeStep=physics.dt, numSolverIterations=physics.solver_iterations, physicsClientId=client
        )
        quad = Quadrotor(client, plant_params or params, reference.position[0], float(reference.yaw[0]))
        values = reference.r
        rates = np.column_stack([reference.velocity, reference.yaw_rate])
        accelerations = np.column_stack([reference.acceleration, reference.yaw_acceleration])
        t_end = (reference.t[-1] + 2.0) if duration is None else duration
        log = {k: [] for k in ("t", "pose", "reference", "command", "saturated", "step_time")}
        diverged = False
        for k in range(int(round(t_end / period)) + 1):
            t = reference.t[0] + k * period
            state = quad.state()
            angles = state.euler
            pose = np.concatenate([state.position, angles])
            pose_rates = np.concatenate([state.linear_velocity, UavModel.euler_rates(angles, state.body_rates)])
            r, rd, rdd = sample_reference(reference.t, values, rates, accelerations, t)
            started = time.perf_counter()
            out = controller.step(pose, pose_rates, r[:3], rd[:3], rdd[:3], r[3], rd[3], rdd[3])
            step_time = time.perf_counter() - started
            command = quad.saturate(out.command)
            for key, value in zip(log, (t, pose, r, command, bool(out.saturated.any()), step_time)):
                log[key].append(value)
            if np.linalg.norm(pose[:3] - r[:3]) > max_error:
                diverged = True
                break
            u = command.tolist()
            for _ in range(physics.steps_per_control):
                quad.apply_saturated(u, (0.0, 0.0, 0.0))
                pb.stepSimulation(physicsClientId=client)
        return FlightRecord(*(np.array(log[k]) for k in log), diverged)
    finally:
        pb.disconnect(client)
