"""The UAV's behaviours as references (core.uav_reference), without DDS."""

import numpy as np
import pytest

from urts_motion.core.flight import FlightParams
from urts_motion.core.uav_reference import (
    FLY,
    HOVER,
    LOOK_AROUND,
    LOOK_AROUND_TURN,
    VERTICAL,
    UavReference,
    UavReferenceParams,
)


def test_the_flight_limits_default_to_flight_params_and_a_bad_yaw_mode_is_refused():
    params = UavReferenceParams()
    defaults = FlightParams()
    assert (params.flight.max_speed, params.flight.max_acceleration, params.flight.max_yaw_rate) == (
        defaults.max_speed,
        defaults.max_acceleration,
        defaults.max_yaw_rate,
    )
    with pytest.raises(ValueError, match="yaw_mode"):
        UavReferenceParams(yaw_mode="sideways")


def test_a_flight_starts_where_the_uav_is_holding_its_heading_and_a_hover_holds_its_end():
    uav = UavReference()
    assert uav.window(0.0) is None
    assert uav.behave(FLY, np.array([[4.0, 3.0, 2.0]]), [0.0, 0.0, 2.0], 0.4, now=10.0)
    start = uav.window(10.0)
    np.testing.assert_allclose(start.position[0], [0.0, 0.0, 2.0], atol=1e-9)
    np.testing.assert_allclose(start.yaw, 0.4)  # fixed yaw: the heading at the segment's start
    assert start.t[0] == pytest.approx(10.0) and start.t[-1] - start.t[0] == pytest.approx(4.0, abs=0.03)
    end = uav.plan.position[-1]
    uav.behave(HOVER, np.zeros((0, 3)), [3.9, 3.1, 2.0], 0.4, now=20.0)
    np.testing.assert_allclose(uav.window(21.0).position, np.tile(end, (1, 1)), atol=1e-12)


def test_a_climb_keeps_the_heading_and_a_look_around_turns_once_round_from_the_unwrapped_yaw():
    uav = UavReference()
    uav.behave(VERTICAL, np.array([[1.0, 1.0, 3.0]]), [1.0, 1.0, 0.1], -2.0, now=0.0)
    climb = uav.plan
    np.testing.assert_allclose(climb.position[-1], [1.0, 1.0, 3.0], atol=1e-9)
    np.testing.assert_allclose(climb.yaw, -2.0)
    uav.behave(LOOK_AROUND, np.zeros((0, 3)), [1.0, 1.0, 3.0], -2.0, now=5.0)
    turn = uav.plan
    assert turn.yaw[-1] - turn.yaw[0] == pytest.approx(LOOK_AROUND_TURN)
    # Measured yaw after the turn is -2 again (wrapped); the next reference starts on the turn's branch.
    assert uav.pose([1.0, 1.0, 3.0], -2.0)[1] == pytest.approx(-2.0 + 2 * np.pi)


def test_landed_and_the_exceptions_get_no_reference():
    uav = UavReference()
    assert not uav.behave(None, np.array([[0.0, 0.0, 1.0]]), [0.0, 0.0, 0.0], 0.0, now=0.0)
    assert uav.plan is None
