"""Split the search area into team areas and sub-regions (Section II: "each team is
responsible for a small area of the overall search area").

Regions are axis-aligned rectangles. A split puts the cuts so that every
part holds the same number of free cells, so teams get equal work rather
than equal ground.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .occupancy import OccupancyGridMap


@dataclass(frozen=True)
class Region:
    """[x_min, x_max) x [y_min, y_max) in map-frame metres."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float

    def __post_init__(self):
        for name in ("x_min", "x_max", "y_min", "y_max"):
            object.__setattr__(self, name, float(getattr(self, name)))

    @property
    def width(self) -> float:
        return self.x_max - self.x_min

    @property
    def height(self) -> float:
        return self.y_max - self.y_min

    def mask(self, grid: OccupancyGridMap) -> np.ndarray:
        """Cells of ``grid`` whose centre lies in the region."""
        xs, ys = grid.cell_centres()
        return (xs >= self.x_min) & (xs < self.x_max) & (ys >= self.y_min) & (ys < self.y_max)

    def contains(self, xy) -> np.ndarray:
        xy = np.asarray(xy, float)
        return (
            (xy[..., 0] >= self.x_min)
            & (xy[..., 0] < self.x_max)
            & (xy[..., 1] >= self.y_min)
            & (xy[..., 1] < self.y_max)
        )


def map_region(grid: OccupancyGridMap) -> Region:
    return Region(*grid.bounds)


def split_equal_free(grid: OccupancyGridMap, region: Region, parts: int, axis: int) -> list[Region]:
    """``parts`` strips of ``region`` cut across ``axis`` (0: cuts at x values, 1: at y) with equal free area."""
    if parts < 1:
        raise ValueError(f"parts must be >= 1, got {parts}")
    free = grid.free_mask & region.mask(grid)
    counts = free.sum(axis=0 if axis == 0 else 1).astype(float)  # per column (axis 0) or per row (axis 1)
    lo, hi = (region.x_min, region.x_max) if axis == 0 else (region.y_min, region.y_max)
    origin = grid.origin[axis]
    edges = origin + np.arange(len(counts) + 1) * grid.resolution
    cumulative = np.concatenate([[0.0], np.cumsum(counts)])
    if cumulative[-1] == 0:  # no free cell: equal ground
        cuts = np.linspace(lo, hi, parts + 1)
    else:
        targets = cumulative[-1] * np.arange(1, parts) / parts
        inner = np.interp(targets, cumulative, edges)
        cuts = np.concatenate([[lo], np.clip(inner, lo, hi), [hi]])
    if axis == 0:
        return [Region(cuts[k], cuts[k + 1], region.y_min, region.y_max) for k in range(parts)]
    return [Region(region.x_min, region.x_max, cuts[k], cuts[k + 1]) for k in range(parts)]


def grid_shape(parts: int, width: float, height: float) -> tuple[int, int]:
    """(columns, rows) with columns * rows == parts whose cells are the most nearly square."""
    best = None
    for cols in range(1, parts + 1):
        if parts % cols:
            continue
        rows = parts // cols
        aspect = abs(np.log((width / cols) / (height / rows)))
        if best is None or aspect < best[0]:
            best = (aspect, cols, rows)
    return best[1], best[2]


def partition_teams(grid: OccupancyGridMap, teams: int, region: Region = None) -> list[Region]:
    """N team areas: columns of equal free area, each cut into rows of equal free area."""
    region = region or map_region(grid)
    cols, rows = grid_shape(teams, region.width, region.height)
    areas = []
    for column in split_equal_free(grid, region, cols, axis=0):
        areas.extend(split_equal_free(grid, column, rows, axis=1))
    return areas
