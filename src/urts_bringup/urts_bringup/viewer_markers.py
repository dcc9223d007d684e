"""What the viewer node draws (issue 11, item 5), ROS-free: plain marker descriptions for RViz and Foxglove.

One ``MarkerSpec`` per visualization_msgs/Marker; the viewer node converts
them. Marker namespaces group what a user switches on and off: ``agents``
(a label with the agent's behaviour above it), ``victims`` (red: found,
green: served), ``team_areas`` (each team's search area as a closed line),
``footsteps/<biped namespace>`` (its planned soles). The area seen is not a marker:
``/coverage`` is an OccupancyGrid, which both viewers draw as a map layer.
All positions are in the map frame (m).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

#: visualization_msgs/Marker types used here
CUBE, SPHERE, LINE_STRIP, TEXT = 1, 2, 4, 9
FOUND = (0.85, 0.1, 0.1, 1.0)
SERVED = (0.1, 0.7, 0.2, 1.0)
AREA = (0.2, 0.4, 0.9, 0.8)
SOLE = (0.9, 0.6, 0.1, 0.7)
LABEL = (1.0, 1.0, 1.0, 1.0)
#: m above an agent where its label floats
LABEL_HEIGHT = 0.6


@dataclass(frozen=True)
class MarkerSpec:
    ns: str
    id: int
    kind: int
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw: float = 0.0
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    color: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    points: tuple[tuple[float, float, float], ...] = field(default_factory=tuple)
    text: str = ""


def agent_labels(agents: dict[str, tuple[Sequence[float], str]]) -> list[MarkerSpec]:
    """``agents``: namespace -> (position, behaviour name)."""
    return [
        MarkerSpec(
            "agents",
            k,
            TEXT,
            (float(p[0]), float(p[1]), float(p[2]) + LABEL_HEIGHT),
            scale=(0.0, 0.0, 0.3),
            color=LABEL,
            text=f"{ns.strip('/')}: {behavior}",
        )
        for k, (ns, (p, behavior)) in enumerate(sorted(agents.items()))
    ]


def victim_markers(victims: dict[str, tuple[Sequence[float], bool]]) -> list[MarkerSpec]:
    """``victims``: id -> (position, served): a sphere each, with its id above it."""
    out = []
    for k, (vid, (p, served)) in enumerate(sorted(victims.items())):
        color = SERVED if served else FOUND
        out.append(
            MarkerSpec("victims", 2 * k, SPHERE, (float(p[0]), float(p[1]), 0.2), scale=(0.4, 0.4, 0.4), color=color)
        )
        out.append(
            MarkerSpec(
                "victims",
                2 * k + 1,
                TEXT,
                (float(p[0]), float(p[1]), 0.7),
                scale=(0.0, 0.0, 0.3),
                color=color,
                text=f"{vid}{' (served)' if served else ''}",
            )
        )
    return out


def team_area_markers(areas: Iterable[tuple[float, float, float, float]]) -> list[MarkerSpec]:
    """``areas``: (x_min, x_max, y_min, y_max) per team, as the ground station partitions the map."""
    out = []
    for k, (x0, x1, y0, y1) in enumerate(areas):
        corners = ((x0, y0, 0.02), (x1, y0, 0.02), (x1, y1, 0.02), (x0, y1, 0.02), (x0, y0, 0.02))
        out.append(MarkerSpec("team_areas", k, LINE_STRIP, scale=(0.05, 0.0, 0.0), color=AREA, points=corners))
    return out


def footstep_markers(namespace: str, footholds: np.ndarray, sole: tuple[float, float]) -> list[MarkerSpec]:
    """``footholds``: (N, 3) x, y, yaw of one biped's planned soles; ``sole``: length, width (m)."""
    return [
        MarkerSpec(
            f"footsteps{namespace}",
            k,
            CUBE,
            (float(x), float(y), 0.005),
            yaw=float(yaw),
            scale=(sole[0], sole[1], 0.01),
            color=SOLE,
        )
        for k, (x, y, yaw) in enumerate(np.asarray(footholds, float).reshape(-1, 3))
    ]


__all__ = ["MarkerSpec", "agent_labels", "victim_markers", "team_area_markers", "footstep_markers"]
