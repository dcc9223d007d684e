"""A biped's walk in the lockstep is reproducible (issue 10, "Deterministic motion").

The real sim_bridge (pybullet), the biped's controller (stabilizer and H-infinity outer loop, reference
lockstep) and motion planner, and the team's UAV controller (the sim's lockstep waits for it too), as
processes over DDS. The test plays the behaviour layer: it publishes a walk, a new path mid-walk (a splice)
and a turn, each stamped with the sim time it is decided at (and sent once the clock reaches it), as the
behaviour node stamps its decisions (tests/biped_lockstep.py). The same scenario runs twice, the second
time with two CPU hogs beside it (this machine has two cores), so every process runs at other wall times. Both
runs must give the same footholds and the same pelvis pose at the same sim time: to the bit on one machine, so
to within 1e-9 m. (With a 1 mm tolerance this test passed some runs and failed others while the controller
read a reference sample's time in the last bits differently from one window to the next: docs/decisions.md.)

What this does not cover: the behaviour layer, path planner and task allocator decide outside the lockstep,
so a whole mission is not reproducible yet (docs/STATUS.md).
"""

import numpy as np
import pytest

pytestmark = pytest.mark.system  # processes and DDS: run one at a time (README, Tests)

rclpy = pytest.importorskip("rclpy")
from biped_lockstep import run_biped, scenario  # noqa: E402

from urts_interfaces.msg import BehaviorState  # noqa: E402

#: (sim s, behaviour, path, target yaw): a walk, a new path 3 s into it (spliced), a turn once it has gone on.
DECISIONS = [
    (2.2, BehaviorState.WALKING, [[2.0, 2.0], [3.5, 2.0]], 0.0),
    (5.2, BehaviorState.WALKING, [[1.9, 2.0], [3.4, 2.4]], 0.0),
    (7.5, BehaviorState.TURNING, [], 1.5),
]
POSE_AT = 10.0  # sim s: the pelvis pose compared
TOLERANCE_M = 1e-9


def run_once(tmp_path, label: str, hogs: int) -> dict:
    got = run_biped(tmp_path, label, scenario(), DECISIONS, POSE_AT, hogs=hogs)
    planner_log = got["logs"][3]
    assert "no longer reproducible" not in planner_log and "Traceback" not in planner_log, planner_log
    got["pose"] = got["track"][POSE_AT]
    return got


def test_the_same_decisions_give_the_same_walk_however_busy_the_machine(tmp_path):
    quiet = run_once(tmp_path, "quiet", hogs=0)
    busy = run_once(tmp_path, "busy", hogs=2)
    assert len(quiet["footholds"]) == len(busy["footholds"]) >= 3  # one plan per decision, and the stop
    steps = max(float(np.abs(a - b).max()) for a, b in zip(quiet["footholds"], busy["footholds"]))
    pose = float(np.linalg.norm(quiet["pose"][0] - busy["pose"][0]))
    print(
        f"\nfoothold difference {steps:.2e} m, pelvis difference at {POSE_AT} s {pose:.2e} m, yaw "
        f"{abs(quiet['pose'][1] - busy['pose'][1]):.2e} rad"
    )
    assert steps <= TOLERANCE_M and pose <= TOLERANCE_M
    assert abs(quiet["pose"][1] - busy["pose"][1]) <= 1e-9
    assert min(quiet["pose"][0][2], busy["pose"][0][2]) > 0.25, "the biped fell (standing: 0.29 m)"
    # issue 10, item 3: a walk decided while the robot stands lifts its first foot within 1 s of the decision
    first_step = min(t for t in quiet["lift_offs"] if t > DECISIONS[0][0]) - DECISIONS[0][0]
    print(f"first lift-off {first_step:.2f} s after the decision to walk")
    assert first_step <= 1.0
