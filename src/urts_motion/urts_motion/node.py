"""motion_planner: behaviour + odom in, rolling reference window out (one per agent).

Thin rclpy shell over urts_motion.core: the UAV's flying reference
(core.flight) or the biped's walking pattern (core.walking). Every
``publish_period`` it publishes the next ``window`` seconds of the reference
on ``reference`` (UAV: MultiDOFJointTrajectory with r, r', r''; biped:
JointTrajectory with q, q', q'' in BIPED_JOINT_NAMES order), stamped with the
window's first sample time. A new path mid-walk is spliced onto the running
pattern (core.walking.replan_walk) so the reference does not jump. Footholds,
the ZMP reference and the CoM path go out once per plan as nav_msgs/Path for
viewing.
"""
from __future__ import annotations

import numpy as np
import rclpy
from nav_msgs.msg import Odometry, Path
from rclpy.node import Node
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

from urts_common import conversions as cv
from urts_common import topics
from urts_common.robots import BIPED_JOINT_NAMES
from urts_interfaces.msg import BehaviorState
from urts_motion.core.flight import FlightParams, plan_flight
from urts_motion.core.walking import WalkingModel, plan_walk, replan_walk, standing_feet

WALK_BEHAVIORS = (BehaviorState.WALKING, BehaviorState.TURNING)


class MotionPlanner(Node):
    def __init__(self, **node_kwargs):
        super().__init__("motion_planner", **node_kwargs)
        self.declare_parameter("agent_kind", "")  # "uav" | "biped"; default from the namespace
        self.declare_parameter("window", 1.0)  # s of reference per message
        self.declare_parameter("publish_period", 0.1)  # s
        self.declare_parameter("max_speed", FlightParams().max_speed)
        self.declare_parameter("max_acceleration", FlightParams().max_acceleration)
        kind = self.get_parameter("agent_kind").value
        if not kind:
            kind = topics.parse_namespace(self.get_namespace())[2]
        self.kind = kind
        qos = topics.qos_profiles()
        # Latched like its publisher: a motion planner that matches the behaviour layer late (discovery between
        # processes takes seconds under load) still gets the current behaviour instead of never walking.
        self.create_subscription(BehaviorState, topics.BEHAVIOR, self._on_behavior, qos["latched"])
        self.create_subscription(Odometry, topics.ODOM, self._on_odom, qos["sensor"])
        msg_type = MultiDOFJointTrajectory if kind == "uav" else JointTrajectory
        self.reference_pub = self.create_publisher(msg_type, topics.REFERENCE, qos["lockstep"])
        self.view_pubs = {name: self.create_publisher(Path, name, qos["latched"])
                          for name in (topics.FOOTSTEPS, topics.ZMP_REFERENCE, topics.COM_PATH)}
        self.flight_params = FlightParams(max_speed=float(self.get_parameter("max_speed").value),
                                          max_acceleration=float(self.get_parameter("max_acceleration").value))
        self.walking = WalkingModel() if kind == "biped" else None
        self.plan = None  # FlightReference or WalkingPattern, times absolute
        self.plan_t0 = 0.0
        self.odom = None
        self.create_timer(float(self.get_parameter("publish_period").value), self._publish_window)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_odom(self, msg: Odometry):
        self.odom = msg

    def _on_behavior(self, msg: BehaviorState):
        points = cv.path_to_array(msg.segment)
        if not msg.supported or len(points) == 0:
            return
        now = self._now()
        try:
            if self.kind == "uav" and msg.behavior == BehaviorState.FLYING:
                start = cv.odometry_to_arrays(self.odom)[1] if self.odom is not None else points[0]
                self.plan = plan_flight(np.vstack([start, points]), self.flight_params)
                self.plan_t0 = now
            elif self.kind == "biped" and msg.behavior in WALK_BEHAVIORS:
                self._plan_walk(points[:, :2], now)
        except (RuntimeError, ValueError) as exc:
            self.get_logger().error(f"no motion for behaviour {msg.name!r}: {exc}")

    def _plan_walk(self, points: np.ndarray, now: float):
        walking = self.plan is not None and now < self.plan.t[-1]
        if walking:
            self.plan = replan_walk(self.walking, self.plan, points, now)
        else:
            start = None
            if self.odom is not None:
                position = cv.odometry_to_arrays(self.odom)[1]
                start = standing_feet(position[:2], cv.odometry_yaw(self.odom), self.walking.params.footsteps.foot_spacing)
                points = _from_robot(position[:2], points)
            self.plan = plan_walk(self.walking, points, start_feet=start, t0=now)
        self._publish_views(now)

    def _publish_views(self, now: float):
        p = self.plan
        feet = p.footholds
        self.view_pubs[topics.FOOTSTEPS].publish(cv.make_path(now, [f.position for f in feet], [f.yaw for f in feet]))
        every = max(1, int(round(0.05 / p.dt)))
        self.view_pubs[topics.ZMP_REFERENCE].publish(cv.make_path(now, p.zmp_ref[::every]))
        self.view_pubs[topics.COM_PATH].publish(cv.make_path(now, p.com[::every]))

    def _publish_window(self):
        if self.plan is None:
            return
        now = self._now()
        window = float(self.get_parameter("window").value)
        if self.kind == "uav":
            ref = self.plan
            t = ref.t + self.plan_t0
            k0 = int(np.clip(np.searchsorted(t, now), 0, len(t) - 1))
            k1 = min(len(t), k0 + int(np.ceil(window / self.flight_params.dt)) + 1)
            sl = slice(k0, k1)
            self.reference_pub.publish(cv.make_uav_trajectory(
                float(t[k0]), t[sl], ref.position[sl], ref.yaw[sl], ref.velocity[sl], ref.yaw_rate[sl],
                ref.acceleration[sl], ref.yaw_acceleration[sl]))
        else:
            p = self.plan
            sl = p.window(now, window)
            self.reference_pub.publish(cv.make_joint_trajectory(float(p.t[sl][0]), BIPED_JOINT_NAMES, p.t[sl], p.q[sl], p.qd[sl], p.qdd[sl]))


def _from_robot(position: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The walk for a robot at ``position``: the gap to the segment first if it is short of the segment's start.

    A robot already past the start (its odom is newer than the segment) joins the segment where it stands
    (plan_walk starts from the feet's projection on the path). Prepending its position there would make the path
    double back, and a path that doubles back under the feet has no safe first foothold.
    """
    if len(points) > 1 and np.dot(position - points[0], points[1] - points[0]) >= 0.0:
        return points
    return np.vstack([position, points])


def main(args=None):
    rclpy.init(args=args)
    node = MotionPlanner()
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
