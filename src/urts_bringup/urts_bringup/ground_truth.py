"""A run's controllers scored against what the sim knows and they do not: the faults it injected, and where the
UAVs really were (issue 13, item 5).

* ``fault_estimation``: per faulted channel of the scenario, the controller's estimate (``<agent>/fault_estimate``)
  against the injected profile (urts_common.signals) while the fault acts (``ACTING``), from ``SETTLE_S`` after
  its onset.
  Estimated: a UAV's sensor faults on x, y, z (f2_hat, m) and a servo biped's actuator faults (the offset on a
  servo target the FTC's outer loop absorbed, rad; urts_control.core.servo_outer_loop).
* ``true_uav_errors``: the distance from the UAV's ground-truth position (its odometry, which no sensor fault
  touches) to its reference at the same instant, after ``SETTLE_S``. A controller fooled by a position attack
  reports a small tracking error while this one is large.
"""

from __future__ import annotations

import math

import numpy as np

from urts_bringup.run_report import stamp_seconds
from urts_common import conversions as cv
from urts_common import topics
from urts_common.robots import BIPED_JOINT_NAMES, UAV_MEASUREMENT_NAMES
from urts_common.signals import sample

#: UAV measurement channels (scenario sensor faults) -> the controller's sensor-fault estimate channels
ESTIMATED_AS = {"x": "position.x", "y": "position.y", "z": "position.z"}
#: sim s from a fault's onset before its estimate is scored
SETTLE_S = 1.0
#: a fault acts where it is at least this fraction of its largest magnitude (smooth edges have long tails)
ACTING = 0.05


def estimate_channel(fault, channel: int) -> tuple[str, str | None]:
    """(the channel's name, the name of its estimate in FaultEstimate, or None when no controller estimates it)."""
    if fault.agent.endswith("/uav"):
        name = UAV_MEASUREMENT_NAMES[channel] if fault.target == "sensor" else f"command[{channel}]"
        return name, ESTIMATED_AS.get(name) if fault.target == "sensor" else None
    name = BIPED_JOINT_NAMES[channel % 12] + ("" if channel < 12 else ".velocity")
    return name, name if fault.target == "actuator" else None


def estimate_series(fault, estimated: str | None, estimates) -> np.ndarray:
    """(t, the estimate named ``estimated``), (N, 2), from FaultEstimate messages (sensor or actuator, as
    ``fault`` is)."""
    values, names = ("sensor", "sensor_channels") if fault.target == "sensor" else ("actuator", "actuator_channels")
    rows = [
        (stamp_seconds(m), getattr(m, values)[list(getattr(m, names)).index(estimated)])
        for m in estimates
        if estimated in getattr(m, names)
    ]
    return np.array(rows, dtype=float).reshape(-1, 2)


def fault_estimation(scenario, messages) -> list[dict]:
    """One entry per faulted channel: RMS of the truth and of the estimate's error, and the max error, in the
    channel's units, over the samples where the fault acts (see the module docstring); ``estimate`` None where
    nothing estimates the channel."""
    out = []
    for fault in scenario.faults:
        if fault.target not in ("sensor", "actuator"):
            continue
        estimates = messages.get(f"{fault.agent}/{topics.FAULT_ESTIMATE}", [])
        for channel in fault.channels:
            name, estimated = estimate_channel(fault, channel)
            entry = {"agent": fault.agent, "target": fault.target, "channel": name, "estimate": estimated}
            field, names = (
                ("sensor", "sensor_channels") if fault.target == "sensor" else ("actuator", "actuator_channels")
            )
            rows = [
                (stamp_seconds(m), getattr(m, field)[list(getattr(m, names)).index(estimated)])
                for m in estimates
                if estimated in getattr(m, names)
            ]
            if rows:
                t, value = np.array(rows).T
                truth = np.asarray(sample(fault.profile, t), dtype=float)
                acts = (np.abs(truth) >= ACTING * np.abs(truth).max()) & (np.abs(truth) > 0.0)
                onset = t[np.flatnonzero(acts)[0]] if acts.any() else math.inf
                scored = acts & (t >= onset + SETTLE_S)
                error = value[scored] - truth[scored]
                if len(error):
                    entry |= {
                        "rms_truth": _round(np.sqrt(np.mean(truth[scored] ** 2))),
                        "rms_error": _round(np.sqrt(np.mean(error**2))),
                        "max_error": _round(np.max(np.abs(error))),
                        "samples": int(len(error)),
                    }
            out.append(entry)
    return out


def true_uav_errors(namespace: str, messages, after: float) -> np.ndarray:
    """(t, |ground-truth position - reference|) of a UAV, (N, 2), from ``after`` (sim s) on; each odometry is
    compared with the latest reference window that covers its instant."""
    windows = [
        w[:2] for w in cv.readable(cv.uav_trajectory_to_arrays, messages.get(f"{namespace}/{topics.REFERENCE}", []))
    ]
    rows, k = [], 0
    for m in messages.get(f"{namespace}/{topics.ODOM}", []):
        t = stamp_seconds(m)
        while k + 1 < len(windows) and windows[k + 1][0][0] <= t:
            k += 1
        if t < after or not windows or not windows[k][0][0] <= t <= windows[k][0][-1]:
            continue
        times, position = windows[k]
        reference = [np.interp(t, times, position[:, j]) for j in range(3)]
        rows.append((t, float(np.linalg.norm(cv.odometry_to_arrays(m, finite=False)[1] - reference))))
    return np.array(rows).reshape(-1, 2)


def _round(value) -> float:
    return round(float(value), 5)
