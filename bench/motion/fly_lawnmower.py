"""The 16-waypoint lawnmower (10 m x 7 m, 8 lanes, 3 m up) flown in pybullet with the H-infinity controller.

    .venv/bin/python bench/motion/fly_lawnmower.py [--out docs/img/motion]

No ROS: src/urts_motion/test/flight_sim.py closes the loop between
urts_sim_bridge's quadrotor and urts_control's UavTrackingController with
the controller node's UAV design. Two runs: the nominal vehicle, and one 10 %
heavier than the controller's model (the model error of urts_control's
uav_helix spec). Prints the reference's limits and the tracking errors, and
writes uav_lawnmower_pybullet.png (flown path vs reference) to --out.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
for pkg in ("urts_common", "urts_motion", "urts_control", "urts_sim_bridge"):
    sys.path.insert(0, str(ROOT / "src" / pkg))
sys.path.insert(0, str(ROOT / "src" / "urts_motion" / "test"))

from flight_sim import fly, node_design  # noqa: E402

from urts_common.robots import QUADROTOR_PRESETS  # noqa: E402
from urts_motion.core.flight import FlightParams, lawnmower, plan_flight  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(ROOT / "docs" / "img" / "motion"))
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    waypoints = lawnmower(width=10.0, height=7.0, lanes=8, altitude=3.0)
    params = FlightParams()
    reference = plan_flight(waypoints, params)
    acc = np.linalg.norm(reference.acceleration, axis=1)
    jerk = np.linalg.norm(np.diff(reference.acceleration, axis=0), axis=1) / params.dt
    print(
        f"reference: {len(waypoints)} waypoints, {reference.t[-1]:.1f} s, max speed "
        f"{np.linalg.norm(reference.velocity, axis=1).max():.2f} m/s (limit {params.max_speed}), max |r''| "
        f"{acc.max():.2f} m/s^2 (limit {params.max_acceleration}), max jerk {jerk.max():.2f} m/s^3"
    )
    design = node_design()
    nominal = QUADROTOR_PRESETS["default"]
    runs = {}
    for label, plant in (("nominal", nominal), ("plant mass +10 %", replace(nominal, mass=1.1 * nominal.mass))):
        started = time.perf_counter()
        rec = fly(reference, design, plant_params=plant)
        wall = time.perf_counter() - started
        error = rec.position_error
        corner = max(np.linalg.norm(rec.pose[:, :3] - w, axis=1).min() for w in waypoints)
        print(
            f"{label}: diverged={rec.diverged}, flown {rec.t[-1]:.1f} s in {wall:.1f} s wall; position error RMS "
            f"{rec.rms(error) * 100:.2f} cm, max {error.max() * 100:.2f} cm, final {error[-1] * 100:.2f} cm; "
            f"altitude error max {np.abs(rec.pose[:, 2] - rec.reference[:, 2]).max() * 100:.2f} cm; yaw error "
            f"max {np.degrees(rec.yaw_error.max()):.2f} deg; max tilt {np.degrees(np.abs(rec.pose[:, 3:5]).max()):.1f} "
            f"deg; farthest waypoint from the flown path {corner:.2f} m; saturated "
            f"{100 * rec.saturated.mean():.1f} % of periods; controller step median "
            f"{np.median(rec.step_time) * 1e3:.2f} ms"
        )
        runs[label] = rec

    fig = plt.figure(figsize=(12, 9))
    grid = fig.add_gridspec(3, 2, width_ratios=[1.3, 1.0])
    top = fig.add_subplot(grid[:, 0])
    top.plot(
        reference.position[:, 0], reference.position[:, 1], color="tab:orange", lw=2.5, alpha=0.6, label="reference r"
    )
    for (label, rec), colour in zip(runs.items(), ("k", "tab:blue")):
        top.plot(rec.pose[:, 0], rec.pose[:, 1], color=colour, lw=0.8, label=f"flown, {label}")
    top.plot(waypoints[:, 0], waypoints[:, 1], "o", ms=4, mfc="none", color="tab:red", label="waypoints")
    top.set_aspect("equal")
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.set_title("16-waypoint lawnmower at 3 m, pybullet + H-infinity controller")
    top.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2)
    a = fig.add_subplot(grid[0, 1])
    for (label, rec), colour in zip(runs.items(), ("k", "tab:blue")):
        a.plot(rec.t, rec.position_error * 100, color=colour, lw=0.8, label=label)
    a.set_ylabel("|X - X_r| (cm)")
    a.legend(fontsize=8)
    a = fig.add_subplot(grid[1, 1])
    for (label, rec), colour in zip(runs.items(), ("k", "tab:blue")):
        a.plot(rec.t, (rec.pose[:, 2] - rec.reference[:, 2]) * 100, color=colour, lw=0.8, label=label)
    a.set_ylabel("z - z_r (cm)")
    a = fig.add_subplot(grid[2, 1])
    a.plot(reference.t, acc, color="tab:orange", lw=1.0, label="|r''|")
    a.plot(reference.t, np.linalg.norm(reference.velocity, axis=1), color="tab:green", lw=1.0, label="|r'| (m/s)")
    a.axhline(params.max_acceleration, color="tab:red", ls="--", lw=0.8, label="acceleration limit")
    a.set_ylabel("reference")
    a.set_xlabel("t (s)")
    a.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    target = out / "uav_lawnmower_pybullet.png"
    fig.savefig(target, dpi=110)
    print(target)


if __name__ == "__main__":
    main()
