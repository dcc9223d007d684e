"""Fast validity checks on C_free for a disc robot (Section II.B).

A point is valid when the precomputed clearance of its cell (a lower bound
from the distance transform, see ``OccupancyGridMap.clearance``) is at least
``robot_radius + resolution / 4`` and it keeps ``robot_radius`` away from
every dynamic obstacle disc (another agent's predicted positions). A segment
is valid when its points sampled every ``resolution / 2`` are: any point of
the segment is within ``resolution / 4`` of a sample, and the clearance is
1-Lipschitz, so the extra quarter cell in the threshold makes the whole
segment keep ``robot_radius`` from the obstacles.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cached_property

import numpy as np
from scipy import ndimage

from .occupancy import OccupancyGridMap

#: (x, y, radius) of a disc to avoid, in map-frame metres.
Disc = tuple[float, float, float]


class GridValidity:
    """Validity of points and straight segments on one map for one robot radius."""

    def __init__(self, grid: OccupancyGridMap, robot_radius: float, discs: Sequence[Disc] = ()):
        if robot_radius < 0:
            raise ValueError(f"robot_radius must be >= 0, got {robot_radius}")
        self.grid = grid
        self.robot_radius = float(robot_radius)
        self.discs = np.asarray(discs, dtype=float).reshape(-1, 3)
        self._static_valid = grid.valid_mask(self.robot_radius + grid.resolution / 4.0)

    def with_discs(self, discs: Sequence[Disc]) -> GridValidity:
        """The same map and radius with other dynamic obstacle discs (static part shared)."""
        other = object.__new__(GridValidity)
        other.grid, other.robot_radius = self.grid, self.robot_radius
        other.discs = np.asarray(discs, dtype=float).reshape(-1, 3)
        other._static_valid = self._static_valid
        return other

    @cached_property
    def valid_mask(self) -> np.ndarray:
        """Cells valid for the robot, dynamic discs included (rasterised at cell centres)."""
        mask = self._static_valid.copy()
        if len(self.discs):
            xs, ys = self.grid.cell_centres()
            for cx, cy, r in self.discs:
                mask &= (xs - cx) ** 2 + (ys - cy) ** 2 > (r + self.robot_radius) ** 2
        return mask

    @cached_property
    def components(self) -> np.ndarray:
        """8-connected component label of each valid cell (0 = invalid).

        Any continuous path through valid points crosses a chain of 4- or
        8-adjacent valid cells, so two points in different components have no
        path between them: the planner reports NO_VALID_PATH at once instead of
        spending its whole timeout.
        """
        labels, _ = ndimage.label(self.valid_mask, structure=np.ones((3, 3), dtype=int))
        return labels

    def component_of(self, xy) -> int:
        row, col = self.grid.world_to_cell(np.asarray(xy, dtype=float)[:2])
        return int(self.components[row, col])

    def points_valid(self, xy) -> np.ndarray:
        """Vectorised validity of (N, 2) world points."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))[:, :2]
        rc = self.grid.world_to_cell(xy)
        ok = self.grid.contains(xy) & self._static_valid[rc[:, 0], rc[:, 1]]
        for cx, cy, r in self.discs:
            ok &= (xy[:, 0] - cx) ** 2 + (xy[:, 1] - cy) ** 2 > (r + self.robot_radius) ** 2
        return ok

    def points_surely_blocked(self, xy) -> np.ndarray:
        """True where a point is certainly closer than ``robot_radius`` to an obstacle (or off the map).

        The clearance of a cell is within (sqrt(2) + 1 / sqrt(2)) res of the
        true distance of any of its points, so this test never flags a point
        the planner accepted: it decides "the map change hit the path"
        without re-sampling artefacts.
        """
        xy = np.atleast_2d(np.asarray(xy, dtype=float))[:, :2]
        upper = self.grid.clearance_at(xy) + (np.sqrt(2.0) + np.sqrt(0.5)) * self.grid.resolution
        blocked = upper < self.robot_radius
        for cx, cy, r in self.discs:
            blocked |= (xy[:, 0] - cx) ** 2 + (xy[:, 1] - cy) ** 2 < (r + self.robot_radius) ** 2
        return blocked

    def point_valid(self, x: float, y: float) -> bool:
        """Scalar check for the OMPL state validity callback (a Python bool, not numpy's)."""
        g = self.grid
        col = int((x - g.origin[0]) // g.resolution)
        row = int((y - g.origin[1]) // g.resolution)
        rows, cols = g.shape
        if not (0 <= row < rows and 0 <= col < cols) or not self._static_valid[row, col]:
            return False
        for cx, cy, r in self.discs:
            if (x - cx) ** 2 + (y - cy) ** 2 <= (r + self.robot_radius) ** 2:
                return False
        return True

    def segment_valid(self, a, b) -> bool:
        """Whether the straight segment a -> b stays in C_free (samples every resolution / 2)."""
        a = np.asarray(a, dtype=float)[:2]
        b = np.asarray(b, dtype=float)[:2]
        n = int(np.ceil(np.hypot(*(b - a)) / (0.5 * self.grid.resolution))) + 1
        t = np.linspace(0.0, 1.0, max(n, 2))[:, None]
        return bool(self.points_valid(a + t * (b - a)).all())

    def polyline_valid(self, points) -> np.ndarray:
        """Validity of each segment of an (N, 2+) polyline, shape (N - 1,)."""
        points = np.asarray(points, dtype=float)
        return np.array([self.segment_valid(points[i], points[i + 1]) for i in range(len(points) - 1)], dtype=bool)
