import numpy as np
from scipy import ndimage

from urts_planning.core.occupancy import OccupancyGridMap, changed_cells, disc_mask, random_box_map


def test_world_cell_round_trip_with_origin():
    grid = OccupancyGridMap(np.zeros((50, 80), np.int8), 0.1, origin=(-2.0, 3.0))
    assert grid.bounds == (-2.0, 6.0, 3.0, 8.0)
    xs, ys = grid.cell_centres()
    rc = grid.world_to_cell(np.stack([xs, ys], axis=-1))
    rows, cols = np.indices(grid.shape)
    assert np.array_equal(rc[..., 0], rows) and np.array_equal(rc[..., 1], cols)
    assert not grid.contains((6.0, 5.0)) and grid.contains((5.99, 7.99)) and not grid.contains((-2.01, 5.0))


def test_clearance_is_a_lower_bound_of_the_true_distance_to_obstacles():
    rng = np.random.default_rng(3)
    grid = random_box_map(10.0, 0.1, 0.1, rng, box_range_m=(0.3, 1.5))
    occupied = np.argwhere(grid.obstacle_mask)
    # obstacle cells as squares: distance from a point to the nearest square
    lo = grid.origin + occupied[:, ::-1] * grid.resolution
    hi = lo + grid.resolution
    points = rng.uniform(0.0, 10.0, size=(300, 2))
    for p in points:
        d = np.linalg.norm(np.maximum(np.maximum(lo - p, p - hi), 0.0), axis=1).min()
        d = min(d, p[0], p[1], 10.0 - p[0], 10.0 - p[1])  # the map border counts as an obstacle
        assert grid.clearance_at(p) <= d + 1e-9


def test_unknown_cells_follow_the_policy():
    data = np.zeros((20, 20), np.int8)
    data[:, 10:] = -1
    assert not OccupancyGridMap(data, 0.1, unknown_is_free=True).obstacle_mask.any()
    assert OccupancyGridMap(data, 0.1, unknown_is_free=False).obstacle_mask[:, 10:].all()
    assert not OccupancyGridMap(data, 0.1).free_mask[:, 10:].any()  # unknown is never search area


def test_valid_mask_inflates_by_the_radius():
    data = np.zeros((101, 101), np.int8)
    data[50, 50] = 100
    grid = OccupancyGridMap(data, 0.1)
    valid = grid.valid_mask(1.0)
    centre = np.array([5.05, 5.05])
    xs, ys = grid.cell_centres()
    dist = np.hypot(xs - centre[0], ys - centre[1])
    assert not valid[dist < 1.0].any()  # everything within the radius is blocked
    assert valid[(dist > 1.0 + 0.2) & (np.minimum.reduce([xs, ys, 10.1 - xs, 10.1 - ys]) > 1.2)].all()


def test_changed_cells_and_random_map_fill():
    rng = np.random.default_rng(0)
    grid = random_box_map(20.0, 0.1, 0.1, rng, keep_free=[(1.0, 1.0, 0.8)])
    assert 0.1 <= grid.obstacle_mask.mean() < 0.13
    assert not grid.obstacle_mask[disc_mask(grid, (1.0, 1.0), 0.8)].any()
    block = np.zeros(grid.shape, bool)
    block[5:8, 5:8] = True
    update = grid.with_obstacles(block)
    assert np.array_equal(changed_cells(grid, update), block & ~grid.obstacle_mask)
    assert changed_cells(None, grid).all()
    assert ndimage.label(grid.obstacle_mask)[1] > 1
