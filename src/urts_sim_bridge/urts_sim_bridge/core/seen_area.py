"""Coverage as area seen (issue 11): the union of the sensor footprints actually flown and walked, on the map grid.

Each free cell of the occupancy grid is seen once its centre, on the
ground, has fallen inside some agent's footprint -- the same cone and
sector as victim detection (``perception.footprint_ranges``) -- with a clear
line of sight. Seen cells stay seen. The coverage is the seen fraction of the
free cells; occupied cells (obstacles) are not area to search.

``grid_values`` is the ``/coverage`` grid (``urts_common.coverage_grid``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from urts_common.coverage_grid import NOT_FREE, SEEN, UNSEEN, seen_fraction

from .occupancy import FREE, OccupancyGrid
from .perception import footprint_ranges

#: (sensor (3,), targets (N, 3)) -> (N,) bool: no obstacle between the sensor and each target.
LinesOfSight = Callable[[np.ndarray, np.ndarray], np.ndarray]


class SeenArea:
    """Which free cells of ``grid`` some footprint has covered."""

    def __init__(self, grid: OccupancyGrid, lines_of_sight: LinesOfSight | None = None):
        self.grid = grid
        self.free = grid.data == FREE
        self._lines_of_sight = lines_of_sight
        rows, cols = np.nonzero(self.free)
        self._rows, self._cols = rows, cols
        self._centres = np.column_stack(
            (
                (cols + 0.5) * grid.resolution + grid.origin[0],
                (rows + 0.5) * grid.resolution + grid.origin[1],
                np.zeros(len(rows)),
            )
        )
        self._unseen = np.ones(len(rows), dtype=bool)  # per free cell, in the order of _centres

    @property
    def fraction(self) -> float:
        """Seen free cells over free cells (0 for a grid with no free cell)."""
        return seen_fraction(self.grid_values())

    def observe(self, sensor: np.ndarray, rotation: np.ndarray, footprint) -> int:
        """Mark the free cells inside ``footprint`` (a sensor at ``sensor`` with body ``rotation``) as seen.

        Returns the number of cells seen for the first time.
        """
        candidates = np.flatnonzero(self._unseen)
        if len(candidates) == 0:
            return 0
        inside = ~np.isnan(footprint_ranges(sensor, rotation, self._centres[candidates], footprint))
        candidates = candidates[inside]
        if len(candidates) and self._lines_of_sight is not None:
            candidates = candidates[self._lines_of_sight(sensor, self._centres[candidates])]
        self._unseen[candidates] = False
        return int(len(candidates))

    @property
    def seen(self) -> np.ndarray:
        """bool (height, width): the cells seen so far."""
        seen = np.zeros_like(self.free)
        seen[self._rows[~self._unseen], self._cols[~self._unseen]] = True
        return seen

    def grid_values(self) -> np.ndarray:
        """int8 (height, width): ``SEEN``, ``UNSEEN`` or ``NOT_FREE`` per cell, as published on /coverage."""
        values = np.full(self.free.shape, NOT_FREE, dtype=np.int8)
        values[self.free] = UNSEEN
        values[self.seen] = SEEN
        return values


__all__ = ["LinesOfSight", "SeenArea"]
