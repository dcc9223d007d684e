"""Split the path (sigma_n) of eq. (1) into behaviour segments (beta_n) of eq. (2).

The path planner treats the agent as a point; the behaviour layer decides how
each stretch is covered. A biped walks the straight stretches, turns in place
where the heading changes by more than ``turn_threshold``, climbs where the
path is steeper than ``max_walk_slope`` and stops to look around at the search
waypoints that lie on the path. A UAV (``turn_threshold=None``) flies the whole
path as one segment: it is holonomic and the motion planner smooths corners.

Corners are found on a Douglas-Peucker simplification of the path so that a
sharp turn spread over several densely sampled points still counts as one
turn, while each moving segment keeps the dense points of sigma_n it covers,
with their indices (``start_index``..``end_index``) so beta_n stays aligned
with sigma_n.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from urts_behavior.core.behaviors import Behavior, Category, category_of
from urts_common.frames import wrap_angle
from urts_common.parameters import OFF_AT_OR_BELOW_ZERO, parameter

_SAME_POINT = 1e-6  # m: consecutive plan points closer than this are one point


@dataclass(frozen=True)
class SegmentationConfig:
    #: rad; None: never turn in place (UAV). Up to this heading change the walk turns as it goes (its footstep
    #: plan shortens the steps through a corner, and turns on the spot at a start that faces away): walked through
    #: 90 and 120 deg corners and started 120 and 150 deg off in pybullet (docs/motion.md).
    turn_threshold: float | None = parameter(
        2 * np.pi / 3, "Heading change that needs a turn in place, rad (<= 0: never)", off=OFF_AT_OR_BELOW_ZERO
    )
    #: m; Douglas-Peucker tolerance used to find corners.
    simplify_tolerance: float = parameter(0.05, "Douglas-Peucker tolerance for finding corners, m")
    #: |dz| / horizontal length above which an edge needs climbing; None: never.
    max_walk_slope: float | None = parameter(
        0.15, "Steepest walkable slope |dz|/dxy; steeper is climbing (<= 0: never)", off=OFF_AT_OR_BELOW_ZERO
    )
    #: m; a stop point this close to a path vertex becomes a look-around there.
    stop_tolerance: float = parameter(0.3, "A search waypoint this close to the path is a look-around stop, m")
    #: m; a plan of one stretch no longer than this that leaves more than ``turn_threshold`` off the agent's
    #: heading is walked backward instead of turned for (its target yaw the heading of its last edge + pi: the
    #: motion planner's walk_sequencer.walk_facing); 0: never. Turning round on the spot takes a biped about
    #: 3 s; a 1 m back walk 4 s.
    back_walk_max: float = parameter(
        1.0, "A one-stretch plan at most this long that leaves facing away is walked backward, m (0: never)"
    )


@dataclass(frozen=True)
class Segment:
    """One beta_n: a behaviour and the slice of sigma_n it covers.

    ``points`` is (M, 3) for moving behaviours and empty for actions;
    ``target_yaw`` is the heading to turn to (turning) or to hold (others);
    ``stop_index`` names the stop point a look-around serves.
    """

    behavior: Behavior
    points: np.ndarray
    start_index: int
    end_index: int
    target_yaw: float = 0.0
    stop_index: int | None = None

    def length(self) -> float:
        return float(np.sum(np.linalg.norm(np.diff(self.points, axis=0), axis=1))) if len(self.points) > 1 else 0.0


def length_ahead(points: np.ndarray, position: np.ndarray) -> float:
    """Length of the polyline ``points`` from the point on it nearest to ``position`` to its end.

    The projection is onto the edges, not the vertices, so it grows smoothly
    along a long straight edge (a 20 m survey lane has only its two ends).
    """
    points = np.asarray(points, dtype=float)
    if len(points) < 2:
        return 0.0
    starts, edges = points[:-1], np.diff(points, axis=0)
    edge_lengths = np.linalg.norm(edges, axis=1)
    squared = np.maximum(edge_lengths**2, 1e-18)
    t = np.clip(np.einsum("ij,ij->i", np.asarray(position, dtype=float) - starts, edges) / squared, 0.0, 1.0)
    nearest = starts + t[:, None] * edges
    k = int(np.argmin(np.linalg.norm(nearest - position, axis=1)))
    return float((1.0 - t[k]) * edge_lengths[k] + edge_lengths[k + 1 :].sum())


def douglas_peucker(points: np.ndarray, tolerance: float) -> list[int]:
    """Indices of the vertices kept by the Douglas-Peucker simplification (first and last always)."""
    n = len(points)
    if n <= 2:
        return list(range(n))
    keep = np.zeros(n, dtype=bool)
    keep[0] = keep[-1] = True
    stack = [(0, n - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        chord = points[b] - points[a]
        rel = points[a + 1 : b] - points[a]
        norm = np.linalg.norm(chord)
        if norm < _SAME_POINT:
            dist = np.linalg.norm(rel, axis=1)
        else:
            # distance of each point from the chord line (works in 2D and 3D)
            proj = rel @ chord / norm
            dist = np.sqrt(np.maximum(np.sum(rel * rel, axis=1) - proj * proj, 0.0))
        worst = int(np.argmax(dist))
        if dist[worst] > tolerance:
            k = a + 1 + worst
            keep[k] = True
            stack += [(a, k), (k, b)]
    return [int(i) for i in np.flatnonzero(keep)]


def _end_heading(points) -> float:
    """Heading of the last edge of ``points``: a moving segment's target yaw is the body's heading at its end,
    this plus the facing it is walked at (the motion planner reads the facing back from the two)."""
    return _heading(points[-2], points[-1])


def _heading(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.arctan2(b[1] - a[1], b[0] - a[0]))


def _steep_edges(pts: np.ndarray, max_slope: float | None) -> list[bool]:
    """For each edge, whether |dz| / horizontal length exceeds ``max_slope``."""
    d = np.diff(pts, axis=0)
    if max_slope is None:
        return [False] * len(d)
    return list(np.abs(d[:, 2]) > max_slope * np.linalg.norm(d[:, :2], axis=1))


def segment_plan(
    points,
    *,
    moving: Behavior,
    start_yaw: float | None = None,
    config: SegmentationConfig = SegmentationConfig(),
    stops: Sequence = (),
    look_around: Behavior = Behavior.LOOK_AROUND,
) -> list[Segment]:
    """beta_n for the path ``points`` (N, 3), eq. (2).

    ``moving`` is the behaviour for ordinary stretches (WALKING, RUNNING or
    FLYING); ``start_yaw`` the agent's heading now (a turn in place is
    prepended when the path leaves in a direction more than
    ``turn_threshold`` away); ``stops`` (K, 3) the points to look around at.
    """
    if category_of(moving) != Category.MOVING:
        raise ValueError(f"{moving.name} is not a moving behaviour")
    raw = np.asarray(points, dtype=float).reshape(-1, 3)
    # Indices into sigma_n of the distinct consecutive points.
    if not len(raw):
        return []
    step = np.linalg.norm(np.diff(raw, axis=0), axis=1)
    distinct = [0] + [int(i) + 1 for i in np.flatnonzero(step > _SAME_POINT)]
    pts = raw[distinct]
    stop_at = _match_stops(pts, np.asarray(stops, dtype=float).reshape(-1, 3), config.stop_tolerance)
    if len(pts) == 1:
        return (
            [Segment(look_around, np.zeros((0, 3)), distinct[0], distinct[0], start_yaw or 0.0, stop_at[0])]
            if 0 in stop_at
            else []
        )

    steep = _steep_edges(pts, config.max_walk_slope)
    turning = config.turn_threshold is not None
    slope_changes = {k for k in range(1, len(steep)) if steep[k] != steep[k - 1]}
    # Corners are a property of the ground track, so the simplification is 2D.
    kept = douglas_peucker(pts[:, :2], config.simplify_tolerance) if turning else [0, len(pts) - 1]
    kept = sorted(set(kept) | set(stop_at) | slope_changes)

    position = {k: n for n, k in enumerate(kept)}

    def out_heading(k: int) -> float:
        return _heading(pts[k], pts[kept[position[k] + 1]])

    def in_heading(k: int) -> float:
        return _heading(pts[kept[position[k] - 1]], pts[k])

    corners = set()
    if turning:
        corners = {k for k in kept[1:-1] if abs(wrap_angle(out_heading(k) - in_heading(k))) > config.turn_threshold}
    cuts = sorted({0, len(pts) - 1} | corners | set(stop_at) | slope_changes)

    segments: list[Segment] = []
    yaw = start_yaw if start_yaw is not None else out_heading(0)
    if turning and len(cuts) == 2 and not stop_at and not steep[0] and moving == Behavior.WALKING:
        back = Segment(moving, pts.copy(), distinct[0], distinct[-1], float(wrap_angle(_end_heading(pts) + np.pi)))
        if abs(wrap_angle(out_heading(0) - yaw)) > config.turn_threshold and back.length() <= config.back_walk_max:
            return [back]
    for a, b in zip(cuts[:-1], cuts[1:]):
        if a in stop_at:
            segments.append(Segment(look_around, np.zeros((0, 3)), distinct[a], distinct[a], yaw, stop_at[a]))
        leave = out_heading(a)
        if turning and (a in corners or (a == 0 and abs(wrap_angle(leave - yaw)) > config.turn_threshold)):
            segments.append(Segment(Behavior.TURNING, np.zeros((0, 3)), distinct[a], distinct[a], leave))
        behavior = Behavior.CLIMBING if steep[a] else moving
        segments.append(
            Segment(behavior, pts[a : b + 1].copy(), distinct[a], distinct[b], _end_heading(pts[a : b + 1]))
        )
        yaw = in_heading(b)
    last = cuts[-1]
    if last in stop_at:
        segments.append(Segment(look_around, np.zeros((0, 3)), distinct[last], distinct[last], yaw, stop_at[last]))
    return segments


def _match_stops(pts: np.ndarray, stops: np.ndarray, tolerance: float) -> dict:
    """{vertex index: stop index} for each stop within ``tolerance`` of its nearest vertex."""
    matched = {}
    for s, stop in enumerate(stops):
        d = np.linalg.norm(pts - stop, axis=1)
        k = int(np.argmin(d))
        if d[k] <= tolerance and k not in matched:
            matched[k] = s
    return matched
