"""Fall detection from the base tilt and height, with hysteresis and a confirmation time.

A biped has fallen when its base tilts more than ``fallen_tilt`` or drops
below ``fallen_height`` above the ground; it is upright again only once the
tilt is under ``upright_tilt`` *and* the height above ``upright_height``. The
gap between the two pairs of thresholds and the ``confirm_time`` keep a
stumble or one noisy sample from toggling the behaviour. A UAV uses the tilt
alone (``fallen_height=None``): a quadrotor beyond ~70 degrees has crashed or
flipped.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from urts_common.parameters import OFF_BELOW_ZERO, parameter
from urts_common.robots import BIPED_PRESETS, BipedParams

_TIME_EPS = 1e-9  # s: stamps are sums of float periods; 0.2 must mean 0.2


def nominal_biped_base_height(biped: BipedParams = BIPED_PRESETS["default"]) -> float:
    """Pelvis height with straight legs, from the one robot model (robots.py)."""
    return biped.leg_length + biped.hip_drop


@dataclass(frozen=True)
class FallThresholds:
    fallen_tilt: float = parameter(doc="Base tilt beyond which the agent has fallen, rad")
    upright_tilt: float = parameter(doc="Base tilt under which it is upright again, rad")
    fallen_height: float | None = parameter(
        doc="Base height under which a biped has fallen, m (< 0 with upright_height: height not used)",
        off=OFF_BELOW_ZERO,
    )
    upright_height: float | None = parameter(
        doc="Base height over which a biped is upright again, m (< 0 with fallen_height: not used)",
        off=OFF_BELOW_ZERO,
    )
    confirm_time: float = parameter(0.2, "How long a posture change must hold, sim s")

    def __post_init__(self):
        if not 0.0 < self.upright_tilt < self.fallen_tilt:
            raise ValueError("need 0 < upright_tilt < fallen_tilt")
        if (self.fallen_height is None) != (self.upright_height is None):
            raise ValueError("fallen_height and upright_height are set together")
        if self.fallen_height is not None and not self.fallen_height < self.upright_height:
            raise ValueError("need fallen_height < upright_height")
        if self.confirm_time < 0.0:
            raise ValueError("confirm_time must be >= 0")

    @staticmethod
    def biped(nominal_height: float | None = None) -> FallThresholds:
        """Half the straight-leg base height is down; three quarters is back up."""
        h = nominal_biped_base_height() if nominal_height is None else nominal_height
        return FallThresholds(fallen_tilt=0.8, upright_tilt=0.3, fallen_height=0.5 * h, upright_height=0.75 * h)

    @staticmethod
    def uav() -> FallThresholds:
        return FallThresholds(fallen_tilt=1.2, upright_tilt=0.5, fallen_height=None, upright_height=None)


class Posture(Enum):
    UPRIGHT = "upright"
    FALLEN = "fallen"


class FallDetector:
    """Debounced posture: ``update`` returns the new posture when it changes, else None."""

    def __init__(self, thresholds: FallThresholds):
        self.thresholds = thresholds
        self.posture = Posture.UPRIGHT
        self._candidate_since: float | None = None

    def _looks_fallen(self, tilt: float, height: float) -> bool:
        th = self.thresholds
        return tilt > th.fallen_tilt or (th.fallen_height is not None and height < th.fallen_height)

    def _looks_upright(self, tilt: float, height: float) -> bool:
        th = self.thresholds
        return tilt < th.upright_tilt and (th.upright_height is None or height > th.upright_height)

    def update(self, tilt: float, height: float, now: float) -> Posture | None:
        flips = (
            self._looks_fallen(tilt, height) if self.posture == Posture.UPRIGHT else self._looks_upright(tilt, height)
        )
        if not flips:
            self._candidate_since = None
            return None
        if self._candidate_since is None:
            self._candidate_since = now
        if now - self._candidate_since < self.thresholds.confirm_time - _TIME_EPS:
            return None
        self.posture = Posture.FALLEN if self.posture == Posture.UPRIGHT else Posture.UPRIGHT
        self._candidate_since = None
        return self.posture
