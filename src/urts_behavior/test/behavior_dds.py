"""Run nodes as real processes over loopback DDS, with a sim clock and an agent's odom driven by the test."""

import numpy as np
from nav_msgs.msg import Odometry
from support import SimClockProbe, free_domain_id, start_node, stop_node  # noqa: F401  (shared: tests/support.py)

from urts_common import topics
from urts_common.conversions import make_joint_state, make_odometry
from urts_common.frames import quaternion_from_euler
from urts_common.robots import BIPED_JOINT_NAMES


def open_quiet_world(namespace: str, tries: int = 6, listen: float = 1.5, **kwargs) -> "AgentWorld":
    """An AgentWorld on a domain where nobody else is talking (another test run may share it)."""
    for attempt in range(tries):
        world = AgentWorld(free_domain_id(attempt), namespace, **kwargs)
        world.spin(listen)
        if [n for n in world.node.get_node_names() if n != world.node.get_name()] == []:
            return world
        world.close()
    raise RuntimeError(f"no quiet ROS domain found in {tries} tries")


class AgentWorld(SimClockProbe):
    """Owns /clock and one agent's odometry (planning and throttled): ``advance`` steps sim time and publishes the
    pose each step."""

    def __init__(self, domain_id: int, namespace: str, position=(0.0, 0.0, 0.3), name="urts_behavior_probe"):
        super().__init__(domain_id, name)
        self.domain_id = domain_id
        self.namespace = namespace
        self.position = np.array(position, dtype=float)
        self.yaw = 0.0
        self.tilt = 0.0
        self.odom_on = True
        self.extra_step = None  # called each step with the sim time (e.g. to stream references)
        qos = topics.qos_profiles()
        # as the sim publishes them: the motion planner's reliable planning odometry and the throttled copy (here
        # both every step), and a biped's joints (its motion planner stands up from them)
        self.planning_odom_pub = self.node.create_publisher(
            Odometry, f"{namespace}/{topics.ODOM_PLANNING}", qos["lockstep"]
        )
        self.throttled_odom_pub = self.node.create_publisher(
            Odometry, f"{namespace}/{topics.ODOM_THROTTLED}", qos["sensor"]
        )
        self.joints_pub = None
        if topics.parse_namespace(namespace)[2] == "biped":
            from sensor_msgs.msg import JointState

            self.joints_pub = self.node.create_publisher(
                JointState, f"{namespace}/{topics.MEASUREMENT}", qos["lockstep"]
            )

    def on_step(self, sim_time: float) -> None:
        if self.odom_on:
            q = quaternion_from_euler(self.tilt, 0.0, self.yaw)
            odom = make_odometry(
                sim_time,
                self.position,
                q,
                np.zeros(3),
                np.zeros(3),
                child_frame_id=topics.base_frame(self.namespace),
            )
            self.planning_odom_pub.publish(odom)
            self.throttled_odom_pub.publish(odom)
        if self.joints_pub is not None:
            self.joints_pub.publish(
                make_joint_state(sim_time, BIPED_JOINT_NAMES, position=np.tile([0.0, 0.0, -0.3, 0.6, -0.3, 0.0], 2))
            )
        if self.extra_step is not None:
            self.extra_step(sim_time)

    def wait_matched(self, publisher, timeout: float = 20.0) -> bool:
        """Spin (sim time running) until ``publisher`` has a subscriber."""
        return self.advance_until(lambda: publisher.get_subscription_count() > 0, timeout) < float("inf")
