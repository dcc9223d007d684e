"""Polyline helpers for paths sigma_n (Section II.B, eq. (1)): length, resampling, headings."""

from __future__ import annotations

import numpy as np


def path_length(points) -> float:
    points = np.asarray(points, dtype=float)
    if len(points) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(points[:, :2], axis=0), axis=1).sum())


def arc_lengths(points) -> np.ndarray:
    """Cumulative arc length at each vertex, starting at 0."""
    points = np.asarray(points, dtype=float)
    steps = np.linalg.norm(np.diff(points[:, :2], axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def resample(points, step: float) -> np.ndarray:
    """Points every ``step`` metres of arc length, first and last vertex kept exactly.

    Every original vertex is on the polyline, so the resampled path stays on
    the same (validated) segments.
    """
    if step <= 0:
        raise ValueError(f"step must be positive, got {step}")
    points = np.asarray(points, dtype=float)[:, :2]
    if len(points) < 2:
        return points.copy()
    s = arc_lengths(points)
    if s[-1] == 0.0:
        return points[:1].copy()
    n = int(np.ceil(s[-1] / step))
    samples = np.linspace(0.0, s[-1], n + 1)
    return np.stack([np.interp(samples, s, points[:, 0]), np.interp(samples, s, points[:, 1])], axis=1)


def with_headings(points, final_yaw=None) -> np.ndarray:
    """(N, 2) -> (N, 3) poses whose yaw points along the path; the last takes ``final_yaw`` if given."""
    points = np.asarray(points, dtype=float)[:, :2]
    yaw = np.zeros(len(points))
    if len(points) >= 2:
        d = np.diff(points, axis=0)
        yaw[:-1] = np.arctan2(d[:, 1], d[:, 0])
        yaw[-1] = yaw[-2]
    if final_yaw is not None and len(points):
        yaw[-1] = final_yaw
    return np.column_stack([points, yaw])


def point_at_distance(points, distance: float) -> np.ndarray:
    """The point ``distance`` metres along the polyline (clamped to its ends)."""
    points = np.asarray(points, dtype=float)[:, :2]
    if len(points) == 1:
        return points[0].copy()
    s = arc_lengths(points)
    d = float(np.clip(distance, 0.0, s[-1]))
    return np.array([np.interp(d, s, points[:, 0]), np.interp(d, s, points[:, 1])])


def closest_index(points, xy) -> int:
    """Index of the path vertex nearest to ``xy``."""
    points = np.asarray(points, dtype=float)[:, :2]
    return int(np.argmin(np.linalg.norm(points - np.asarray(xy, dtype=float)[:2], axis=1)))
