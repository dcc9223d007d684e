"""Fall detection from base tilt and height (debounced, with hysteresis)."""

import pytest

from urts_behavior.core.fall_detection import FallDetector, FallThresholds, Posture, nominal_biped_base_height
from urts_common.robots import BIPED_PRESETS

UP_Z = 0.3


def feed(detector, samples, t0=0.0, dt=0.05):
    """samples: (tilt, height) per step; returns the postures reported, with their times."""
    out = []
    for k, (tilt, height) in enumerate(samples):
        posture = detector.update(tilt, height, t0 + k * dt)
        if posture is not None:
            out.append((round(t0 + k * dt, 6), posture))
    return out


def test_defaults_come_from_the_robot_model():
    b = BIPED_PRESETS["default"]
    assert nominal_biped_base_height() == pytest.approx(b.leg_length + b.hip_drop)
    th = FallThresholds.biped()
    assert th.fallen_height < th.upright_height < UP_Z < nominal_biped_base_height()


def test_tilt_beyond_threshold_for_the_confirm_time_is_a_fall_and_a_blip_is_not():
    d = FallDetector(FallThresholds.biped())
    assert feed(d, [(1.0, UP_Z)] * 3 + [(0.0, UP_Z)] * 5) == []  # 0.1 s blip < 0.2 s confirm
    assert feed(d, [(1.0, UP_Z)] * 6) == [(0.2, Posture.FALLEN)]


def test_low_base_is_a_fall_even_without_tilt():
    d = FallDetector(FallThresholds.biped())
    assert feed(d, [(0.0, 0.1)] * 6) == [(0.2, Posture.FALLEN)]


def test_hysteresis_needs_clearly_upright_to_recover():
    d = FallDetector(FallThresholds.biped())
    feed(d, [(1.5, 0.1)] * 6)
    assert d.posture == Posture.FALLEN
    assert feed(d, [(0.5, UP_Z)] * 10, t0=1.0) == []  # between the thresholds: still fallen
    assert feed(d, [(0.1, 0.2)] * 10, t0=2.0) == []  # upright but too low
    assert feed(d, [(0.1, UP_Z)] * 6, t0=3.0) == [(3.2, Posture.UPRIGHT)]


def test_uav_uses_tilt_alone():
    d = FallDetector(FallThresholds.uav())
    assert feed(d, [(0.2, 0.0)] * 10) == []  # sitting on the ground is not a crash
    assert feed(d, [(1.4, 5.0)] * 6, t0=1.0) == [(1.2, Posture.FALLEN)]


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(fallen_tilt=0.3, upright_tilt=0.5, fallen_height=None, upright_height=None),
        dict(fallen_tilt=0.8, upright_tilt=0.3, fallen_height=0.2, upright_height=None),
        dict(fallen_tilt=0.8, upright_tilt=0.3, fallen_height=0.3, upright_height=0.2),
        dict(fallen_tilt=0.8, upright_tilt=0.3, fallen_height=None, upright_height=None, confirm_time=-1.0),
    ],
)
def test_inconsistent_thresholds_are_refused(kwargs):
    with pytest.raises(ValueError):
        FallThresholds(**kwargs)
