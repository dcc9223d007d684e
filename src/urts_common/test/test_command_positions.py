"""ActuatorCommand positions (biped servo actuation) through urts_common.conversions."""

import numpy as np
import pytest

from urts_common import conversions as cv
from urts_common.robots import BIPED_JOINT_NAMES


def test_positions_round_trip_reordered_and_effort_empty():
    targets = np.linspace(-0.5, 0.6, 12)
    msg = cv.make_command(2.0, BIPED_JOINT_NAMES, positions=targets)
    assert list(msg.effort) == []
    reversed_names = list(reversed(BIPED_JOINT_NAMES))
    np.testing.assert_allclose(cv.command_to_array(msg, reversed_names, "positions"), targets[::-1])


def test_asking_for_the_field_the_command_does_not_carry_is_invalid():
    msg = cv.make_command(2.0, BIPED_JOINT_NAMES, positions=np.zeros(12))
    with pytest.raises(cv.InvalidMessage, match="0 effort for 12 names"):
        cv.command_to_array(msg, BIPED_JOINT_NAMES)
    with pytest.raises(ValueError, match="field"):
        cv.command_to_array(msg, BIPED_JOINT_NAMES, "velocity")
