"""The world built from a scenario: contents, stepping, faults, perception, map."""

import copy

import numpy as np
import pytest
import yaml

from urts_common.scenario import default_scenario_path, parse_scenario
from urts_sim_bridge.core.occupancy import OCCUPIED
from urts_sim_bridge.core.world import SarWorld

UAV = "/team_1/uav"
BIPED = "/team_1/biped_2"  # spawned at (3.0, 1.5) facing +x, sensor range 3 m, fov 90 deg


@pytest.fixture(scope="module")
def default_data():
    with open(default_scenario_path()) as handle:
        return yaml.safe_load(handle)


def make_world(data, **changes):
    data = copy.deepcopy(data)
    data.update(changes)
    return SarWorld(parse_scenario(data))


def test_default_world_has_every_agent_at_its_spawn(default_data):
    with make_world(default_data) as world:
        scenario = world.scenario
        assert list(world.agents) == [a.namespace for a in scenario.agents()]
        assert list(world.agents) == [UAV, BIPED, "/team_1/biped_3"]
        for spec in scenario.agents():
            s = world.odom(spec.namespace)
            np.testing.assert_allclose(s.position[:2], spec.spawn[:2], atol=1e-9)
            assert s.euler[2] == pytest.approx(spec.spawn[2], abs=1e-9)


def test_step_advances_one_control_period_and_zero_commands_leave_the_uav_grounded(default_data):
    with make_world(default_data) as world:
        period = world.scenario.physics.control_period
        for k in range(50):
            assert world.time == pytest.approx(k * period)
            world.step()
        assert world.time == pytest.approx(50 * period)
        uav = world.odom(UAV)
        assert uav.position[2] < 0.06 and np.linalg.norm(uav.position[:2] - [2.0, 2.0]) < 1e-3


def test_thrust_command_lifts_the_uav_and_actuator_fault_changes_it(default_data):
    faults = [{"agent": UAV, "target": "actuator", "channels": [0], "profile": {"kind": "bias", "value": -2.0}}]
    heights, expected = [], []
    for extra in ([], faults):
        with make_world(default_data, faults=extra, wind={"mean": [0, 0, 0]}) as world:
            params = world.agents[UAV].body.params
            thrust = 1.2 * params.mass * 9.81
            world.set_command(UAV, [thrust, 0, 0, 0])
            for _ in range(100):
                world.step()
            heights.append(world.odom(UAV).position[2])
            net = thrust + (-2.0 if extra else 0.0) - params.mass * 9.81
            expected.append(world.agents[UAV].body.resting_height() + 0.5 * net / params.mass * 1.0**2)
    # 1 s of constant net force from rest (drag K_F v is below 1 % here).
    assert heights == pytest.approx(expected, abs=0.02)
    assert heights[1] < heights[0] - 0.5


def test_sensor_fault_in_measurement_only(default_data):
    attack = [{"agent": UAV, "target": "sensor", "channels": [0, 2], "profile": {"kind": "bias", "value": 0.5}}]
    with make_world(default_data, faults=attack) as world:
        world.step()
        truth = world.odom(UAV)
        y = world.measurement(UAV)
        assert y.shape == (12,)
        np.testing.assert_allclose(y[[0, 2]] - truth.position[[0, 2]], [0.5, 0.5], atol=1e-9)
        np.testing.assert_allclose(y[1], truth.position[1], atol=1e-9)
        biped_y = world.measurement(BIPED)
        assert biped_y.shape == (24,)
        # as the messages carry it: the faulted position, the true attitude and rates
        measured = world.measured(UAV)
        np.testing.assert_allclose(measured.position, y[:3], atol=1e-12)
        assert abs(np.dot(measured.orientation, truth.orientation)) == pytest.approx(1.0, abs=1e-9)
        np.testing.assert_allclose(measured.angular_velocity, truth.angular_velocity, atol=1e-9)
        joints = world.measured(BIPED)
        np.testing.assert_allclose(np.concatenate((joints.position, joints.velocity)), biped_y, atol=1e-12)


def test_victim_in_front_of_a_biped_is_reported_once_unless_an_obstacle_hides_it(default_data):
    victims = [{"id": "near", "position": [5.0, 1.5]}, {"id": "far", "position": [18.0, 18.0]}]
    with make_world(default_data, victims=victims, faults=[]) as world:
        first = world.detect()
        assert [(d.victim_id, d.agent) for d in first] == [("near", BIPED)]
        assert first[0].range == pytest.approx(2.0, abs=0.05)
        world.step()
        assert world.detect() == []
    wall = default_data["obstacles"] + [{"type": "box", "center": [4.2, 1.5], "size": [0.2, 1.0, 1.0]}]
    with make_world(default_data, victims=victims, obstacles=wall, faults=[]) as world:
        assert world.detect() == []


def test_bipeds_report_foot_contact(default_data):
    with make_world(default_data) as world:
        world.step()
        world.step()
        contact = world.contact(BIPED)
        assert contact.left_contact and contact.right_contact and contact.zmp_valid
        with pytest.raises(ValueError):
            world.contact(UAV)


def test_occupancy_grid_marks_the_scenario_obstacles(default_data):
    with make_world(default_data) as world:
        grid = world.occupancy_grid()
        area = world.scenario.area
        assert grid.resolution == area.map_resolution
        assert (grid.width, grid.height) == (
            round(area.size_x / area.map_resolution),
            round(area.size_y / area.map_resolution),
        )
        for obstacle in world.scenario.obstacles:
            cx, cy = np.mean(obstacle.footprint(), axis=0)
            assert grid.data[grid.cell(cx, cy)] == OCCUPIED
        for agent in world.scenario.agents():
            assert grid.data[grid.cell(*agent.spawn[:2])] == 0


def test_wind_is_reproducible_from_the_seed(default_data):
    def drift(seed):
        with make_world(
            default_data,
            seed=seed,
            faults=[],
            wind={"mean": [0, 0, 0], "gust_amplitude": [2.0, 2.0, 0.0], "gust_period": 1.0},
        ) as world:
            params = world.agents[UAV].body.params
            world.set_command(UAV, [1.05 * params.mass * 9.81, 0, 0, 0])
            for _ in range(60):
                world.step()
            return world.odom(UAV).position

    a, b, c = drift(3), drift(3), drift(4)
    np.testing.assert_array_equal(a, b)
    assert np.linalg.norm(a[:2] - c[:2]) > 1e-3


TORQUE_ACTUATION = {"mode": "ftc", "biped_actuation": "torque"}  # the default is servo (test_servo_actuation.py)


def test_an_unpowered_biped_at_rest_sleeps_and_a_torque_wakes_it(default_data):
    with make_world(default_data, faults=[], control=TORQUE_ACTUATION) as world:
        for _ in range(500):  # 5 s: the unpowered bipeds sink and come to rest
            world.step()
        robot = world.agents[BIPED].body
        q_rest, _ = robot.joints()
        knee = 9  # r_knee
        torque = np.zeros(12)
        torque[knee] = -20.0
        world.set_command(BIPED, torque)
        for _ in range(20):
            world.step()
        q_moved, _ = robot.joints()
        assert abs(q_moved[knee] - q_rest[knee]) > 0.1  # the command acted: the sim did not leave it asleep


def test_a_powered_biped_never_sleeps(default_data):
    """A PD hold keeps the robot nearly still for longer than the deactivation time; it must stay simulated."""
    from urts_sim_bridge.core.biped import Biped, crouch_pose

    with make_world(default_data, faults=[], control=TORQUE_ACTUATION) as world:
        target = crouch_pose(Biped.SPAWN_KNEE_BEND)
        robot = world.agents[BIPED].body
        for k in range(350):
            q, dq = robot.joints()
            world.set_command(BIPED, 100.0 * (target - q) - 1.0 * dq)
            world.step()
        height = world.odom(BIPED).position[2]
        world.set_command(BIPED, np.zeros(12))  # power off after 3.5 s of near-rest: it must fall now
        for _ in range(100):
            world.step()
        assert world.odom(BIPED).position[2] < height - 0.1


def test_a_servo_biped_holding_still_sleeps_and_a_new_target_wakes_it(default_data):
    with make_world(default_data, faults=[]) as world:  # default: servo actuation
        robot = world.agents[BIPED].body
        for _ in range(500):  # 5 s holding the spawn posture: at rest, it may sleep (costs nothing per step)
            world.step()
        q_rest, _ = robot.joints()
        target = q_rest.copy()
        knee = 9  # r_knee
        target[knee] += 0.3
        world.set_command(BIPED, target)
        for _ in range(30):
            world.step()
        q_moved, _ = robot.joints()
        assert abs(q_moved[knee] - q_rest[knee]) > 0.1  # the new target acted: it did not stay asleep
        assert world.odom(BIPED).position[2] > 0.25  # and it is still standing


def disable(namespace, start):
    return {"agent": namespace, "target": "agent", "kind": "disable", "start": start}


def test_a_disabled_uav_drops_whatever_it_is_commanded(default_data):
    # an actuator bias too: a disabled agent's command faults act on no motor either
    bias = {"agent": UAV, "target": "actuator", "channels": [0], "profile": {"kind": "bias", "value": 5.0}}
    with make_world(default_data, faults=[disable(UAV, 0.5), bias], wind={"mean": [0, 0, 0]}) as world:
        world.set_command(UAV, [1.5 * world.agents[UAV].body.params.mass * 9.81, 0, 0, 0])
        while not world.disabled(UAV):
            world.step()
        climb = world.odom(UAV).linear_velocity[2]
        assert world.time == pytest.approx(0.5) and climb > 1.0
        for _ in range(50):
            world.step()
        assert world.odom(UAV).linear_velocity[2] < climb - 0.8 * 9.81 * 0.5  # in free fall (drag aside)


def test_a_disabled_biped_collapses_and_sees_nothing(default_data):
    victims = [{"id": "near", "position": [5.0, 1.5]}]  # in front of BIPED
    with make_world(default_data, victims=victims, faults=[disable(BIPED, 0.0)]) as world:
        standing = world.odom(BIPED).position[2]
        assert world.disabled(BIPED) and world.detect() == []  # still standing, facing the victim
        assert world.observe_area().grid_values()[15, 40] != 100  # 1 m in front of it (4.0, 1.5): not seen
        for _ in range(150):
            world.step()
        assert world.odom(BIPED).position[2] < 0.6 * standing  # its servos hold nothing: it lies on the ground
        assert world.odom("/team_1/biped_3").position[2] == pytest.approx(standing, abs=0.01)  # the other stands
