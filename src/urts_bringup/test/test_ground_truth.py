"""urts_bringup.ground_truth on synthetic messages: fault estimates scored against the injected profile while the
fault acts, and a UAV's ground-truth distance to its reference."""

import numpy as np
import pytest

from urts_bringup.ground_truth import SETTLE_S, estimate_channel, fault_estimation, true_uav_errors
from urts_common import conversions as cv
from urts_common import topics
from urts_common.scenario import FaultSpec
from urts_interfaces.msg import FaultEstimate

UAV, BIPED = "/team_1/uav", "/team_1/biped_2"
ATTACK = FaultSpec(UAV, "sensor", (0,), {"kind": "attack", "value": 0.5, "start": 2.0, "stop": 6.0, "rise": 0.1})
KNEE = FaultSpec(BIPED, "actuator", (3,), {"kind": "bias", "value": 0.05, "start": 1.0})


class Scenario:
    faults = (ATTACK, KNEE)


def estimate(t, x_estimate, knee_estimate):
    return FaultEstimate(
        header=cv.make_header(t, ""),
        sensor_channels=["position.x", "position.y", "position.z"],
        sensor=[x_estimate, 0.0, 0.0],
        actuator_channels=["l_knee", "r_knee"],
        actuator=[knee_estimate, 0.0],
    )


def test_channels_are_named_and_only_estimated_ones_have_an_estimate():
    assert estimate_channel(ATTACK, 0) == ("x", "position.x")
    assert estimate_channel(KNEE, 3) == ("l_knee", "l_knee")
    assert estimate_channel(FaultSpec(UAV, "actuator", (0,), {}), 0) == ("command[0]", None)
    assert estimate_channel(FaultSpec(BIPED, "sensor", (15,), {}), 15) == ("l_knee.velocity", None)


def test_an_estimate_is_scored_against_the_truth_from_a_second_after_the_onset():
    times = np.arange(0.0, 10.0, 0.01)
    # x: the truth plus 1 cm, but 0.5 m off during the first second of the attack (not scored); the knee: 10 % low
    messages = {
        f"{UAV}/{topics.FAULT_ESTIMATE}": [
            estimate(t, (0.5 if 2.0 <= t < 3.0 else 0.01 + (0.5 if 3.0 <= t < 6.0 else 0.0)), 0.0) for t in times
        ],
        f"{BIPED}/{topics.FAULT_ESTIMATE}": [estimate(t, 0.0, 0.045 if t >= 1.0 else 0.0) for t in times],
    }
    x, knee = fault_estimation(Scenario, messages)
    assert x["channel"] == "x" and x["estimate"] == "position.x"
    # scored from 3 s (onset 1.9 s at 5 % of the attack, + SETTLE_S) while it is above 5 % (until about 6.1 s)
    assert x["samples"] == pytest.approx((6.1 - 2.9) / 0.01, abs=8)
    assert x["rms_error"] < 0.05 and x["rms_truth"] == pytest.approx(0.5, rel=0.05)
    assert knee["rms_error"] == pytest.approx(0.005, rel=1e-3) and knee["max_error"] == pytest.approx(0.005)
    assert knee["samples"] == len(times) - int((1.0 + SETTLE_S) / 0.01)


def test_without_estimates_a_fault_is_listed_but_not_scored():
    entries = fault_estimation(Scenario, {})
    assert [e["channel"] for e in entries] == ["x", "l_knee"] and all("rms_error" not in e for e in entries)


def test_the_uav_true_error_is_its_odometry_against_the_reference_window_covering_each_instant():
    windows = [
        cv.make_uav_trajectory(
            t0,
            t0 + 0.01 * np.arange(30),
            np.tile([1.0, 2.0, 5.0], (30, 1)),
            np.zeros(30),
            np.zeros((30, 3)),
            np.zeros(30),
            np.zeros((30, 3)),
            np.zeros(30),
        )
        for t0 in np.arange(0.0, 4.0, 0.1)
    ]
    odometry = [cv.make_odometry(t, [1.3, 2.4, 5.0], [0, 0, 0, 1], [0, 0, 0], [0, 0, 0]) for t in np.arange(0, 4, 0.01)]
    errors = true_uav_errors(UAV, {f"{UAV}/{topics.REFERENCE}": windows, f"{UAV}/{topics.ODOM}": odometry}, 1.0)
    assert errors[0, 0] >= 1.0 and len(errors) > 250
    np.testing.assert_allclose(errors[:, 1], 0.5, atol=1e-9)
