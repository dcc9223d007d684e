"""Occupancy grid: obstacles marked (conservatively), free space free, OccupancyGrid layout."""

import numpy as np

from urts_common.scenario import Obstacle
from urts_sim_bridge.core.occupancy import FREE, OCCUPIED, rasterize


def test_axis_aligned_box_marks_exactly_its_cells():
    box = Obstacle(kind="box", center=(3.0, 2.0), size=(2.0, 1.0), height=1.0)
    grid = rasterize(10.0, 5.0, 0.5, [box.footprint()])
    assert grid.data.dtype == np.int8 and grid.data.shape == (10, 20)  # rows along y
    occupied = np.argwhere(grid.data == OCCUPIED)
    rows, cols = set(occupied[:, 0]), set(occupied[:, 1])
    assert rows == {3, 4} and cols == {4, 5, 6, 7}  # y in [1.5, 2.5], x in [2, 4]; edges touching do not count
    assert (grid.data == OCCUPIED).sum() == 8
    assert set(np.unique(grid.data)) == {FREE, OCCUPIED}


def test_rotated_box_and_polygon_cover_their_interior_and_spare_the_rest():
    rotated = Obstacle(kind="box", center=(5.0, 5.0), size=(3.0, 0.6), height=1.0, yaw=0.7)
    triangle = Obstacle(kind="polygon", vertices=((1.0, 7.0), (3.0, 7.5), (2.0, 9.5)), height=1.0)
    grid = rasterize(10.0, 10.0, 0.1, [rotated.footprint(), triangle.footprint()])
    rng = np.random.default_rng(0)
    for x, y in rng.uniform(0.0, 10.0, size=(2000, 2)):
        row, col = grid.cell(x, y)
        inside = rotated.contains(x, y) or triangle.contains(x, y)
        if inside:
            assert grid.data[row, col] == OCCUPIED
        elif not (rotated.contains(x, y, margin=0.15) or triangle.contains(x, y, margin=0.15)):
            assert grid.data[row, col] == FREE  # beyond one cell diagonal of the boundary


def test_thin_obstacle_is_not_lost_between_cell_centres():
    wall = Obstacle(kind="box", center=(2.03, 2.0), size=(0.02, 2.0), height=2.0)
    grid = rasterize(4.0, 4.0, 0.1, [wall.footprint()])
    assert (grid.data[:, 20] == OCCUPIED).sum() == 20


def test_empty_area_is_free():
    grid = rasterize(3.0, 2.0, 0.25, [])
    assert grid.width == 12 and grid.height == 8 and not grid.data.any()
