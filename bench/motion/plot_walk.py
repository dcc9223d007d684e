"""Figures of a planned walk and of the same walk closed-loop in pybullet.

    .venv/bin/python bench/motion/plot_walk.py [--out docs/img/motion] [--no-sim]

Writes
  walk_plan_L.png             footholds (sole rectangles), ZMP reference, CoM,
                              double-support polygons, and x/y over time (L path)
  walk_pybullet_straight.png  the 3 m straight walk in pybullet: measured ZMP
  walk_pybullet_L.png         vs the support polygon, its margin, base height
                              and tilt over time (joint PD of the test harness)

Everything comes from the same code the tests run (urts_motion.core.walking,
test/walking_sim.py); nothing is read from files.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
for pkg in ("urts_common", "urts_motion"):
    sys.path.insert(0, str(ROOT / "src" / pkg))
sys.path.insert(0, str(ROOT / "src" / "urts_motion" / "test"))

from urts_motion.core.footsteps import sole_corners  # noqa: E402
from urts_motion.core.gait import DOUBLE  # noqa: E402
from urts_motion.core.walking import WalkingModel, plan_walk  # noqa: E402

PATHS = {"straight": [[0.0, 0.0], [3.0, 0.0]], "L": [[0.0, 0.0], [1.5, 0.0], [1.5, 1.5]]}
#: Where the zoomed top views look: mid-walk on the straight, the corner of the L.
ZOOM_AT = {"straight": [1.5, 0.0], "L": [1.5, 0.0]}
SIDE_COLOUR = {"left": "tab:blue", "right": "tab:red"}
#: The base-height threshold of test_walking_pybullet.py.
MIN_BASE_HEIGHT = 0.25


def _draw_soles(ax, footholds, robot, alpha=0.25):
    for foot in footholds:
        ax.add_patch(
            Polygon(
                sole_corners(foot, robot),
                closed=True,
                facecolor=SIDE_COLOUR[foot.side],
                edgecolor=SIDE_COLOUR[foot.side],
                alpha=alpha,
                lw=0.8,
            )
        )


def _turn(a, b, c):
    """z of (b - a) x (c - a): > 0 for a left turn."""
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])


def _hull(points):
    """Counter-clockwise convex hull of 2D points (monotone chain)."""
    pts = sorted(map(tuple, points))

    def half(seq):
        out = []
        for p in seq:
            while len(out) >= 2 and _turn(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out

    return np.array(half(pts)[:-1] + half(list(reversed(pts)))[:-1])


def _phase_spans(t, mask):
    """(start, end) times of the runs where ``mask`` is True."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    return [(t[a], t[min(b, len(t)) - 1]) for a, b in zip(edges[::2], edges[1::2])]


def plot_plan(model, pattern, out: Path):
    robot = model.robot
    fig = plt.figure(figsize=(12, 9))
    grid = fig.add_gridspec(2, 2, height_ratios=[1.5, 1.0])
    path = pattern.path.point_at(np.linspace(0.0, pattern.path.length, 400))
    err = np.linalg.norm(pattern.zmp_cart_table - pattern.zmp_ref, axis=1)
    corner = pattern.path.point_at(pattern.path.project(ZOOM_AT["L"]))[:2]
    for col, zoom in enumerate((None, 0.3)):
        ax = fig.add_subplot(grid[0, col])
        _draw_soles(ax, pattern.footholds, robot)
        for step in pattern.timeline.steps:  # double-support polygons: hull of both soles
            hull = _hull(np.vstack([sole_corners(step.stance, robot), sole_corners(step.swing_from, robot)]))
            ax.add_patch(Polygon(hull, closed=True, fill=False, edgecolor="0.45", lw=0.6, ls=":"))
        ax.plot(path[:, 0], path[:, 1], color="0.6", lw=1.0, ls="--", label="smoothed path sigma'")
        ax.plot(pattern.zmp_ref[:, 0], pattern.zmp_ref[:, 1], color="k", lw=1.2, label="ZMP reference")
        ax.plot(
            pattern.zmp_cart_table[:, 0],
            pattern.zmp_cart_table[:, 1],
            color="tab:orange",
            lw=0.8,
            label="cart-table ZMP of the LIPM CoM",
        )
        ax.plot(pattern.com[:, 0], pattern.com[:, 1], color="tab:green", lw=1.6, label="CoM (3D-LIPM preview)")
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        if zoom is None:
            ax.set_title(f"Planned walk, L path: {len(pattern.timeline.steps)} steps, {pattern.duration:.1f} s")
        else:
            ax.set_xlim(corner[0] - zoom, corner[0] + zoom)
            ax.set_ylim(corner[1] - zoom, corner[1] + zoom)
            ax.set_title(f"the 90 deg turn; cart-table ZMP vs reference RMS {np.sqrt(np.mean(err**2)) * 1e3:.1f} mm")
            ax.plot([], [], color=SIDE_COLOUR["left"], lw=6, alpha=0.3, label="left soles")
            ax.plot([], [], color=SIDE_COLOUR["right"], lw=6, alpha=0.3, label="right soles")
            ax.plot([], [], color="0.45", lw=0.8, ls=":", label="double-support polygons")
            ax.legend(loc="upper left", fontsize=7, framealpha=0.9)
    ss = pattern.gait.support != DOUBLE
    for col, axis in enumerate("xy"):
        a = fig.add_subplot(grid[1, col])
        for t0, t1 in _phase_spans(pattern.t, ss):
            a.axvspan(t0, t1, color="0.9", lw=0)
        a.plot(pattern.t, pattern.zmp_ref[:, col], color="k", lw=1.0, label="ZMP reference")
        a.plot(pattern.t, pattern.zmp_cart_table[:, col], color="tab:orange", lw=0.8, label="cart-table ZMP")
        a.plot(pattern.t, pattern.com[:, col], color="tab:green", lw=1.4, label="CoM")
        a.set_xlabel("t (s)  (grey: single support)")
        a.set_ylabel(f"{axis} (m)")
        if col == 0:
            a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def plot_sim(model, pattern, rec, name: str, zoom_at, out: Path):
    robot = model.robot
    ss = rec.single_support
    fig = plt.figure(figsize=(12, 10))
    grid = fig.add_gridspec(4, 2, height_ratios=[1.5, 0.7, 0.7, 0.7])
    inside = rec.zmp_inside & ss
    outside = ~rec.zmp_inside & ss
    steps = pattern.timeline.steps
    speed = pattern.path.length / (steps[-1].t_land - steps[0].t_start)
    centre = pattern.path.point_at(pattern.path.project(zoom_at))[:2]
    for col, zoom in enumerate((None, 0.25)):
        ax = fig.add_subplot(grid[0, col])
        _draw_soles(ax, pattern.footholds, robot, alpha=0.2)
        ax.plot(rec.zmp[ss, 0], rec.zmp[ss, 1], ".", ms=1.0, color="k", label="measured ZMP, single support")
        ax.plot(rec.zmp[~ss, 0], rec.zmp[~ss, 1], ".", ms=0.6, color="0.6", label="measured ZMP, double support")
        if outside.any():
            ax.plot(rec.zmp[outside, 0], rec.zmp[outside, 1], "x", ms=4, color="m", label="outside the support polygon")
        ax.plot(rec.base[:, 0], rec.base[:, 1], color="tab:green", lw=1.2, label="base (pelvis)")
        ax.plot(pattern.zmp_ref[:, 0], pattern.zmp_ref[:, 1], color="tab:orange", lw=0.7, label="ZMP reference")
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        if zoom is None:
            span = np.ptp(rec.base[:, :2], axis=0)
            stretched = span[0] > 4 * span[1] + 0.3 or span[1] > 4 * span[0] + 0.3
            if stretched:  # a straight walk at equal scale would be a thin line
                ax.set_aspect("auto")
            ax.set_title(
                f"pybullet, {name} path (harness joint PD, 1 kHz): fell={rec.fell}, {speed:.3f} m/s"
                + (" (y not to scale)" if stretched else ""),
                fontsize=10,
            )
        else:
            ax.set_xlim(centre[0] - zoom, centre[0] + zoom)
            ax.set_ylim(centre[1] - 0.6 * zoom, centre[1] + 0.6 * zoom)
            ax.set_title(
                f"ZMP inside the support polygon in {100 * inside.sum() / max(ss.sum(), 1):.2f} % "
                f"of {ss.sum()} single-support samples",
                fontsize=10,
            )
            ax.legend(loc="upper left", fontsize=7, markerscale=6, framealpha=0.9)
    spans = _phase_spans(rec.t, ss)
    panels = [
        (np.where(ss, rec.zmp_margin, np.nan) * 1e3, "ZMP margin (mm)", 0.0, "inside the support polygon > 0"),
        (rec.base[:, 2], "base height (m)", MIN_BASE_HEIGHT, f"test threshold {MIN_BASE_HEIGHT} m"),
        (np.degrees(rec.tilt), "base tilt (deg)", None, None),
    ]
    for i, (y, label, line, line_label) in enumerate(panels, start=1):
        a = fig.add_subplot(grid[i, :])
        for t0, t1 in spans:
            a.axvspan(t0, t1, color="0.92", lw=0)
        a.plot(rec.t, y, color="k", lw=0.8)
        if line is not None:
            a.axhline(line, color="tab:red", lw=0.8, ls="--", label=line_label)
            a.legend(fontsize=7, loc="lower right")
        a.set_ylabel(label)
        a.set_xlim(rec.t[0], rec.t[-1])
    a.set_xlabel("t (s)  (grey: single support)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(ROOT / "docs" / "img" / "motion"))
    ap.add_argument("--no-sim", action="store_true", help="only the planned-walk figure")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    model = WalkingModel()
    plot_plan(model, plan_walk(model, PATHS["L"]), out / "walk_plan_L.png")
    print(out / "walk_plan_L.png")
    if args.no_sim:
        return
    from walking_sim import simulate_walk

    for name, pts in PATHS.items():
        pattern = plan_walk(model, pts)
        rec = simulate_walk(pattern, physics_hz=1000.0, implicit=True)
        target = out / f"walk_pybullet_{name}.png"
        plot_sim(model, pattern, rec, name, ZOOM_AT[name], target)
        print(target)


if __name__ == "__main__":
    main()
