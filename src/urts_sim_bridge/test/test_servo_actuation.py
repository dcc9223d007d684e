"""Servo actuation of the bipeds (scenario control.biped_actuation: servo, the default; docs/sim.md).

The per-period command is 12 joint position targets that the joints' position servos track at the physics
rate. A servo biped with no command holds its spawn posture; one fed a planned walking pattern
(urts_motion.core.walking) sample by sample at the control period walks it.
"""

import copy

import numpy as np
import pytest
import yaml

from urts_common.scenario import default_scenario_path, parse_scenario
from urts_control.core.controller import sample_reference
from urts_motion.core.walking import WalkingModel, plan_walk
from urts_sim_bridge.core.biped import Biped, standing_height
from urts_sim_bridge.core.world import SarWorld

BIPED = "/team_1/biped_2"  # spawned at (3.0, 1.5) facing +x
MAX_TILT_DEG = 10.0


@pytest.fixture(scope="module")
def one_biped_data():
    """The default scenario with its UAV and one biped (the second biped only costs time here)."""
    with open(default_scenario_path()) as handle:
        data = yaml.safe_load(handle)
    data["teams"][0]["agents"] = data["teams"][0]["agents"][:2]
    data["faults"] = []
    return data


def tilt_deg(state) -> float:
    return float(np.degrees(np.arccos(np.clip(state.rotation[2, 2], -1.0, 1.0))))


def test_servo_is_the_default_and_a_biped_without_commands_holds_its_spawn_posture(one_biped_data):
    with SarWorld(parse_scenario(copy.deepcopy(one_biped_data))) as world:
        agent = world.agents[BIPED]
        assert agent.servo and agent.command_field == "positions"
        spawn_height = world.odom(BIPED).position[2]
        for _ in range(500):  # 5 s, longer than Bullet's 2 s deactivation time
            world.step()
        state = world.odom(BIPED)
        q, _ = agent.body.joints()
        np.testing.assert_allclose(q, agent.body.spawn_posture, atol=0.05)
        assert abs(state.position[2] - spawn_height) < 0.02
        assert state.position[2] > 0.9 * standing_height(agent.body.params, Biped.SPAWN_KNEE_BEND)
        assert tilt_deg(state) < 2.0
        contact = world.contact(BIPED)
        assert contact.left_contact and contact.right_contact


def test_a_servo_biped_tracking_a_walking_pattern_walks_it(one_biped_data):
    with SarWorld(parse_scenario(copy.deepcopy(one_biped_data))) as world:
        agent = world.agents[BIPED]
        period = world.options.control_period
        start = world.odom(BIPED).position[:2].copy()
        goal = start + [0.6, 0.0]
        pattern = plan_walk(WalkingModel(), np.array([start, goal]))
        assert pattern.ik.ok, pattern.ik.problems()
        # 1 s from the spawn crouch to the pattern's first posture, as the integrated stack's first reference does
        transition = 1.0
        steps = int(round((transition + pattern.duration + 0.5) / period))
        min_height, max_tilt = np.inf, 0.0
        for k in range(steps):
            t = k * period
            if t < transition:
                s = 0.5 - 0.5 * np.cos(np.pi * t / transition)
                target = (1.0 - s) * agent.body.spawn_posture + s * pattern.q[0]
            else:
                target = sample_reference(pattern.t, pattern.q, pattern.qd, pattern.qdd, t - transition)[0]
            world.set_command(BIPED, target)
            world.step()
            state = world.odom(BIPED)
            min_height, max_tilt = min(min_height, state.position[2]), max(max_tilt, tilt_deg(state))
        walked = np.linalg.norm(state.position[:2] - start)
        print(
            f"walked {walked:.3f} m of {np.linalg.norm(goal - start):.2f} in {pattern.duration:.1f} s, "
            f"{len(pattern.timeline.steps)} steps, min base z {min_height:.3f} m, max tilt {max_tilt:.1f} deg"
        )
        assert len(pattern.timeline.steps) >= 3
        assert min_height > 0.25 and max_tilt < MAX_TILT_DEG
        assert np.linalg.norm(state.position[:2] - goal) < 0.1
