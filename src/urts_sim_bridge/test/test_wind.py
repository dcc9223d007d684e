"""Wind force: mean plus per-axis sinusoidal gusts with seeded phases."""

import numpy as np

from urts_sim_bridge.core.wind import WindField


def test_gusts_are_bounded_periodic_and_seeded():
    wind = WindField(mean=(0.3, 0.0, 0.0), gust_amplitude=(0.4, 0.2, 0.0), gust_period=4.0, seed=7, stream=1)
    times = np.linspace(0.0, 8.0, 801)
    forces = np.array([wind.force(t) for t in times])
    np.testing.assert_allclose(forces.max(axis=0), [0.7, 0.2, 0.0], atol=2e-3)
    np.testing.assert_allclose(forces.min(axis=0), [-0.1, -0.2, 0.0], atol=2e-3)
    np.testing.assert_allclose(forces[:401], forces[400:], atol=1e-12)  # period 4 s
    same = WindField((0.3, 0.0, 0.0), (0.4, 0.2, 0.0), 4.0, seed=7, stream=1)
    other_team = WindField((0.3, 0.0, 0.0), (0.4, 0.2, 0.0), 4.0, seed=7, stream=2)
    assert same.force(1.3) == wind.force(1.3)
    assert other_team.force(1.3) != wind.force(1.3)


def test_no_gust_gives_the_mean():
    wind = WindField(mean=(1.0, -2.0, 0.5))
    assert wind.force(3.7) == (1.0, -2.0, 0.5)
