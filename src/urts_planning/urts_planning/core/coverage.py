"""Search-task generation: coverage routes over a team area (Section II, search tasks).

* UAV (Assumption 2.4: no obstacles in the air): a lawnmower at flight
  altitude h. A downward camera of field of view fov sees a square of half
  width a = h tan(fov / 2); lanes are 2 a (1 - overlap) apart at most.
* Biped: a boustrophedon over the free space of its sub-region. It sees a
  disc of radius R (it turns on the spot to look around, Section II's
  "rotating in place to collect more environment info"); lanes are
  2 R (1 - overlap) apart at most. A lane sample that falls in C_obs slides
  sideways (at most half a lane) to the nearest valid point, so lanes bend
  around obstacles; samples that cannot are dropped. Only points in the
  robot's connected component of C_free are used, so every waypoint is
  reachable. Free cells the lanes still miss get an extra waypoint each
  cluster, inserted where it lengthens the route least.

``footprint_coverage`` measures the result on the grid: the union of the
footprints along the route over the known-free cells of the area.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from .occupancy import OccupancyGridMap
from .partition import Region
from .paths import resample
from .validity import GridValidity


def camera_half_width(altitude: float, fov: float) -> float:
    """a = h tan(fov / 2): half the side of the square a downward camera sees."""
    return altitude * np.tan(0.5 * fov)


def lane_offsets(lo: float, hi: float, spacing: float) -> np.ndarray:
    """Evenly spread lane centres, at most ``spacing`` apart and half a spacing from the edges."""
    count = max(1, int(np.ceil((hi - lo) / spacing - 1e-9)))
    return lo + (np.arange(count) + 0.5) * (hi - lo) / count


def lawnmower(region: Region, altitude: float, fov: float, overlap: float = 0.2) -> np.ndarray:
    """UAV waypoints (N, 3): lanes along the region's long side, turning at its edges."""
    half = camera_half_width(altitude, fov)
    spacing = 2.0 * half * (1.0 - overlap)
    along_x = region.width >= region.height
    cross_lo, cross_hi = (region.y_min, region.y_max) if along_x else (region.x_min, region.x_max)
    a_lo, a_hi = (region.x_min, region.x_max) if along_x else (region.y_min, region.y_max)
    points = []
    for k, c in enumerate(lane_offsets(cross_lo, cross_hi, spacing)):
        ends = (a_lo, a_hi) if k % 2 == 0 else (a_hi, a_lo)
        for a in ends:
            points.append((a, c, altitude) if along_x else (c, a, altitude))
    return np.asarray(points, dtype=float)


def biped_route(
    validity: GridValidity,
    region: Region,
    sensor_range: float,
    overlap: float = 0.2,
    component: int | None = None,
    repair: bool = True,
) -> np.ndarray:
    """Biped waypoints (N, 3) at z = 0 covering the free space of ``region``; may be empty.

    ``component``: the label (``validity.components``) of C_free the robot
    is in; default the largest one.
    """
    grid = validity.grid
    labels = validity.components
    if component is None:
        sizes = np.bincount(labels.ravel())
        sizes[0] = 0
        component = int(np.argmax(sizes)) if sizes.sum() else 0
    if component == 0:
        return np.zeros((0, 3))
    spacing = 2.0 * sensor_range * (1.0 - overlap)
    step = 0.5 * sensor_range
    along_x = region.width >= region.height
    cross_lo, cross_hi = (region.y_min, region.y_max) if along_x else (region.x_min, region.x_max)
    a_lo, a_hi = (region.x_min, region.x_max) if along_x else (region.y_min, region.y_max)
    lanes = lane_offsets(cross_lo, cross_hi, spacing)
    half_lane = 0.5 * (lanes[1] - lanes[0]) if len(lanes) > 1 else 0.5 * (cross_hi - cross_lo)
    shifts = np.arange(0.0, half_lane + 1e-9, grid.resolution)
    shifts = np.concatenate([[0.0], np.ravel(np.column_stack([shifts[1:], -shifts[1:]]))])  # 0, +d, -d, +2d, ...
    along = lane_offsets(a_lo, a_hi, step)
    route = []
    for k, c in enumerate(lanes):
        a = along if k % 2 == 0 else along[::-1]
        cross = c + shifts[None, :]
        u = np.repeat(a[:, None], len(shifts), axis=1)
        v = np.repeat(cross, len(a), axis=0)
        xy = np.stack([u, v], axis=-1) if along_x else np.stack([v, u], axis=-1)
        ok = _usable(validity, labels, component, xy.reshape(-1, 2)).reshape(u.shape)
        first = np.argmax(ok, axis=1)
        found = ok[np.arange(len(a)), first]
        route.extend(xy[np.arange(len(a)), first][found])
    route = np.asarray(route, dtype=float).reshape(-1, 2)
    if repair and len(route):
        route = _fill_gaps(validity, labels, component, region, route, sensor_range)
    route = _drop_collinear(validity, route)
    return np.column_stack([route, np.zeros(len(route))])


def _usable(validity: GridValidity, labels: np.ndarray, component: int, xy: np.ndarray) -> np.ndarray:
    rc = validity.grid.world_to_cell(xy)
    return validity.points_valid(xy) & (labels[rc[:, 0], rc[:, 1]] == component)


def _fill_gaps(validity, labels, component, region, route, sensor_range) -> np.ndarray:
    """Add one waypoint per cluster of free cells the lanes miss, at the cheapest insertion."""
    grid = validity.grid
    area = grid.free_mask & region.mask(grid)
    missed = area & ~disc_footprint(grid, route, sensor_range, validity)
    clusters, count = ndimage.label(missed, structure=np.ones((3, 3), dtype=int))
    if count == 0:
        return route
    usable = validity.valid_mask & (labels == component)
    if not usable.any():
        return route
    # nearest usable cell to every cell, once
    _, (near_r, near_c) = ndimage.distance_transform_edt(~usable, return_indices=True)
    xs, ys = grid.cell_centres()
    for label, index in enumerate(ndimage.find_objects(clusters), start=1):
        cells = np.argwhere(clusters[index] == label) + [index[0].start, index[1].start]
        centre = cells.mean(axis=0).round().astype(int)
        r, c = near_r[centre[0], centre[1]], near_c[centre[0], centre[1]]
        point = np.array([xs[r, c], ys[r, c]])
        if (
            np.min(np.hypot(xs[cells[:, 0], cells[:, 1]] - point[0], ys[cells[:, 0], cells[:, 1]] - point[1]))
            > sensor_range
        ):
            continue  # no reachable spot sees this cluster
        route = _insert_cheapest(route, point)
    return route


def _insert_cheapest(route: np.ndarray, point: np.ndarray) -> np.ndarray:
    if len(route) == 1:
        return np.vstack([route, point])
    a, b = route[:-1], route[1:]
    extra = np.linalg.norm(a - point, axis=1) + np.linalg.norm(b - point, axis=1) - np.linalg.norm(b - a, axis=1)
    k = int(np.argmin(extra)) + 1
    return np.vstack([route[:k], point, route[k:]])


def _drop_collinear(validity: GridValidity, route: np.ndarray) -> np.ndarray:
    """Remove waypoints that sit on the straight, valid segment joining their neighbours."""
    if len(route) < 3:
        return route
    keep = [route[0]]
    for i in range(1, len(route) - 1):
        a, p, b = keep[-1], route[i], route[i + 1]
        ab = b - a
        off_line = abs(ab[0] * (p - a)[1] - ab[1] * (p - a)[0]) / max(np.hypot(*ab), 1e-9)
        between = np.dot(p - a, ab) > 0 and np.dot(p - b, -ab) > 0
        if off_line < 0.5 * validity.grid.resolution and between and validity.segment_valid(a, b):
            continue
        keep.append(p)
    keep.append(route[-1])
    return np.asarray(keep)


def _route_samples(route: np.ndarray, validity: GridValidity | None, spacing: float) -> np.ndarray:
    """Points along the route every ``spacing``; legs that are not straight-valid count only at their ends."""
    route = np.asarray(route, float)[:, :2]
    if len(route) < 2:
        return route
    samples = [route]
    for a, b in zip(route[:-1], route[1:]):
        if validity is None or validity.segment_valid(a, b):
            samples.append(resample(np.stack([a, b]), spacing))
    return np.concatenate(samples)


def _rasterise(grid: OccupancyGridMap, points: np.ndarray) -> np.ndarray:
    marked = np.zeros(grid.shape, dtype=bool)
    inside = grid.contains(points)
    rc = grid.world_to_cell(points[inside])
    marked[rc[:, 0], rc[:, 1]] = True
    return marked


def disc_footprint(
    grid: OccupancyGridMap, route, sensor_range: float, validity: GridValidity | None = None
) -> np.ndarray:
    """Cells within ``sensor_range`` of the route (a ground robot's disc sensor)."""
    marked = _rasterise(grid, _route_samples(route, validity, 0.5 * grid.resolution))
    if not marked.any():
        return marked
    return ndimage.distance_transform_edt(~marked) * grid.resolution <= sensor_range


def square_footprint(grid: OccupancyGridMap, route, half_width: float) -> np.ndarray:
    """Cells within ``half_width`` (Chebyshev) of the route (a UAV's downward camera)."""
    marked = _rasterise(grid, _route_samples(route, None, 0.5 * grid.resolution))
    size = 2 * int(np.floor(half_width / grid.resolution)) + 1
    return ndimage.maximum_filter(marked, size=size, mode="constant")


def footprint_coverage(grid: OccupancyGridMap, region: Region, covered: np.ndarray) -> float:
    """Fraction of the region's known-free cells inside ``covered``."""
    area = grid.free_mask & region.mask(grid)
    total = int(area.sum())
    return float((covered & area).sum() / total) if total else 1.0
