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
from dataclasses import dataclass
from typing import Callable, Dict, List, Optional, Sequence, Tuple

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
    position: Tuple[float, float, float]
    agent: str
    range: float
    time: float


def in_cone(sensor: np.ndarray, rotation: np.ndarray, target: np.ndarray, cone: ConeFootprint) -> Optional[float]:
    """Slant range to ``target`` if it is inside the downward cone, else None."""
    ray = target - sensor
    distance = float(np.linalg.norm(ray))
    if distance > cone.max_range or distance == 0.0:
        return None
    down = -rotation[:, 2]
    return distance if float(ray @ down) >= distance * math.cos(cone.half_angle) else None


def in_sector(sensor: np.ndarray, yaw: float, target: np.ndarray, sector: SectorFootprint) -> Optional[float]:
    """Horizontal range to ``target`` if it is inside the sector, else None."""
    dx, dy = target[0] - sensor[0], target[1] - sensor[1]
    distance = math.hypot(dx, dy)
    if distance > sector.range:
        return None
    bearing = math.atan2(dy, dx) - yaw
    bearing = math.atan2(math.sin(bearing), math.cos(bearing))
    return distance if abs(bearing) <= 0.5 * sector.fov else None


class VictimDetector:
    """Reports each victim once, when it first falls in some agent's footprint."""

    def __init__(self, victims: Dict[str, Sequence[float]], line_of_sight: Optional[LineOfSight] = None):
        self._victims = {vid: np.array([p[0], p[1], p[2] if len(p) > 2 else 0.0], dtype=float) for vid, p in victims.items()}
        self._line_of_sight = line_of_sight
        self._reported: Dict[str, Detection] = {}

    @property
    def reported(self) -> Dict[str, Detection]:
        return dict(self._reported)

    def _visible(self, sensor: np.ndarray, target: np.ndarray) -> bool:
        return self._line_of_sight is None or self._line_of_sight(sensor, target)

    def observe(self, t: float, agent: str, sensor: np.ndarray, rotation: np.ndarray, footprint) -> List[Detection]:
        """New detections by one agent whose sensor sits at ``sensor`` with body rotation ``rotation``."""
        found = []
        yaw = math.atan2(rotation[1, 0], rotation[0, 0])
        for vid, target in self._victims.items():
            if vid in self._reported:
                continue
            if isinstance(footprint, ConeFootprint):
                distance = in_cone(sensor, rotation, target, footprint)
            else:
                distance = in_sector(sensor, yaw, target, footprint)
            if distance is None or not self._visible(sensor, target):
                continue
            detection = Detection(vid, tuple(float(x) for x in target), agent, distance, t)
            self._reported[vid] = detection
            found.append(detection)
        return found
