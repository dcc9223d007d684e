"""The values of the ``/coverage`` grid (nav_msgs/OccupancyGrid, the map's geometry), and its seen fraction.

The sim bridge publishes what its agents' sensors have seen (issue 11:
coverage as area seen); the ground station reads the fraction into
``/mission``. A viewer shows ``NOT_FREE`` as unknown.
"""

from __future__ import annotations

import numpy as np

SEEN = 100  # a free cell inside some footprint so far
UNSEEN = 0  # a free cell no sensor has covered yet
NOT_FREE = -1  # an occupied cell: no area to search


def seen_fraction(values) -> float:
    """Seen free cells over free cells of a coverage grid's values (0 when nothing is free)."""
    values = np.asarray(values)
    free = np.count_nonzero(values != NOT_FREE)
    return float(np.count_nonzero(values == SEEN) / free) if free else 0.0


__all__ = ["SEEN", "UNSEEN", "NOT_FREE", "seen_fraction"]
