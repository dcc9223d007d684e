"""path_planner over real DDS: plan on a task, replan when the map blocks the path, action error codes,
and two bipeds on crossing routes keeping their minimum separation."""

import numpy as np
import pytest
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from planning_dds import SimClockProbe, start_node, stop_node
from planning_maps import densify, true_clearance
from rclpy.action import ActionClient
from support import free_domain_id

from urts_common import topics
from urts_common.conversions import make_occupancy_grid, make_odometry, make_point, make_pose_stamped, path_to_array
from urts_interfaces.action import ComputePathToPose
from urts_interfaces.msg import Task
from urts_planning.core.occupancy import OccupancyGridMap

pytestmark = pytest.mark.system  # processes and DDS: run one at a time (README, Tests)

RADIUS = 0.25
ME = "/team_1/biped_2"
OTHER = "/team_1/biped_3"


def odom(t, xy, velocity=(0.0, 0.0)):
    return make_odometry(t, (xy[0], xy[1], 0.3), (0.0, 0.0, 0.0, 1.0), (velocity[0], velocity[1], 0.0), (0.0, 0.0, 0.0))


class Harness:
    def __init__(self, probe, names):
        qos = topics.qos_profiles()
        self.probe = probe
        self.map_pub = probe.node.create_publisher(OccupancyGrid, topics.MAP, qos["map"])
        self.task_pub = {n: probe.node.create_publisher(Task, f"{n}/task", qos["latched"]) for n in names}
        self.odom_pub = {
            n: probe.node.create_publisher(Odometry, f"{n}/{topics.ODOM_THROTTLED}", qos["sensor"]) for n in names
        }
        self.plans = {n: [] for n in names}
        for n in names:
            probe.node.create_subscription(
                Path, f"{n}/plan", lambda m, n=n: self.plans[n].append(path_to_array(m)), qos["events"]
            )


@pytest.fixture
def domain():
    return free_domain_id()


def test_plan_replan_on_map_change_and_action_errors(domain):
    proc = start_node(
        "urts_planning.path_planner_node",
        "path_planner",
        domain,
        namespace=ME,
        params={"robot_radius": RADIUS, "check_period": 0.25},
    )
    probe = SimClockProbe(domain)
    try:
        h = Harness(probe, [ME])
        data = np.zeros((100, 200), np.int8)
        h.map_pub.publish(make_occupancy_grid(0.0, data, 0.1))
        h.task_pub[ME].publish(Task(id="rescue_1", type=Task.TYPE_RESCUE, goal=make_point((18.0, 5.0, 0.0))))
        tick = lambda t: h.odom_pub[ME].publish(odom(t, (2.0, 5.0)))  # noqa: E731 (standing still)
        assert probe.advance_until(lambda: any(len(p) for p in h.plans[ME]), 20.0, on_step=tick) < 20.0
        first = h.plans[ME][-1]
        assert np.allclose(first[0, :2], (2.0, 5.0), atol=1e-6) and np.allclose(first[-1, :2], (18.0, 5.0))

        # a wall appears across the straight line: the plan goes round it
        data[30:80, 95:105] = 100
        count = len(h.plans[ME])
        h.map_pub.publish(make_occupancy_grid(probe.sim_time, data, 0.1))
        assert probe.advance_until(lambda: len(h.plans[ME]) > count, 10.0, on_step=tick) < 10.0
        second = h.plans[ME][-1]
        grid = OccupancyGridMap(data, 0.1)
        assert len(second) and true_clearance(grid, densify(second)).min() >= RADIUS
        assert np.allclose(second[-1, :2], (18.0, 5.0))

        # the action: a goal inside the wall and an unknown planner, each with its code; a good one succeeds
        client = ActionClient(probe.node, ComputePathToPose, f"{ME}/compute_path")
        assert client.wait_for_server(timeout_sec=10.0)

        def call(goal_xy, planner_id=""):
            goal = ComputePathToPose.Goal(
                goal=make_pose_stamped(0.0, (goal_xy[0], goal_xy[1], 0.0)), planner_id=planner_id
            )
            sent = client.send_goal_async(goal)
            probe.advance_until(sent.done, 10.0, on_step=tick)
            result = sent.result().get_result_async()
            probe.advance_until(result.done, 10.0, on_step=tick)
            return result.result().result

        assert call((10.0, 5.0)).error_code == ComputePathToPose.Result.GOAL_OCCUPIED
        assert call((30.0, 5.0)).error_code == ComputePathToPose.Result.GOAL_OUTSIDE_MAP
        assert call((18.0, 5.0), "Dijkstra").error_code == ComputePathToPose.Result.INVALID_PLANNER
        good = call((18.0, 2.0), "PRM")
        assert good.error_code == ComputePathToPose.Result.NONE and len(good.path.poses) > 10
        assert good.path.header.frame_id == topics.MAP_FRAME
    finally:
        probe.close()
        output = stop_node(proc)
    assert "Traceback" not in output and "leaked" not in output, output


def test_two_bipeds_on_crossing_routes_keep_the_minimum_separation(domain):
    separation, speed = 1.0, 0.5
    procs = [
        start_node(
            "urts_planning.path_planner_node",
            "path_planner",
            domain,
            namespace=name,
            params={
                "other_agents": [ME, OTHER],
                "robot_radius": RADIUS,
                "min_separation": separation,
                "speed": speed,
                "horizon": 6.0,
                "check_period": 0.25,
            },
        )
        for name in (ME, OTHER)
    ]
    # sim time at most as fast as wall time, as in a mission (0.5-0.85x): uncapped, a planner starved of CPU
    # woke to a clock seconds ahead, and the robots met before its replan (closest 0.87 m in a fresh clone)
    probe = SimClockProbe(domain, real_time_factor=1.0)
    try:
        h = Harness(probe, [ME, OTHER])
        h.map_pub.publish(make_occupancy_grid(0.0, np.zeros((120, 120), np.int8), 0.1))
        # ME walks east along y = 6, OTHER north along x = 6: they would meet at (6, 6) at the same time
        start = {ME: np.array([1.0, 6.0]), OTHER: np.array([6.0, 1.0])}
        goal = {ME: (11.0, 6.0, 0.0), OTHER: (6.0, 11.0, 0.0)}
        position = {n: start[n].copy() for n in start}
        velocity = {n: np.zeros(2) for n in start}
        for n in start:
            h.task_pub[n].publish(Task(id=f"go_{n[-1]}", type=Task.TYPE_RESCUE, goal=make_point(goal[n])))
        gaps = []

        def walk(t, dt=0.05):  # a kinematic stand-in for the walking robots: follow the latest plan at `speed`
            if not all(h.plans[n] for n in start):
                for n in start:
                    h.odom_pub[n].publish(odom(t, position[n]))
                return  # nobody moves before both have a plan, so that they really meet
            for n in start:
                plan = h.plans[n][-1] if h.plans[n] else np.zeros((0, 3))
                step = np.zeros(2)
                if len(plan):
                    nearest = int(np.argmin(np.linalg.norm(plan[:, :2] - position[n], axis=1)))
                    ahead = np.vstack([position[n], plan[nearest + 1 :, :2]])
                    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ahead, axis=0), axis=1))])
                    if s[-1] > 1e-6:
                        d = min(speed * dt, s[-1])
                        target = np.array([np.interp(d, s, ahead[:, 0]), np.interp(d, s, ahead[:, 1])])
                        step = target - position[n]
                velocity[n] = step / dt
                position[n] = position[n] + step
                h.odom_pub[n].publish(odom(t, position[n], velocity[n]))
            gaps.append(np.linalg.norm(position[ME] - position[OTHER]))

        arrived = lambda: all(np.linalg.norm(position[n] - goal[n][:2]) < 0.2 for n in start)  # noqa: E731
        took = probe.advance_until(arrived, 80.0, on_step=walk)
        if took >= 80.0:
            logs = "\n".join(stop_node(p) for p in procs)
            raise AssertionError(f"not both arrived: {position}\n{logs}")
        assert min(gaps) >= separation - 0.05, f"closest approach {min(gaps):.2f} m"
        # the route of the one that yielded (larger namespace) is not the straight line
        assert any(np.abs(p[:, 0] - 6.0).max() > 0.3 for p in h.plans[OTHER] if len(p)) or any(
            len(p) and np.linalg.norm(p[-1, :2] - goal[OTHER][:2]) > 0.3 for p in h.plans[OTHER]
        )
    finally:
        probe.close()
        outputs = [stop_node(p) for p in procs]
    for output in outputs:
        assert "Traceback" not in output and "leaked" not in output, output
