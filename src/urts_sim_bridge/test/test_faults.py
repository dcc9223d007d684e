"""Fault profiles reach the measurements and commands on the right channels only."""

import numpy as np
import pytest

from urts_common.signals import make_profile
from urts_sim_bridge.core.faults import AgentFaults, ChannelFault

NAMES = ("x", "y", "z", "roll")
COMMANDS = ("thrust", "torque_x")
PROFILES = [
    {"kind": "bias", "value": 0.2, "start": 1.0},
    {"kind": "ramp", "slope": 0.1, "start": 1.0, "stop": 5.0},
    {"kind": "sine", "amplitude": 0.5, "frequency": 2.0},
    {"kind": "square", "amplitude": 0.3, "period": 2.0, "sharpness": 20.0},
    {"kind": "attack", "value": 1.0, "start": 3.0, "stop": 5.0, "rise": 0.1},
]


@pytest.mark.parametrize("profile", PROFILES, ids=lambda p: p["kind"])
def test_sensor_profile_added_to_its_channels(profile):
    faults = AgentFaults(NAMES, COMMANDS, [ChannelFault("sensor", (0, 3), profile)])
    truth = np.array([1.0, 2.0, 3.0, 0.1])
    f = make_profile(profile)
    for t in np.linspace(0.0, 6.0, 25):
        y = faults.measurement(t, truth)
        np.testing.assert_allclose(y - truth, [f(t), 0.0, 0.0, f(t)], atol=1e-12)


def test_attack_window_is_zero_outside_and_full_inside():
    faults = AgentFaults(NAMES, COMMANDS, [ChannelFault("sensor", (2,), PROFILES[-1])])
    zero = np.zeros(4)
    assert abs(faults.measurement(1.0, zero)[2]) < 1e-9
    assert faults.measurement(4.0, zero)[2] == pytest.approx(1.0, abs=1e-6)
    assert abs(faults.measurement(7.0, zero)[2]) < 1e-9


def test_actuator_and_coupling_add_on_commands_not_sensors():
    faults = AgentFaults(
        NAMES,
        COMMANDS,
        [
            ChannelFault("actuator", (0,), {"kind": "bias", "value": -2.0}),
            ChannelFault("coupling", (0, 1), {"kind": "bias", "value": 0.5}),
        ],
    )
    assert faults.affects_commands
    np.testing.assert_allclose(faults.command(1.0, np.array([10.0, 0.0])), [8.5, 0.5])
    np.testing.assert_allclose(faults.measurement(1.0, np.zeros(4)), np.zeros(4))


def test_bad_channel_or_target_is_refused():
    with pytest.raises(ValueError, match="channel 4"):
        AgentFaults(NAMES, COMMANDS, [ChannelFault("sensor", (4,), PROFILES[0])])
    with pytest.raises(ValueError, match="target"):
        AgentFaults(NAMES, COMMANDS, [ChannelFault("gps", (0,), PROFILES[0])])
