"""Occupancy grid with footprint inflation and a distance transform (Section II.B).

The configuration space C of Section II.B for a robot treated as a disc of
radius r: C_obs is every point closer than r to an occupied cell, C_free the
rest. The Euclidean distance transform of the obstacle cells gives each
cell's clearance once per map, so the validity check is a single lookup.

Conventions (nav_msgs/OccupancyGrid): ``data[row, col]`` with row = y index,
col = x index, values 0 free, 100 occupied (anything >= ``occupied_threshold``
counts as occupied), -1 unknown. ``origin`` is the world (x, y) of the
corner of cell (0, 0); the grid is axis-aligned with the map frame (a rotated
origin is rejected by the message conversion).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy import ndimage

FREE = 0
OCCUPIED = 100
UNKNOWN = -1


@dataclass(frozen=True)
class OccupancyGridMap:
    """An int8 grid (rows = y, cols = x) with its resolution (m/cell) and origin (m)."""

    data: np.ndarray
    resolution: float
    origin: tuple[float, float] = (0.0, 0.0)
    occupied_threshold: int = 50
    unknown_is_free: bool = True

    def __post_init__(self):
        grid = np.asarray(self.data, dtype=np.int8)
        if grid.ndim != 2 or grid.size == 0:
            raise ValueError(f"occupancy grid must be a non-empty 2-D array, got shape {grid.shape}")
        if not self.resolution > 0:
            raise ValueError(f"resolution must be positive, got {self.resolution}")
        grid.setflags(write=False)
        object.__setattr__(self, "data", grid)
        object.__setattr__(self, "origin", (float(self.origin[0]), float(self.origin[1])))

    # ------------------------------------------------------------ geometry
    @property
    def shape(self) -> tuple[int, int]:
        return self.data.shape

    @property
    def width_m(self) -> float:
        return self.data.shape[1] * self.resolution

    @property
    def height_m(self) -> float:
        return self.data.shape[0] * self.resolution

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the map in metres."""
        x0, y0 = self.origin
        return x0, x0 + self.width_m, y0, y0 + self.height_m

    def contains(self, xy) -> np.ndarray:
        """True where the world point(s) lie on the map."""
        xy = np.asarray(xy, dtype=float)
        x0, x1, y0, y1 = self.bounds
        return (xy[..., 0] >= x0) & (xy[..., 0] < x1) & (xy[..., 1] >= y0) & (xy[..., 1] < y1)

    def world_to_cell(self, xy) -> np.ndarray:
        """(..., 2) world points -> (..., 2) integer (row, col), clipped to the grid."""
        xy = np.asarray(xy, dtype=float)
        col = np.floor((xy[..., 0] - self.origin[0]) / self.resolution).astype(np.int64)
        row = np.floor((xy[..., 1] - self.origin[1]) / self.resolution).astype(np.int64)
        rows, cols = self.data.shape
        return np.stack([np.clip(row, 0, rows - 1), np.clip(col, 0, cols - 1)], axis=-1)

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """World x and y of every cell centre, each shaped like the grid."""
        rows, cols = self.data.shape
        xs = self.origin[0] + (np.arange(cols) + 0.5) * self.resolution
        ys = self.origin[1] + (np.arange(rows) + 0.5) * self.resolution
        return np.meshgrid(xs, ys)

    # ------------------------------------------------------------ occupancy
    @cached_property
    def obstacle_mask(self) -> np.ndarray:
        """Cells that are C_obs before inflation (occupied, and unknown unless allowed)."""
        mask = self.data >= self.occupied_threshold
        if not self.unknown_is_free:
            mask |= self.data < 0
        return mask

    @cached_property
    def free_mask(self) -> np.ndarray:
        """Known-free cells: the area a search must cover."""
        return (self.data >= 0) & (self.data < self.occupied_threshold)

    @cached_property
    def clearance(self) -> np.ndarray:
        """Lower bound (m) on the distance from any point of a cell to any obstacle.

        The EDT gives centre-to-centre distances d; a point is within
        res/sqrt(2) of its cell centre and an obstacle cell extends res/sqrt(2)
        from its centre, so d - sqrt(2) res is a safe bound. Off-map counts as
        obstacle (the planner never leaves the map). A map with no obstacle
        gets the distance to the border.
        """
        padded = np.pad(~self.obstacle_mask, 1, constant_values=False)
        dist = ndimage.distance_transform_edt(padded)[1:-1, 1:-1] * self.resolution
        return dist - np.sqrt(2.0) * self.resolution

    def valid_mask(self, radius: float) -> np.ndarray:
        """Cells whose every point is at least ``radius`` from any obstacle (C_free)."""
        return self.clearance >= radius

    def clearance_at(self, xy) -> np.ndarray:
        """Clearance (m) at world point(s); -inf off the map."""
        xy = np.asarray(xy, dtype=float)
        rc = self.world_to_cell(xy)
        value = self.clearance[rc[..., 0], rc[..., 1]]
        return np.where(self.contains(xy), value, -np.inf)

    def with_data(self, data: np.ndarray) -> OccupancyGridMap:
        """Same geometry and policy, new cell values (a map update)."""
        return OccupancyGridMap(data, self.resolution, self.origin, self.occupied_threshold, self.unknown_is_free)

    def with_obstacles(self, mask: np.ndarray) -> OccupancyGridMap:
        """A copy with the cells of ``mask`` marked occupied."""
        data = self.data.copy()
        data[mask] = OCCUPIED
        return self.with_data(data)


def changed_cells(old: OccupancyGridMap | None, new: OccupancyGridMap) -> np.ndarray:
    """Mask of cells whose obstacle status differs between two maps (all, if geometry differs)."""
    if old is None or old.shape != new.shape or old.resolution != new.resolution or old.origin != new.origin:
        return np.ones(new.shape, dtype=bool)
    return old.obstacle_mask != new.obstacle_mask


def disc_mask(grid: OccupancyGridMap, centre, radius: float) -> np.ndarray:
    """Cells whose centre lies within ``radius`` of ``centre`` (world metres)."""
    xs, ys = grid.cell_centres()
    return (xs - centre[0]) ** 2 + (ys - centre[1]) ** 2 <= radius**2


def random_box_map(
    size_m: float, resolution: float, fill: float, rng: np.random.Generator, box_range_m=(1.0, 4.0), keep_free=()
) -> OccupancyGridMap:
    """A square map with random axis-aligned boxes until ``fill`` of the cells are occupied.

    ``keep_free`` is a list of (x, y, radius) discs left free (starts and goals).
    Used by the tests and the benchmark: "10% random obstacles" means boxes,
    not salt noise, which the footprint inflation would turn into a wall.
    """
    n = int(round(size_m / resolution))
    occupied = np.zeros((n, n), dtype=bool)
    protect = np.zeros((n, n), dtype=bool)
    blank = OccupancyGridMap(np.zeros((n, n), dtype=np.int8), resolution)
    for x, y, r in keep_free:
        protect |= disc_mask(blank, (x, y), r)
    lo, hi = (max(1, int(round(b / resolution))) for b in box_range_m)
    count, target = 0, fill * n * n
    while count < target:
        h, w = rng.integers(lo, hi + 1, size=2)
        r0, c0 = rng.integers(0, n - h + 1), rng.integers(0, n - w + 1)
        box = (slice(r0, r0 + h), slice(c0, c0 + w))
        added = ~occupied[box] & ~protect[box]
        count += int(np.count_nonzero(added))
        occupied[box] |= added
    return blank.with_obstacles(occupied)
