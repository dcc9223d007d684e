"""motion_planner: behaviour + odom in, rolling reference window out (one per agent).

Thin rclpy shell over urts_motion.core: the UAV's flying reference
(core.flight) or the biped's walking pattern (core.walking), sequenced by
core.walk_sequencer. It publishes windows of the reference on ``reference``
(UAV: MultiDOFJointTrajectory with r, r', r''; biped: JointTrajectory with q,
q', q'' in BIPED_JOINT_NAMES order), stamped with the window's first sample
time:

* UAV: every ``publish_period`` the next ``window`` seconds (sim time).
* Biped: as the odometry of each period comes in, a window that is final
  (core.walk_sequencer): with the controller's ``reference_lockstep`` the sim
  never passes a reference that is still being planned, and a run depends on
  the decisions' stamps, not on how long planning took. The first window is a
  stand-up from the first measured joints.

Footholds, the ZMP reference and the CoM path go out once per plan as
nav_msgs/Path for viewing.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

from urts_common import conversions as cv
from urts_common import topics
from urts_common.frames import nearest_branch
from urts_common.node_main import run_node
from urts_common.parameters import declare_dataclass
from urts_common.robots import BIPED_JOINT_NAMES
from urts_interfaces.msg import BehaviorState
from urts_motion.core.flight import FlightParams, plan_flight, turn_in_place
from urts_motion.core.walk_sequencer import TURN, WALK, Decision, SequencerParams, WalkSequencer
from urts_motion.core.walking import WalkingModel

#: UAV behaviours that move straight up or down at the current heading.
VERTICAL_BEHAVIORS = (BehaviorState.TAKE_OFF, BehaviorState.LANDING)
#: UAV reference ahead of "now" per message. The UAV's motion planner is not in the lockstep: when planning
#: keeps its executor busy (a long flight takes about 0.3 s wall to plan, more under load) the sim and the
#: controller run on, and a window shorter than that lag runs dry and stops the UAV abruptly (seen: a UAV at
#: 2 m/s crashed). A UAV window is small (20 ms samples, 4 DOF).
UAV_WINDOW_S = 4.0
#: Biped behaviours that get a walking pattern, and as what.
BIPED_DECISIONS = {BehaviorState.WALKING: WALK, BehaviorState.TURNING: TURN}
#: A look-around turns once all the way round.
LOOK_AROUND_TURN = 2.0 * np.pi


class MotionPlanner(Node):
    def __init__(self, **node_kwargs):
        super().__init__("motion_planner", **node_kwargs)
        self.declare_parameter("agent_kind", "", ParameterDescriptor(description="uav | biped; empty: from the namespace"))
        kind = self.get_parameter("agent_kind").value or topics.parse_namespace(self.get_namespace())[2]
        self.kind = kind
        if kind == "uav":
            defaults = FlightParams()
            for name, default, text in (
                ("window", UAV_WINDOW_S, "Seconds of reference per published message (a rolling window)"),
                ("publish_period", 0.1, "Period of the reference window, sim s"),
                ("max_speed", defaults.max_speed, "Flight speed limit, m/s"),
                ("max_acceleration", defaults.max_acceleration, "Bound on |r''|, m/s^2"),
                ("max_yaw_rate", defaults.max_yaw_rate, "Yaw-rate limit (heading mode, look-around), rad/s"),
                ("yaw_mode", "fixed", "Yaw while flying: fixed (hold the heading at the segment start: a downward "
                                      "camera does not need to face the way) | heading (face the path tangent)"),
            ):
                self.declare_parameter(name, default, ParameterDescriptor(description=text))
        qos = topics.qos_profiles()
        # Latched like its publisher: a motion planner that matches the behaviour layer late (discovery between
        # processes takes seconds under load) still gets the current behaviour instead of never walking.
        self.create_subscription(BehaviorState, topics.BEHAVIOR, self._on_behavior, qos["decisions"])
        msg_type = MultiDOFJointTrajectory if kind == "uav" else JointTrajectory
        self.reference_pub = self.create_publisher(msg_type, topics.REFERENCE, qos["lockstep"])
        self.view_pubs = {name: self.create_publisher(Path, name, qos["latched"])
                          for name in (topics.FOOTSTEPS, topics.ZMP_REFERENCE, topics.COM_PATH)}
        self.odom = None
        if kind == "biped":
            self.last_window = None
            self.sequencer = WalkSequencer(WalkingModel(), declare_dataclass(self, SequencerParams), self._log)
            # every period's odometry, in order: windows are cut at its stamps and walks start from it
            self.create_subscription(Odometry, topics.ODOM, self._on_biped_odom, qos["events"])
            self.posture_sub = self.create_subscription(JointState, topics.MEASUREMENT, self._on_first_posture,
                                                        qos["lockstep"])
            return
        self.flight_params = FlightParams(max_speed=float(self.get_parameter("max_speed").value),
                                          max_acceleration=float(self.get_parameter("max_acceleration").value),
                                          max_yaw_rate=float(self.get_parameter("max_yaw_rate").value),
                                          yaw_mode=str(self.get_parameter("yaw_mode").value))
        if self.flight_params.yaw_mode not in ("fixed", "heading"):
            raise ValueError(f"parameter yaw_mode: {self.flight_params.yaw_mode!r} is not fixed or heading")
        self.create_subscription(Odometry, topics.ODOM, self._on_uav_odom, qos["sensor"])
        self.plan = None  # FlightReference, times from plan_t0
        self.plan_t0 = 0.0
        self.pending = None  # a behaviour that arrived before the first odometry
        self.create_timer(float(self.get_parameter("publish_period").value), self._publish_uav_window)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _log(self, level: str, text: str) -> None:
        # one call site per severity: rclpy refuses a call site whose severity changes between calls
        logger = self.get_logger()
        if level == "error":
            logger.error(text)
        elif level == "warn":
            logger.warning(text)
        else:
            logger.info(text)

    def _on_behavior(self, msg: BehaviorState):
        if not msg.supported:
            return
        if self.kind == "biped":
            stamp = cv.stamp_ns(msg.header.stamp) * 1e-9
            if msg.behavior in BIPED_DECISIONS:
                self.sequencer.decide(Decision(stamp, BIPED_DECISIONS[msg.behavior],
                                               cv.path_to_array(msg.segment)[:, :2], float(msg.target_yaw), msg.name))
                self._publish_biped()
            elif msg.category == BehaviorState.CATEGORY_EXCEPTION:
                self.sequencer.abandon(stamp, msg.name)
                self._publish_biped()
            return
        if self.odom is None:  # a reference must start where the agent is: wait for its first odometry
            self.pending = msg
            return
        self.pending = None
        points = cv.path_to_array(msg.segment)
        try:
            self._plan_uav(msg, points, self._now())
        except (RuntimeError, ValueError) as exc:
            here = cv.odometry_to_arrays(self.odom)[1]
            self.get_logger().error(
                f"no motion for behaviour {msg.name!r}: {exc} (robot at {np.round(here, 3).tolist()}, yaw "
                f"{cv.odometry_yaw(self.odom):.3f}; segment {np.round(points, 3).tolist()})")

    # ------------------------------------------------------------------ biped
    def _on_first_posture(self, msg: JointState):
        if self.posture_sub is None:
            return
        t, q, _ = cv.joint_state_to_arrays(msg, BIPED_JOINT_NAMES)[:3]
        if np.isfinite(q).all():
            self.sequencer.start(t, q)
            self.destroy_subscription(self.posture_sub)
            self.posture_sub = None
            self._publish_biped()

    def _on_biped_odom(self, msg: Odometry):
        again = self.odom is not None and msg.header.stamp == self.odom.header.stamp
        self.odom = msg
        if again:  # the sim re-publishes t_0 until every controller answers: the window may have gone unmatched
            if self.last_window is not None:
                self.reference_pub.publish(self.last_window)
            return
        self.sequencer.add_odometry(cv.stamp_ns(msg.header.stamp) * 1e-9, cv.odometry_to_arrays(msg)[1][:2],
                                    cv.odometry_yaw(msg))
        self._publish_biped()

    def _publish_biped(self):
        if self.odom is None:
            return
        t = cv.stamp_ns(self.odom.header.stamp) * 1e-9
        for plan in self.sequencer.take_new_plans():
            self._publish_views(plan, t)
        window = self.sequencer.window(t)
        if window is not None:
            self.last_window = cv.make_joint_trajectory(float(window.t[0]), BIPED_JOINT_NAMES, window.t, window.q,
                                                        window.qd, window.qdd)
            self.reference_pub.publish(self.last_window)

    def _publish_views(self, p, now: float):
        feet = p.footholds
        self.view_pubs[topics.FOOTSTEPS].publish(cv.make_path(now, [f.position for f in feet], [f.yaw for f in feet]))
        every = max(1, int(round(0.05 / p.dt)))
        self.view_pubs[topics.ZMP_REFERENCE].publish(cv.make_path(now, p.zmp_ref[::every]))
        self.view_pubs[topics.COM_PATH].publish(cv.make_path(now, p.com[::every]))

    # ------------------------------------------------------------------ UAV
    def _on_uav_odom(self, msg: Odometry):
        first = self.odom is None
        self.odom = msg
        if first and self.pending is not None:
            self._on_behavior(self.pending)

    def _uav_pose(self):
        """(position, yaw) from odom, the yaw unwrapped to the branch of the reference it follows.

        The controller integrates the yaw error (eq. (9)) against an unwrapped yaw, so a reference that
        jumped by 2 pi after a look-around would wind that integral up.
        """
        yaw = cv.odometry_yaw(self.odom)
        if self.plan is not None:
            yaw = float(nearest_branch(yaw, self.plan.yaw[-1]))
        return cv.odometry_to_arrays(self.odom)[1], yaw

    def _held_point(self):
        """Where a UAV hovers: the end of the reference it was following, else where it is."""
        if self.plan is not None:
            return self.plan.position[-1], float(self.plan.yaw[-1])
        return self._uav_pose()

    def _plan_uav(self, msg: BehaviorState, points: np.ndarray, now: float):
        """Fig. 2's UAV behaviours as references: fly the segment, climb or descend in place, hover, turn round."""
        if msg.behavior == BehaviorState.FLYING and len(points):
            start, yaw = self._uav_pose()
            params = self.flight_params
            if params.yaw_mode == "fixed":
                params = replace(params, fixed_yaw=yaw)
            self.plan = plan_flight(np.vstack([start, points]), params, start_yaw=yaw)
        elif msg.behavior in VERTICAL_BEHAVIORS and len(points):
            start, yaw = self._uav_pose()
            params = replace(self.flight_params, yaw_mode="fixed", fixed_yaw=yaw)
            self.plan = plan_flight(np.vstack([start, points[-1]]), params)
        elif msg.behavior == BehaviorState.HOVERING:
            position, yaw = self._held_point()
            self.plan = turn_in_place(position, yaw, 0.0, self.flight_params)
        elif msg.behavior == BehaviorState.UAV_LOOK_AROUND:
            position, yaw = self._held_point()
            self.plan = turn_in_place(position, yaw, LOOK_AROUND_TURN, self.flight_params)
        else:
            return  # LANDED and the exceptions: no reference; the controller holds
        self.plan_t0 = now

    def _publish_uav_window(self):
        if self.plan is None:
            return
        now = self._now()
        ref = self.plan
        t = ref.t + self.plan_t0
        k0 = int(np.clip(np.searchsorted(t, now), 0, len(t) - 1))
        k1 = min(len(t), k0 + int(np.ceil(float(self.get_parameter("window").value) / self.flight_params.dt)) + 1)
        sl = slice(k0, k1)
        self.reference_pub.publish(cv.make_uav_trajectory(
            float(t[k0]), t[sl], ref.position[sl], ref.yaw[sl], ref.velocity[sl], ref.yaw_rate[sl],
            ref.acceleration[sl], ref.yaw_acceleration[sl]))


def main(args=None) -> int:
    return run_node(MotionPlanner, "motion_planner", args)
