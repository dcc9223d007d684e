"""The int x row built from the measured velocity, as the node builds it, in the simulator (issue 14, item 1)."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from urts_common.conversions import make_odometry, to_time
from urts_common.frames import quaternion_from_euler, rotation_from_quaternion
from urts_control.conversions import uav_state_from_odometry
from urts_control.core.agents import UavModel
from urts_control.core.augmented_system import agent_error_system
from urts_control.core.control_loops import UavLoop
from urts_control.core.controller import ObserverPid
from urts_control.core.lmi import noise_matrix
from urts_control.core.observer import sampled_loop, zoh
from urts_control.core.velocity_integral import VelocityIntegralSensor, velocity_integral_loop
from urts_control.simulate import SimulationSpec, SpecError, main, parse_spec, simulate

SPECS = Path(__file__).resolve().parents[1] / "specs"
PERIOD = 0.01
VELOCITY_BIAS = 0.2  # m/s on the measured x velocity, from BIAS_START
BIAS_START = 0.5


@pytest.fixture(scope="module")
def biased_run(private_gain_cache):
    """1.5 s of the shipped UAV spec with the velocity integral and a velocity-sensor bias on x."""
    raw = yaml.safe_load((SPECS / "uav_helix.yaml").read_text())
    raw["duration"] = 1.5
    raw["integral_measurement"] = "velocity"
    raw["sensor_faults"].append(
        {"signal": "velocity", "dof": "x", "profile": {"kind": "bias", "value": VELOCITY_BIAS, "start": BIAS_START}}
    )
    return simulate(parse_spec(raw, "uav_helix.yaml (velocity bias)"))


def _integrated(times, positions, velocities):
    sensor = VelocityIntegralSensor()
    return np.array([sensor.update(t, x, xd).copy() for t, x, xd in zip(times, positions, velocities)])


def test_the_simulator_hands_the_controller_the_nodes_velocity_integral(biased_run):
    """The measurements the simulated controller got, sent as the sim's Odometry through the node's own path."""
    loop = UavLoop(controller=None, mode="ftc", integral_sensor=VelocityIntegralSensor())
    from_node = []
    for t, pose, rates in zip(biased_run["t"], biased_run["x_measured"], biased_run["xd_measured"]):
        orientation = quaternion_from_euler(*pose[3:])
        angular_velocity = rotation_from_quaternion(orientation) @ UavModel.body_rates(pose[3:], rates[3:])
        stamp, measured_pose, measured_rates = uav_state_from_odometry(
            make_odometry(to_time(t), pose[:3], orientation, rates[:3], angular_velocity)
        )
        from_node.append(loop.measured_integral(stamp, measured_pose, measured_rates).copy())
    np.testing.assert_allclose(biased_run["int_x_measured"], from_node, rtol=0, atol=1e-9)


def test_a_velocity_sensor_fault_reaches_the_integral_row_twice_integrated(biased_run):
    """Integrating the true velocity (no fault model) would leave the difference at zero."""
    t, x, xd = biased_run["t"], biased_run["x"], biased_run["xd"]
    fault_free = _integrated(t, x, xd)
    fault_only = _integrated(t, biased_run["x_measured"] - x, biased_run["xd_measured"] - xd)
    difference = biased_run["int_x_measured"] - fault_free
    np.testing.assert_allclose(difference, fault_only, rtol=0, atol=1e-9)
    assert difference[-1, 0] == pytest.approx(0.5 * VELOCITY_BIAS * (t[-1] - BIAS_START) ** 2, rel=0.02)
    np.testing.assert_allclose(difference[:, 1:], 0.0, atol=1e-9)  # the other DOFs' velocities are fault-free


def _runtime_with_velocity_integral(aug, design, steps, noise_row):
    """ObserverPid fed the integral that VelocityIntegralSensor builds, on the exact ZOH error plant (r = 0).

    The noise sin(theta k) is on measurement row ``noise_row`` (e or e'), so on e' it reaches the integral.
    Returns [x_bar; e_hat] per period, x_bar's int e being the controller's integral.
    """
    noise, theta = 1e-3, 0.7
    plant_step, plant_input = zoh(aug.A[aug.plant, aug.plant], aug.B[aug.plant], PERIOD)
    pid = ObserverPid(design, PERIOD, anti_windup=False)
    sensor = VelocityIntegralSensor()
    state, states = np.zeros(3), []
    for k in range(steps):
        measured = state.copy()
        measured[noise_row] += noise * np.sin(theta * k)
        integral = sensor.update(k * PERIOD, measured[1:2], measured[2:3])
        u = pid.update(measured[1:2], measured[2:3], integral, np.zeros(1))
        pid.commit(u, u, measured[1:2], np.zeros(1, dtype=bool))
        x_bar = np.zeros(aug.n_states)
        x_bar[:3] = pid.integrator.value[0], state[1], state[2]
        states.append(np.concatenate((x_bar, x_bar - pid.estimate)))
        state = plant_step @ state + plant_input @ u
    return np.array(states), noise, theta


@pytest.mark.parametrize("noise_row", [1, 2])
def test_the_velocity_integral_loop_is_the_loop_that_runs(lqr_gains, noise_row):
    aug = agent_error_system(1, sensor_fault_rows=(1,))
    design = lqr_gains(aug)
    steps = 400
    runtime, noise, theta = _runtime_with_velocity_integral(aug, design, steps, noise_row)
    transition, inputs = velocity_integral_loop(
        aug, design.K, design.L, PERIOD, aug.E, noise_matrix(aug.n_outputs, noise)
    )
    eta_column = aug.n_disturbances + noise_row - 1  # the integral row (0) has no noise column
    s, recursion = np.zeros(transition.shape[0]), []
    for k in range(steps):
        recursion.append(s[: 2 * aug.n_states])
        s = transition @ s + inputs[:, eta_column] * np.sin(theta * (k + 1))  # eta of the next sample
    np.testing.assert_allclose(runtime, recursion, rtol=0, atol=1e-9 * np.max(np.abs(runtime)))


@pytest.mark.parametrize("n_dof", [1, 3])
def test_the_velocity_integral_leaves_one_mode_on_the_unit_circle_per_dof(lqr_gains, n_dof):
    """An error c of the integrated velocity is never corrected: the loop comes to rest with e = -c."""
    aug = agent_error_system(n_dof, sensor_fault_rows=(n_dof,))  # a fault channel on the first DOF's position
    design = lqr_gains(aug)
    no_input = (np.zeros((aug.n_states, 0)), np.zeros((aug.n_outputs, 0)))
    kept = np.setdiff1d(np.arange(2 * aug.n_states), np.arange(aug.f1.start, aug.n_states))
    sensor_loop, _ = sampled_loop(aug.A, aug.B, aug.C, design.K, design.L, PERIOD, *no_input)
    assert np.max(np.abs(np.linalg.eigvals(sensor_loop[np.ix_(kept, kept)]))) < 1.0
    transition, _ = velocity_integral_loop(aug, design.K, design.L, PERIOD, *no_input)
    kept = np.concatenate((kept, 2 * aug.n_states + np.arange(2 * n_dof)))
    loop = transition[np.ix_(kept, kept)]
    assert np.sum(np.abs(np.abs(np.linalg.eigvals(loop)) - 1.0) < 1e-9) == n_dof
    c = 0.1 * np.arange(1, n_dof + 1)
    s = np.zeros(kept.size)
    s[-2 * n_dof : -n_dof] = c  # p = x_v - r off by c, everything else at rest
    for _ in range(3000):
        s = loop @ s
    np.testing.assert_allclose(s[n_dof : 2 * n_dof], -c, rtol=1e-3)  # the true error e


def test_integral_measurement_defaults_to_the_deployed_one_and_refuses_an_unknown_one(tmp_path, capsys):
    raw = yaml.safe_load((SPECS / "uav_helix.yaml").read_text())
    del raw["integral_measurement"]
    assert parse_spec(raw, "u.yaml").integral_measurement == SimulationSpec.integral_measurement == "velocity"
    raw["integral_measurement"] = "computed"
    with pytest.raises(
        SpecError,
        match=r"^u.yaml: integral_measurement: must be one of velocity, position, sensor, "
        r"got 'computed'$",
    ):
        parse_spec(raw, "u.yaml")
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(raw))
    assert main([str(path), "--out", str(tmp_path / "out")]) == 2
    assert f"{path}: integral_measurement: must be one of" in capsys.readouterr().err
