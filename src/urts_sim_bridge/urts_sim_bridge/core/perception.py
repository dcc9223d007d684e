"""Victim detection: the "visual object recognition" block of paper Fig. 1.

Sensor footprints:

* UAV: a downward camera fixed to the body, looking along -z_b. A victim
  is seen when the angle between -z_b and the ray to it is at most
  ``half_angle`` and the slant range at most ``max_range``. Tilting the UAV
  tilts the cone.
* biped: a forward sensor at the pelvis. A victim is seen when its
  horizontal distance is at most ``range`` and its bearing is within
  ``fov / 2`` of the pelvis heading (yaw).

Either way the ray must not pass through an obstacle (``line_of_sight``,
provided by the world). Each victim is reported once, to the first agent
that sees it; later sightings are not news for the ground station.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

LineOfSight = Callable[[np.ndarray, np.ndarray], bool]


@dataclass(frozen=True)
class ConeFootprint:
    """Downward cone of a UAV camera."""

    half_angle: float  # rad
    max_range: float  # m


@dataclass(frozen=True)
class SectorFootprint:
    """Horizontal sector of a biped's forward sensor."""

    range: float  # m
    fov: float  # rad, full angle


@dataclass(frozen=True)
class Detection:
    victim_id: str
    position: tuple[float, float, float]
    agent: str
    range: float
    time: float


def cone_ranges(sensor: np.ndarray, rotation: np.ndarray, targets: np.ndarray, cone: ConeFootprint) -> np.ndarray:
    """Slant range to each of ``targets`` (N, 3) inside the downward cone, NaN outside it."""
    rays = np.atleast_2d(targets) - sensor
    distance = np.linalg.norm(rays, axis=1)
    down = -rotation[:, 2]
    inside = (distance <= cone.max_range) & (distance > 0.0) & (rays @ down >= distance * math.cos(cone.half_angle))
    return np.where(inside, distance, np.nan)


def sector_ranges(sensor: np.ndarray, yaw: float, targets: np.ndarray, sector: SectorFootprint) -> np.ndarray:
    """Horizontal range to each of ``targets`` (N, 2 or 3) inside the sector, NaN outside it."""
    targets = np.atleast_2d(targets)
    dx, dy = targets[:, 0] - sensor[0], targets[:, 1] - sensor[1]
    distance = np.hypot(dx, dy)
    bearing = np.arctan2(dy, dx) - yaw
    bearing = np.arctan2(np.sin(bearing), np.cos(bearing))
    return np.where((distance <= sector.range) & (np.abs(bearing) <= 0.5 * sector.fov), distance, np.nan)


def footprint_ranges(sensor: np.ndarray, rotation: np.ndarray, targets: np.ndarray, footprint) -> np.ndarray:
    """Range to each of ``targets`` inside an agent's footprint (cone or sector), NaN outside it."""
    if isinstance(footprint, ConeFootprint):
        return cone_ranges(sensor, rotation, targets, footprint)
    return sector_ranges(sensor, math.atan2(rotation[1, 0], rotation[0, 0]), targets, footprint)


class VictimDetector:
    """Reports each victim once, when it first falls in some agent's footprint."""

    def __init__(self, victims: dict[str, Sequence[float]], line_of_sight: LineOfSight | None = None):
        self._victims = {
            vid: np.array([p[0], p[1], p[2] if len(p) > 2 else 0.0], dtype=float) for vid, p in victims.items()
        }
        self._line_of_sight = line_of_sight
        self._reported: dict[str, Detection] = {}

    @property
    def reported(self) -> dict[str, Detection]:
        return dict(self._reported)

    def _visible(self, sensor: np.ndarray, target: np.ndarray) -> bool:
        return self._line_of_sight is None or self._line_of_sight(sensor, target)

    def observe(self, t: float, agent: str, sensor: np.ndarray, rotation: np.ndarray, footprint) -> list[Detection]:
        """New detections by one agent whose sensor sits at ``sensor`` with body rotation ``rotation``."""
        found = []
        for vid, target in self._victims.items():
            if vid in self._reported:
                continue
            distance = float(footprint_ranges(sensor, rotation, target, footprint)[0])
            if math.isnan(distance) or not self._visible(sensor, target):
                continue
            detection = Detection(vid, tuple(float(x) for x in target), agent, distance, t)
            self._reported[vid] = detection
            found.append(detection)
        return found
