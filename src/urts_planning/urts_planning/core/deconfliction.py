"""UAV deconfliction by altitude layers (Assumption 2.4: UAVs follow their waypoints directly).

UAVs need no path planner, but two UAVs whose routes cross at the same
height could collide. Routes that come closer than ``min_separation`` in
the plane form the edges of a conflict graph; a greedy colouring gives each
UAV a layer, and layer k flies ``k * layer_spacing`` above the base
altitude (a higher camera sees more, so coverage only grows).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from urts_common.parameters import parameter

from .paths import resample


@dataclass(frozen=True)
class LayerConfig:
    """The ground station's deconfliction parameters (declared with the prefix ``uav_``)."""

    layer_spacing: float = parameter(2.0, "Height between UAV altitude layers when routes cross, m")
    min_separation: float = parameter(3.0, "UAV routes closer than this in the plane are deconflicted, m")


def routes_conflict(a, b, min_separation: float) -> bool:
    """Whether two planar routes pass within ``min_separation`` of each other anywhere."""
    pa = resample(np.asarray(a, float)[:, :2], 0.5 * min_separation) if len(a) > 1 else np.asarray(a, float)[:, :2]
    pb = resample(np.asarray(b, float)[:, :2], 0.5 * min_separation) if len(b) > 1 else np.asarray(b, float)[:, :2]
    if len(pa) == 0 or len(pb) == 0:
        return False
    for chunk in np.array_split(pa, max(1, len(pa) // 512)):
        if (np.linalg.norm(chunk[:, None, :] - pb[None, :, :], axis=-1) < min_separation).any():
            return True
    return False


def altitude_layers(routes: Mapping[str, np.ndarray], min_separation: float) -> dict[str, int]:
    """Layer index per UAV: the smallest not used by a UAV whose route conflicts (names in sorted order)."""
    names = sorted(routes)
    layers: dict[str, int] = {}
    for name in names:
        taken = {layers[other] for other in layers if routes_conflict(routes[name], routes[other], min_separation)}
        layers[name] = next(k for k in range(len(names) + 1) if k not in taken)
    return layers


def apply_layers(
    routes: Mapping[str, np.ndarray], layers: Mapping[str, int], layer_spacing: float
) -> dict[str, np.ndarray]:
    """Routes with z raised by their layer."""
    out = {}
    for name, route in routes.items():
        raised = np.array(route, dtype=float, copy=True)
        raised[:, 2] += layers.get(name, 0) * layer_spacing
        out[name] = raised
    return out
