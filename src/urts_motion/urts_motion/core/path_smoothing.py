"""Path post-processing of Fig. 4: linear interpolation, then a spline.

The planner's path (sigma_n) is a polyline with sharp corners. Section III
smooths it "by linear interpolation and spline interpolation", with an
interpolation density D, into (sigma'_n), n in [t1, t1 + D (t2 - t1)].

Decision (the paper does not say which spline): the linearly interpolated
polyline (D points per segment) is the control polygon of a clamped,
uniform B-spline of degree 5. An approximating B-spline, unlike an
interpolating one, cannot overshoot: it stays inside the convex hull of
nearby control points, starts and ends exactly at the path's ends, and
rounds each corner over a few control spacings (segment length / D). Degree
5 makes the curve C4, so the UAV reference's velocity, acceleration and yaw
rate derivatives are continuous.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.interpolate import BSpline

#: Spline degree: quintic so position is C4 (UAV yaw acceleration needs p''').
DEGREE = 5
#: Least rows in the arc-length table used to invert s(u), and its spacing (m).
_ARC_TABLE = 4001
_ARC_SPACING = 5e-4
#: Most rows: 131 m at that spacing (every biped walk, planned over a 10 m horizon); a longer path, a UAV's
#: search route of kilometres, gets a coarser table rather than hundreds of MiB (docs/decisions.md).
_ARC_TABLE_MAX = 2**18


def drop_repeats(points, tol: float = 1e-9) -> np.ndarray:
    """The path without consecutive duplicate points."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    if len(pts) < 2:
        return pts
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > tol])
    return pts[keep]


def linear_interpolation(points, density: int) -> np.ndarray:
    """(sigma_n) with ``density`` - 1 points inserted evenly in each segment.

    N points become D (N - 1) + 1, the length the paper gives (sigma'_n).
    """
    if density < 1:
        raise ValueError(f"interpolation density must be a positive integer, got {density}")
    pts = drop_repeats(points)
    if len(pts) < 2:
        return pts.copy()
    frac = np.arange(density) / density
    segs = pts[:-1, None, :] + frac[None, :, None] * np.diff(pts, axis=0)[:, None, :]
    return np.vstack([segs.reshape(-1, pts.shape[1]), pts[-1:]])


@dataclass(frozen=True)
class SmoothPath:
    """The smoothed path sigma'(u), u in [0, 1], with an arc-length table.

    ``control`` is the linearly interpolated polygon and ``spline`` the
    B-spline over it. ``length`` is the arc length; ``point_at(s)``,
    ``tangent_at(s)`` and ``heading_at(s)`` take arc length s.
    """

    control: np.ndarray
    spline: BSpline | None
    u_table: np.ndarray
    s_table: np.ndarray

    @property
    def length(self) -> float:
        return float(self.s_table[-1])

    @property
    def dim(self) -> int:
        return self.control.shape[1]

    def u_at(self, s):
        return np.interp(s, self.s_table, self.u_table)

    def point_at(self, s) -> np.ndarray:
        if self.spline is None:
            return np.broadcast_to(self.control[0], np.shape(s) + (self.dim,)).copy()
        return self.spline(self.u_at(s))

    def tangent_at(self, s) -> np.ndarray:
        """Unit tangent; for a zero-length path, +x."""
        if self.spline is None:
            t = np.zeros(np.shape(s) + (self.dim,))
            t[..., 0] = 1.0
            return t
        d = self._derivative(self.u_at(s))
        return d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)

    @cached_property
    def _derivative(self) -> BSpline:
        """d sigma'/du, built once (footstep planning asks for tangents hundreds of times)."""
        return self.spline.derivative(1)

    def heading_at(self, s) -> np.ndarray:
        """Yaw (wrapped to (-pi, pi]) of the horizontal tangent: the forward direction."""
        t = self.tangent_at(s)
        return np.arctan2(t[..., 1], t[..., 0])

    def sigma_prime(self) -> np.ndarray:
        """(sigma'_n): the smoothed path sampled at the control points' parameters."""
        if self.spline is None:
            return self.control.copy()
        n = len(self.control)
        return self.spline(np.linspace(0.0, 1.0, n))

    def project(self, point) -> float:
        """Arc length of the sample of the path nearest to ``point`` (xy)."""
        if self.spline is None:
            return 0.0
        s = np.linspace(0.0, self.length, max(2, int(self.length / 0.005) + 1))
        d = np.linalg.norm(self.point_at(s)[:, :2] - np.asarray(point, float)[:2], axis=1)
        return float(s[int(np.argmin(d))])


def smooth_path(points, density: int = 10, degree: int = DEGREE) -> SmoothPath:
    """Fig. 4 post-processing: (sigma_n) -> sigma'(u) (see module doc).

    ``points`` is (N, 2) or (N, 3). A path of one point (or all repeats)
    gives a zero-length SmoothPath.
    """
    control = linear_interpolation(points, density)
    if len(control) < 2:
        return SmoothPath(control, None, np.array([0.0, 1.0]), np.array([0.0, 0.0]))
    k = min(degree, len(control) - 1)
    n = len(control)
    inner = np.linspace(0.0, 1.0, n - k + 1)
    knots = np.concatenate([np.zeros(k), inner, np.ones(k)])
    spline = BSpline(knots, control, k)
    polygon_length = float(np.linalg.norm(np.diff(control, axis=0), axis=1).sum())
    u = np.linspace(0.0, 1.0, min(max(_ARC_TABLE, int(polygon_length / _ARC_SPACING) + 1), _ARC_TABLE_MAX))
    pts = spline(u)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    return SmoothPath(control, spline, u, s)
