"""A biped's walk in the lockstep is reproducible (issue 10, "Deterministic motion").

The real sim_bridge (pybullet), the biped's controller (stabilizer and H-infinity outer loop, reference
lockstep) and motion planner, and the team's UAV controller (the sim's lockstep waits for it too), as
processes over DDS. The test plays the behaviour layer: it publishes a walk, a new path mid-walk (a splice)
and a turn, each stamped with the sim time it is decided at (and sent once the clock reaches it), as the
behaviour node stamps its decisions. The
same scenario runs twice, the second time with two CPU hogs beside it (this machine has two cores), so every
process runs at other wall times. Both runs must give the same footholds and the same pelvis pose at the
same sim time within 1 mm.

What this does not cover: the behaviour layer, path planner and task allocator decide outside the lockstep,
so a whole mission is not reproducible yet (docs/STATUS.md).
"""
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

rclpy = pytest.importorskip("rclpy")
from nav_msgs.msg import Odometry, Path  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from support import RosProbe, free_domain_id, start_node, stop_node  # noqa: E402
from urts_common import conversions as cv  # noqa: E402
from urts_common import topics  # noqa: E402
from urts_interfaces.msg import BehaviorState  # noqa: E402

BIPED, UAV = "/team_1/biped_2", "/team_1/uav"
SCENARIO = {
    "name": "biped_determinism", "seed": 5, "duration": 60.0,
    "area": {"size": [8.0, 8.0], "map_resolution": 0.2},
    "control": {"mode": "ftc"},
    "teams": [{"agents": [{"type": "uav", "spawn": [1.0, 6.5, 0.0]}, {"type": "biped", "spawn": [2.0, 2.0, 0.0]}]}],
}
#: (sim s, behaviour, path, target yaw): a walk, a new path 3 s into it (spliced), a turn once it has gone on.
DECISIONS = [(1.2, BehaviorState.WALKING, [[2.0, 2.0], [3.5, 2.0]], 0.0),
             (4.2, BehaviorState.WALKING, [[1.9, 2.0], [3.4, 2.4]], 0.0),
             (6.5, BehaviorState.TURNING, [], 1.5)]
POSE_AT = 9.0  # sim s: the pelvis pose compared
TOLERANCE_M = 1e-3


def run_once(tmp_path, label: str, hogs: int) -> dict:
    scenario = tmp_path / f"{label}.yaml"
    scenario.write_text(yaml.safe_dump(SCENARIO))
    domain = free_domain_id()
    common = {"scenario_file": str(scenario)}
    procs = [start_node("urts_sim_bridge.node", "sim_bridge", domain, "", {**common, "lockstep": True}),
             start_node("urts_control.node", "controller", domain, UAV, common),
             start_node("urts_control.node", "controller", domain, BIPED, {**common, "reference_lockstep": True}),
             start_node("urts_motion.node", "motion_planner", domain, BIPED)]
    hog_procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(hogs)]
    probe = RosProbe(domain, "behaviour_stand_in")
    got = {"footsteps": [], "pose": None, "clock": 0.0}
    try:
        qos = topics.qos_profiles()
        behavior_pub = probe.node.create_publisher(BehaviorState, f"{BIPED}/{topics.BEHAVIOR}", qos["latched"])
        probe.node.create_subscription(Path, f"{BIPED}/{topics.FOOTSTEPS}", got["footsteps"].append, qos["latched"])

        def on_odom(msg):
            got.setdefault("track", {})[round(cv.seconds(msg.header.stamp), 3)] = cv.odometry_to_arrays(msg)[1]
            if abs(cv.seconds(msg.header.stamp) - POSE_AT) < 1e-6:
                got["pose"] = (cv.odometry_to_arrays(msg)[1], cv.odometry_yaw(msg))

        probe.node.create_subscription(Odometry, f"{BIPED}/{topics.ODOM}", on_odom, qos["events"])
        probe.node.create_subscription(Clock, topics.CLOCK, lambda m: got.__setitem__("clock", cv.seconds(m.clock)), 10)
        queue = list(DECISIONS)
        deadline = time.monotonic() + 240.0
        while got["pose"] is None and time.monotonic() < deadline:
            probe.executor.spin_once(timeout_sec=0.01)
            for proc in procs:
                assert proc.poll() is None, f"a node exited: {stop_node(proc)}"
            while queue and got["clock"] >= queue[0][0] - 1e-9:
                stamp, behavior, points, yaw = queue.pop(0)
                msg = BehaviorState(header=cv.make_header(stamp, "map"), behavior=behavior, name=label,
                                    supported=True, segment=cv.make_path(stamp, points), target_yaw=yaw)
                behavior_pub.publish(msg)
        assert got["pose"] is not None, f"{label}: no odometry of {POSE_AT} s in 240 s (clock {got['clock']:.2f} s)"
    finally:
        probe.close()
        for hog in hog_procs:
            hog.kill()
        outputs = [stop_node(p) for p in procs]
    planner_log = outputs[3]
    got["logs"] = outputs
    assert "no longer reproducible" not in planner_log and "Traceback" not in planner_log, planner_log
    got["footholds"] = [cv.path_to_array(m) for m in got["footsteps"]]
    return got


def test_the_same_decisions_give_the_same_walk_however_busy_the_machine(tmp_path):
    quiet = run_once(tmp_path, "quiet", hogs=0)
    busy = run_once(tmp_path, "busy", hogs=2)
    assert len(quiet["footholds"]) == len(busy["footholds"]) >= 3  # one plan per decision, and the stop
    steps = max(float(np.abs(a - b).max()) for a, b in zip(quiet["footholds"], busy["footholds"]))
    pose = float(np.linalg.norm(quiet["pose"][0] - busy["pose"][0]))
    print(f"\nfoothold difference {steps:.2e} m, pelvis difference at {POSE_AT} s {pose:.2e} m, yaw "
          f"{abs(quiet['pose'][1] - busy['pose'][1]):.2e} rad")
    assert steps <= TOLERANCE_M and pose <= TOLERANCE_M
    assert abs(quiet["pose"][1] - busy["pose"][1]) <= 1e-3
    assert min(quiet["pose"][0][2], busy["pose"][0][2]) > 0.25, "the biped fell (standing: 0.29 m)"
