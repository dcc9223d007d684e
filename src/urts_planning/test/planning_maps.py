"""Small maps with known answers for the urts_planning tests."""

import numpy as np

from urts_planning.core.errors import PlanError
from urts_planning.core.occupancy import OccupancyGridMap


def empty_map(width_m=20.0, height_m=10.0, resolution=0.1):
    return OccupancyGridMap(
        np.zeros((int(round(height_m / resolution)), int(round(width_m / resolution))), np.int8), resolution
    )


def wall_map(gap_y=None, width_m=20.0, height_m=10.0, resolution=0.1, wall_x=(9.5, 10.5)):
    """A vertical wall across the map at x in wall_x; ``gap_y`` = (y0, y1) leaves a doorway."""
    grid = empty_map(width_m, height_m, resolution)
    xs, ys = grid.cell_centres()
    wall = (xs >= wall_x[0]) & (xs < wall_x[1])
    if gap_y is not None:
        wall &= ~((ys >= gap_y[0]) & (ys < gap_y[1]))
    return grid.with_obstacles(wall)


def true_clearance(grid, points):
    """Exact distance from each point to the nearest occupied cell (as a square) or the map border."""
    from scipy.spatial import cKDTree

    points = np.atleast_2d(np.asarray(points, float))[:, :2]
    x0, x1, y0, y1 = grid.bounds
    border = np.min([points[:, 0] - x0, x1 - points[:, 0], points[:, 1] - y0, y1 - points[:, 1]], axis=0)
    cells = np.argwhere(grid.obstacle_mask)
    if len(cells) == 0:
        return border
    lo = np.array(grid.origin) + cells[:, ::-1] * grid.resolution
    k = min(32, len(lo))
    _, nearest = cKDTree(lo + 0.5 * grid.resolution).query(points, k=k)
    nearest = nearest.reshape(len(points), k)
    gap = np.maximum(
        np.maximum(lo[nearest] - points[:, None, :], points[:, None, :] - (lo[nearest] + grid.resolution)), 0.0
    )
    return np.minimum(np.linalg.norm(gap, axis=-1).min(axis=1), border)


def densify(points, step=0.02):
    """Points every ``step`` along a polyline, to test a whole path rather than its vertices."""
    from urts_planning.core.paths import resample

    return resample(np.asarray(points, float)[:, :2], step)


def assert_valid_path(grid, result, start, goal, radius=0.25, resolution=0.1):
    """``result`` joins ``start`` to ``goal``, resampled at ``resolution``, and keeps a disc of ``radius`` clear."""
    assert result.error == PlanError.NONE, result.message
    poses = result.poses
    assert np.allclose(poses[0, :2], start[:2]) and np.allclose(poses[-1, :2], goal[:2])
    steps = np.linalg.norm(np.diff(poses[:, :2], axis=0), axis=1)
    assert steps.max() <= resolution + 1e-9  # resampled at the configured resolution
    assert true_clearance(grid, densify(poses)).min() >= radius  # the whole path keeps the footprint clear
