"""Occupancy grid of the area (the map of Assumption 2.3: perfect mapping).

Layout follows nav_msgs/OccupancyGrid: ``data[row, col]`` with row along y
and col along x, origin (0, 0) at the area's lower-left corner, cell (r, c)
covering [c res, (c + 1) res] x [r res, (r + 1) res]. Values: 0 free, 100
occupied (int8).

A cell is occupied when its square overlaps an obstacle's convex footprint
(conservative: a planner on this grid never clips a corner). For a convex
footprint P and a cell square S of half-size h centred at c, S meets P iff
c lies in the Minkowski sum P + S, which is P's edges pushed out by
h (|n_x| + |n_y|) (n the unit outward normal) intersected with P's bounding
box grown by h. Touching along an edge does not count.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

FREE = 0
OCCUPIED = 100
_TOUCH = 1e-9


@dataclass(frozen=True)
class OccupancyGrid:
    data: np.ndarray  # int8, shape (height, width)
    resolution: float
    origin: tuple[float, float]

    @property
    def width(self) -> int:
        return int(self.data.shape[1])

    @property
    def height(self) -> int:
        return int(self.data.shape[0])

    def cell(self, x: float, y: float) -> tuple[int, int]:
        """(row, col) of the cell holding map point (x, y)."""
        return int(math.floor((y - self.origin[1]) / self.resolution)), int(
            math.floor((x - self.origin[0]) / self.resolution)
        )


def _cells(extent: float, resolution: float) -> int:
    n = extent / resolution
    return max(1, int(round(n)) if abs(n - round(n)) < 1e-6 else int(math.ceil(n)))


def rasterize(
    size_x: float, size_y: float, resolution: float, footprints: Sequence[Sequence[tuple[float, float]]]
) -> OccupancyGrid:
    """Grid of the area [0, size_x] x [0, size_y] with the given convex footprints marked."""
    width, height = _cells(size_x, resolution), _cells(size_y, resolution)
    half = 0.5 * resolution
    xs = (np.arange(width) + 0.5) * resolution
    ys = (np.arange(height) + 0.5) * resolution
    cx, cy = np.meshgrid(xs, ys)  # shape (height, width)
    occupied = np.zeros((height, width), dtype=bool)
    for footprint in footprints:
        pts = np.asarray(footprint, dtype=float)
        inside = (
            (cx > pts[:, 0].min() - half + _TOUCH)
            & (cx < pts[:, 0].max() + half - _TOUCH)
            & (cy > pts[:, 1].min() - half + _TOUCH)
            & (cy < pts[:, 1].max() + half - _TOUCH)
        )
        edges = np.roll(pts, -1, axis=0) - pts
        orientation = (
            1.0 if np.sum(pts[:, 0] * np.roll(pts[:, 1], -1) - np.roll(pts[:, 0], -1) * pts[:, 1]) > 0 else -1.0
        )
        for start, edge in zip(pts, edges):
            length = math.hypot(edge[0], edge[1])
            if length == 0.0:
                continue
            normal = orientation * np.array([edge[1], -edge[0]]) / length  # outward for either winding
            reach = half * (abs(normal[0]) + abs(normal[1]))
            inside &= (cx - start[0]) * normal[0] + (cy - start[1]) * normal[1] < reach - _TOUCH
        occupied |= inside
    data = np.where(occupied, OCCUPIED, FREE).astype(np.int8)
    return OccupancyGrid(data=data, resolution=float(resolution), origin=(0.0, 0.0))
