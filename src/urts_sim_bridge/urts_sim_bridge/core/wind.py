"""Wind disturbance on the UAVs: a constant force plus seeded sinusoidal gusts.

The paper lists wind as an external disturbance of the UAV model (Section
IV, d_1 in eq. (10)) without a model. Following the scenario schema we apply
it as a map-frame force in newtons at each UAV's CoM, which is what d_1 is in
eq. (3)'s units (a velocity model through K_F would be negligible with the
paper's K_F = 0.01 N s/m):

    f_wind,i(t) = mean_i + gust_amplitude_i sin(2 pi t / gust_period + phi_i),  i = x, y, z

with phases phi_i drawn once from the scenario seed (and the agent's index,
so UAVs of different teams do not feel identical gusts), so a run is
reproducible. The force is smooth (C-infinity) in time.
"""

from __future__ import annotations

import math

import numpy as np


class WindField:
    def __init__(
        self,
        mean=(0.0, 0.0, 0.0),
        gust_amplitude=(0.0, 0.0, 0.0),
        gust_period: float = 4.0,
        seed: int = 0,
        stream: int = 0,
    ):
        if gust_period <= 0.0:
            raise ValueError("gust_period must be positive")
        self.mean = np.asarray(mean, dtype=float)
        self.gust_amplitude = np.asarray(gust_amplitude, dtype=float)
        self._omega = 2.0 * math.pi / float(gust_period)
        self.phase = np.random.default_rng([int(seed), int(stream)]).uniform(0.0, 2.0 * math.pi, size=3)
        self._axes = tuple(zip(self.mean.tolist(), self.gust_amplitude.tolist(), self.phase.tolist()))

    def force(self, t: float):
        """Map-frame wind force (N) at time t (s), as a tuple (evaluated every physics step)."""
        phase = self._omega * t
        return tuple(m + a * math.sin(phase + p) for m, a, p in self._axes)
