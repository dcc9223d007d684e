"""UAV flying reference (Section III.A, Fig. 4): smoothed path -> r[k] = [x, y, z, psi].

The position comes from (sigma'_n) (path_smoothing); phi_r = 0 and theta_r
is left to the controller's reference generator, as the paper says. What the
paper leaves open, decided here:

* Time scaling. The curve is traversed with a speed profile s'(t) under the
  configured maximum speed and acceleration: the speed is capped by
  ``max_speed`` and by the curvature (centripetal acceleration at most
  ``lateral_share`` of ``max_acceleration``), then forward/backward passes
  limit the tangential acceleration to ``tangential_share`` of it, then the
  speed s'(t) is smoothed in time by a moving average of ``smoothing_time``
  (a full convolution: it keeps the path length, cannot raise the speed cap or
  the tangential bound, and makes s'' continuous; near a curvature minimum of
  the speed it can exceed the centripetal share slightly, which the shares'
  headroom absorbs). In heading mode the
  speed is also capped by ``max_yaw_rate`` / curvature. The shares leave room so that the total
  |r''| stays within ``max_acceleration``; the test checks the final
  numbers, not the construction.
* Derivatives are analytic: r' = p_u u', r'' = p_uu u'^2 + p_u u'' with
  u(t) the spline parameter, so r, r' and r'' are consistent exactly (the
  feedback linearization uses r'').
* Yaw: ``heading`` mode takes psi_r from the horizontal tangent (with its
  rate and acceleration from the curve), ``fixed`` mode holds ``fixed_yaw``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .path_smoothing import SmoothPath, smooth_path


@dataclass(frozen=True)
class FlightParams:
    max_speed: float = 2.0  # m/s
    max_acceleration: float = 1.5  # m/s^2, bound on |r''|
    tangential_share: float = 0.6
    lateral_share: float = 0.6
    max_yaw_rate: float = 1.0  # rad/s, caps the speed where the path turns tightly
    smoothing_time: float = 0.5  # s, window of the speed-profile smoothing
    dt: float = 0.02  # reference sample time (s)
    density: int = 10  # interpolation density D
    yaw_mode: str = "heading"  # or "fixed"
    fixed_yaw: float = 0.0


@dataclass(frozen=True)
class FlightReference:
    """r[k] at t[k]: position, velocity, acceleration (K, 3) and yaw with its rates (K,)."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    yaw: np.ndarray
    yaw_rate: np.ndarray
    yaw_acceleration: np.ndarray

    @property
    def r(self) -> np.ndarray:
        """r[k] = [x_r, y_r, z_r, psi_r] (K, 4), the paper's reference."""
        return np.column_stack([self.position, self.yaw])


#: Most points of the speed profile's arc-length grid (a 500 m route at its 5 mm spacing; longer ones coarser).
_PROFILE_POINTS_MAX = 100_001
#: Most samples of the fine time grid on which the speed is smoothed (200 s of flight at dt / 20; longer coarser).
_FINE_SAMPLES_MAX = 200_000


def _speed_profile(path: SmoothPath, params: FlightParams, ds: float):
    """Arc-length grid and the speed s' on it (see module doc)."""
    s = np.linspace(0.0, path.length, min(max(3, int(np.ceil(path.length / ds)) + 1), _PROFILE_POINTS_MAX))
    u = path.u_at(s)
    d1 = path.spline.derivative(1)(u)
    d2 = path.spline.derivative(2)(u)
    speed_u = np.linalg.norm(d1, axis=1)
    curvature = np.linalg.norm(np.cross(d1, d2), axis=1) / np.maximum(speed_u, 1e-12) ** 3
    a_lat = params.lateral_share * params.max_acceleration
    a_tan = params.tangential_share * params.max_acceleration
    k = np.maximum(curvature, 1e-9)
    v = np.minimum.reduce([np.full_like(s, params.max_speed), np.sqrt(a_lat / k), params.max_yaw_rate / k])
    v[0] = v[-1] = 0.0
    # Forward/backward passes, |d(v^2)/ds| <= 2 a_tan: w_i = min(w_i, w_{i-1} + 2 a_tan (s_i - s_{i-1})) unrolled
    # is min over j <= i of w_j + 2 a_tan (s_i - s_j), a running minimum (and the mirror image backward).
    slope = 2 * a_tan * s
    w = np.minimum.accumulate(v**2 - slope) + slope
    w = np.minimum.accumulate((w + slope)[::-1])[::-1] - slope
    return s, np.sqrt(np.maximum(w, 0.0))


def plan_flight(path_points, params: FlightParams = FlightParams(), start_yaw: float | None = None) -> FlightReference:
    """Flying reference along ``path_points`` (N, 3), from hover to hover."""
    pts = np.asarray(path_points, float)
    path = path_points if isinstance(path_points, SmoothPath) else smooth_path(pts, params.density)
    if path.spline is None or path.length < 1e-6:
        p = path.control[0]
        yaw0 = params.fixed_yaw if start_yaw is None else start_yaw
        z = np.zeros((1, 3))
        return FlightReference(np.zeros(1), p[None].copy(), z, z.copy(), np.array([yaw0]), np.zeros(1), np.zeros(1))
    s_grid, v_grid = _speed_profile(path, params, ds=min(0.005, path.length / 200))
    # Time law of the raw profile on a fine grid, dt_cell = ds / mean speed.
    v_mid = 0.5 * (v_grid[1:] + v_grid[:-1])
    t_grid = np.concatenate([[0.0], np.cumsum(np.diff(s_grid) / np.maximum(v_mid, 1e-3))])
    fine = max(params.dt / 20.0, t_grid[-1] / _FINE_SAMPLES_MAX)
    v_t = np.interp(np.interp(np.arange(0.0, t_grid[-1], fine), t_grid, s_grid), s_grid, v_grid)
    # Moving average of s'(t) with zero padding (a full convolution): it keeps
    # the area (the path length) exactly, cannot exceed the speed cap or the
    # slope bound, and turns the piecewise-linear profile C1 (continuous s'').
    width = max(1, int(round(params.smoothing_time / fine)))
    v_t = np.convolve(v_t, np.full(width, 1.0 / width), mode="full")
    s_t = np.concatenate([[0.0], np.cumsum(0.5 * (v_t[1:] + v_t[:-1]) * fine)])
    s_t *= path.length / s_t[-1]  # trapezoid rounding only (relative 1e-6)
    a_t = np.gradient(v_t, fine)
    t_f = np.arange(len(s_t)) * fine
    t = np.arange(0.0, t_f[-1] + 1e-9, params.dt)
    s = np.interp(t, t_f, s_t)
    sd = np.interp(t, t_f, v_t)
    sdd = np.interp(t, t_f, a_t)
    u = path.u_at(s)
    p0, p1, p2, p3 = (path.spline.derivative(n)(u) if n else path.spline(u) for n in range(4))
    speed_u = np.linalg.norm(p1, axis=1)
    ud = sd / speed_u
    udd = (sdd - np.sum(p1 * p2, axis=1) / speed_u * ud**2) / speed_u
    vel = p1 * ud[:, None]
    acc = p2 * (ud**2)[:, None] + p1 * udd[:, None]
    if params.yaw_mode == "fixed":
        yaw = np.full(len(t), params.fixed_yaw)
        yaw_rate = np.zeros(len(t))
        yaw_acc = np.zeros(len(t))
    elif params.yaw_mode == "heading":
        hx, hy = p1[:, 0], p1[:, 1]
        h2 = np.maximum(hx**2 + hy**2, 1e-12)
        yaw = np.unwrap(np.arctan2(hy, hx))
        cross = hx * p2[:, 1] - hy * p2[:, 0]
        dyaw_du = cross / h2
        d2yaw_du2 = (hx * p3[:, 1] - hy * p3[:, 0]) / h2 - cross * 2.0 * (hx * p2[:, 0] + hy * p2[:, 1]) / h2**2
        yaw_rate = dyaw_du * ud
        yaw_acc = d2yaw_du2 * ud**2 + dyaw_du * udd
    else:
        raise ValueError(f"yaw_mode must be 'heading' or 'fixed', got {params.yaw_mode!r}")
    return FlightReference(t, p0, vel, acc, yaw, yaw_rate, yaw_acc)


def lawnmower(width: float, height: float, lanes: int, altitude: float, origin=(0.0, 0.0)) -> np.ndarray:
    """Boustrophedon coverage waypoints: 2 per lane (``lanes`` = 8 gives 16 waypoints)."""
    ox, oy = origin
    pts = []
    for i in range(lanes):
        y = oy + height * i / max(lanes - 1, 1)
        xs = (ox, ox + width) if i % 2 == 0 else (ox + width, ox)
        pts += [(xs[0], y, altitude), (xs[1], y, altitude)]
    return np.array(pts)


def turn_in_place(position, yaw0: float, turn: float, params: FlightParams = FlightParams()) -> FlightReference:
    """Look-around (Fig. 2): hold ``position`` and turn the yaw by ``turn`` rad, from rest to rest.

    psi_r(t) = psi_0 + turn s(t / T) with the quintic s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5:
    rate and acceleration are zero at both ends (no jump when the turn starts or
    stops), the peak rate 1.875 |turn| / T is ``max_yaw_rate``, and the
    derivatives are analytic (the feedback linearization uses psi_r'').
    """
    p = np.asarray(position, float).reshape(3)
    duration = 1.875 * abs(turn) / params.max_yaw_rate
    t = np.arange(0.0, duration + 0.5 * params.dt, params.dt) if duration > 0 else np.zeros(1)
    tau = np.clip(t / duration, 0.0, 1.0) if duration > 0 else np.ones(1)
    scale = 1.0 / duration if duration > 0 else 0.0
    yaw = yaw0 + turn * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)
    yaw_rate = turn * scale * (30 * tau**2 - 60 * tau**3 + 30 * tau**4)
    yaw_acc = turn * scale**2 * (60 * tau - 180 * tau**2 + 120 * tau**3)
    z = np.zeros((len(t), 3))
    return FlightReference(t, np.tile(p, (len(t), 1)), z, z.copy(), yaw, yaw_rate, yaw_acc)
