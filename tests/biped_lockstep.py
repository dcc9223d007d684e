"""One biped in the lockstep without its decision layer: the test or bench plays the behaviour node.

The real sim_bridge (pybullet), the biped's controller (stabilizer, H-infinity outer loop, reference lockstep)
and motion planner, and the team's UAV controller (the sim's lockstep waits for it too), as processes over
DDS. ``run_biped`` publishes the given decisions, each stamped with its sim time and sent once the odometry
reaches it, as the behaviour node stamps its decisions, and records the footholds and the odometry.
"""

import subprocess
import sys
import time

import yaml
from nav_msgs.msg import Odometry, Path
from support import RosProbe, free_domain_id, start_node, stop_node

from urts_common import conversions as cv
from urts_common import topics
from urts_interfaces.msg import BehaviorState, ContactState

BIPED, UAV = "/team_1/biped_2", "/team_1/uav"


def scenario(size=(8.0, 8.0), spawn=(2.0, 2.0, 0.0), uav_spawn=(1.0, 6.5, 0.0)) -> dict:
    return {
        "name": "one_biped",
        "seed": 5,
        "duration": 600.0,
        "area": {"size": list(size), "map_resolution": 0.2},
        "control": {"mode": "ftc"},
        "teams": [{"agents": [{"type": "uav", "spawn": list(uav_spawn)}, {"type": "biped", "spawn": list(spawn)}]}],
    }


def run_biped(
    workdir,
    label: str,
    world: dict,
    decisions,
    until: float,
    hogs: int = 0,
    timeout: float = 240.0,
    planner_params: dict = None,
) -> dict:
    """Run until the odometry of sim time ``until`` is in. ``decisions``: (stamp, BehaviorState behaviour, path
    points, target yaw). ``hogs`` busy-loop processes run beside it; ``planner_params`` go to the motion planner.
    Returns {"footholds": [(N, 3) per plan],
    "track": {t: (xy, yaw)}, "lift_offs": [sim s of each period a foot is off the ground], "logs": [sim, UAV
    controller, biped controller, motion planner], "clock": the last odometry's sim s}."""
    scenario_file = workdir / f"{label}.yaml"
    scenario_file.write_text(yaml.safe_dump(world))
    domain = free_domain_id()
    common = {"scenario_file": str(scenario_file)}
    # the stand-in first, so that the nodes find it as they come up: its decisions must not reach the motion
    # planner late (that would be reported, and the run would not be reproducible)
    probe = RosProbe(domain, "behaviour_stand_in")
    procs = [
        start_node("urts_sim_bridge.node", "sim_bridge", domain, "", {**common, "lockstep": True}),
        start_node("urts_control.node", "controller", domain, UAV, common),
        start_node("urts_control.node", "controller", domain, BIPED, {**common, "reference_lockstep": True}),
        start_node("urts_motion.node", "motion_planner", domain, BIPED, planner_params),
    ]
    hog_procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(hogs)]
    got = {"footsteps": [], "track": {}, "lift_offs": [], "clock": 0.0}
    try:
        qos = topics.qos_profiles()
        behavior_pub = probe.node.create_publisher(BehaviorState, f"{BIPED}/{topics.BEHAVIOR}", qos["latched"])
        probe.node.create_subscription(Path, f"{BIPED}/{topics.FOOTSTEPS}", got["footsteps"].append, qos["latched"])

        def on_odom(m: Odometry) -> None:
            got["clock"] = cv.seconds(m.header.stamp)  # every period's, where /clock is every few (sim core.cadence)
            got["track"][round(got["clock"], 3)] = (cv.odometry_to_arrays(m)[1], cv.odometry_yaw(m))

        probe.node.create_subscription(Odometry, f"{BIPED}/{topics.ODOM}", on_odom, qos["events"])
        probe.node.create_subscription(
            ContactState,
            f"{BIPED}/{topics.CONTACT}",
            lambda m: (
                None if m.left_contact and m.right_contact else got["lift_offs"].append(cv.seconds(m.header.stamp))
            ),
            qos["events"],
        )
        queue = sorted(decisions, key=lambda d: d[0])
        deadline = time.monotonic() + timeout
        while round(until, 3) not in got["track"] and time.monotonic() < deadline:
            probe.executor.spin_once(timeout_sec=0.01)
            for proc in procs:
                assert proc.poll() is None, f"a node exited: {stop_node(proc)}"
            while queue and got["clock"] >= queue[0][0] - 1e-9:
                stamp, behavior, points, yaw = queue.pop(0)
                behavior_pub.publish(
                    BehaviorState(
                        header=cv.make_header(stamp, "map"),
                        behavior=behavior,
                        name=label,
                        supported=True,
                        segment=cv.make_path(stamp, points),
                        target_yaw=yaw,
                    )
                )
        assert round(until, 3) in got["track"], (
            f"{label}: no odometry of {until} s in {timeout} s (clock {got['clock']:.2f} s)"
        )
    finally:
        probe.close()
        for hog in hog_procs:
            hog.kill()
        got["logs"] = [stop_node(p) for p in procs]
    got["footholds"] = [cv.path_to_array(m) for m in got.pop("footsteps")]
    return got
