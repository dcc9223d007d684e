"""motion_planner: behaviour + odometry (``odom/planning``, every 0.1 sim s) in, rolling reference window out.

Thin rclpy shell over urts_motion.core: the UAV's flying reference
(core.flight) or the biped's walking pattern (core.walking), sequenced by
core.walk_sequencer. It publishes windows of the reference on ``reference``
(UAV: MultiDOFJointTrajectory with r, r', r''; biped: JointTrajectory with q,
q', q'' in BIPED_JOINT_NAMES order), stamped with the window's first sample
time:

* UAV: the next ``window`` seconds (sim time) at each new behaviour and every ``publish_period``.
* Biped: as each planning odometry comes in, a window that is final
  (core.walk_sequencer): with the controller's ``reference_lockstep`` the sim
  never passes a reference that is still being planned, and a run depends on
  the decisions' stamps, not on how long planning took. The first window is a
  stand-up from the first measured joints.

Footholds, the ZMP reference and the CoM path go out once per plan as
nav_msgs/Path for viewing; a decision that cannot be moved (no footstep plan)
goes out on ``motion_failure`` for the behaviour layer.
"""

from __future__ import annotations

import numpy as np
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import ParameterDescriptor
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

from urts_common import conversions as cv
from urts_common import topics
from urts_common.lean_node import LeanNode
from urts_common.node_main import run_node
from urts_common.parameters import declare_dataclass
from urts_common.rejections import InputRejections
from urts_common.robots import BIPED_JOINT_NAMES
from urts_interfaces.msg import BehaviorState, MotionFailure, StepAdjustment, StepAdjustmentResult
from urts_motion.core.uav_reference import FLY, HOVER, LOOK_AROUND, VERTICAL, UavReference, UavReferenceParams
from urts_motion.core.walk_sequencer import (
    TURN,
    WALK,
    Decision,
    FailedDecision,
    SequencerParams,
    WalkSequencer,
    failed_decision,
    walk_facing,
)
from urts_motion.core.walking import WalkingModel

#: UAV behaviours that get a reference, and as what (core.uav_reference); the others (LANDED, the exceptions) none.
UAV_BEHAVIORS = {
    BehaviorState.FLYING: FLY,
    BehaviorState.TAKE_OFF: VERTICAL,
    BehaviorState.LANDING: VERTICAL,
    BehaviorState.HOVERING: HOVER,
    BehaviorState.UAV_LOOK_AROUND: LOOK_AROUND,
}
#: Biped behaviours that get a walking pattern, and as what.
BIPED_DECISIONS = {BehaviorState.WALKING: WALK, BehaviorState.TURNING: TURN}


class MotionPlanner(LeanNode):
    def __init__(self, **node_kwargs):
        super().__init__("motion_planner", **node_kwargs)
        self.declare_parameter(
            "agent_kind", "", ParameterDescriptor(description="uav | biped; empty: from the namespace")
        )
        kind = self.get_parameter("agent_kind").value or topics.parse_namespace(self.get_namespace())[2]
        self.kind = kind
        if kind == "uav":
            self.uav = UavReference(declare_dataclass(self, UavReferenceParams))
        qos = topics.qos_profiles()
        # Latched like its publisher: a motion planner that matches the behaviour layer late (discovery between
        # processes takes seconds under load) still gets the current behaviour instead of never walking.
        # a decision that cannot be followed is rejected (urts_common.rejections): the walk, stand or hover under
        # way goes on
        self.rejections = InputRejections(self)
        self.create_subscription(
            BehaviorState, topics.BEHAVIOR, self.rejections.guard(topics.BEHAVIOR, self._on_behavior), qos["decisions"]
        )
        msg_type = MultiDOFJointTrajectory if kind == "uav" else JointTrajectory
        self.reference_pub = self.create_publisher(msg_type, topics.REFERENCE, qos["lockstep"])
        self.failure_pub = self.create_publisher(MotionFailure, topics.MOTION_FAILURE, qos["events"])
        self.view_pubs = {
            name: self.create_publisher(Path, name, qos["latched"])
            for name in (topics.FOOTSTEPS, topics.ZMP_REFERENCE, topics.COM_PATH)
        }
        self.odom = None
        if kind == "biped":
            self.last_window = None
            self.sequencer = WalkSequencer(
                WalkingModel(),
                declare_dataclass(self, SequencerParams),
                self._log,
                odometry_period=topics.ODOM_THROTTLED_PERIOD_S,
            )
            # every message of the planning odometry's grid, in order: windows are cut at its stamps and walks
            # start from it
            self.create_subscription(
                Odometry,
                topics.ODOM_PLANNING,
                self.rejections.guard(topics.ODOM_PLANNING, self._on_biped_odom),
                qos["lockstep"],
            )
            self.posture_sub = self.create_subscription(
                JointState,
                topics.MEASUREMENT,
                self.rejections.guard(topics.MEASUREMENT, self._on_first_posture),
                qos["lockstep"],
            )
            self.landing_pub = self.create_publisher(
                StepAdjustmentResult, topics.STEP_ADJUSTMENT_RESULT, qos["lockstep"]
            )
            self.create_subscription(
                StepAdjustment,
                topics.STEP_ADJUSTMENT_REQUEST,
                self.rejections.guard(topics.STEP_ADJUSTMENT_REQUEST, self._on_landing_request),
                qos["lockstep"],
            )
            return
        self.create_subscription(
            Odometry,
            topics.ODOM_PLANNING,
            self.rejections.guard(topics.ODOM_PLANNING, self._on_uav_odom),
            qos["lockstep"],
        )
        self.pending = None  # a behaviour that arrived before the first odometry
        self.create_timer(self.uav.params.publish_period, self._publish_uav_window)

    def _now(self) -> float:
        """Sim s: the latest odometry's (the planning odometry's grid; /clock comes only every few periods too,
        sim core.cadence)."""
        if self.odom is None:
            return self.get_clock().now().nanoseconds * 1e-9
        return cv.seconds(self.odom.header.stamp)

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
                points = _segment(msg, BIPED_DECISIONS[msg.behavior] == WALK)[:, :2]
                self.sequencer.decide(
                    Decision(
                        stamp,
                        BIPED_DECISIONS[msg.behavior],
                        points,
                        float(msg.target_yaw),
                        msg.name,
                        facing=walk_facing(points, float(msg.target_yaw)),
                    )
                )
                self._publish_biped()
            elif msg.category == BehaviorState.CATEGORY_EXCEPTION:
                self.sequencer.abandon(stamp, msg.name)
                self._publish_biped()
            return
        if self.odom is None:  # a reference must start where the agent is: wait for its first odometry
            self.pending = msg
            return
        self.pending = None
        points = _segment(msg, UAV_BEHAVIORS.get(msg.behavior) == FLY)
        try:
            self.uav.behave(
                UAV_BEHAVIORS.get(msg.behavior),
                points,
                cv.odometry_to_arrays(self.odom)[1],
                cv.odometry_yaw(self.odom),
                self._now(),
            )
            self._publish_uav_window()
        except (RuntimeError, ValueError) as exc:
            here = cv.odometry_to_arrays(self.odom)[1]
            self.get_logger().error(
                f"no motion for behaviour {msg.name!r}: {exc} (robot at {np.round(here, 3).tolist()}, yaw "
                f"{cv.odometry_yaw(self.odom):.3f}; segment {np.round(points, 3).tolist()})"
            )
            self._report(failed_decision(cv.seconds(msg.header.stamp), msg.name, exc))

    def _report(self, failed: FailedDecision) -> None:
        self.failure_pub.publish(
            cv.make_motion_failure(self._now(), failed.decided_at, failed.name, failed.code, failed.reason)
        )

    # ------------------------------------------------------------------ biped
    def _on_first_posture(self, msg: JointState):
        if self.posture_sub is None:
            return
        t, q, _ = cv.joint_state_to_arrays(msg, BIPED_JOINT_NAMES)[:3]
        self.sequencer.start(t, q)
        self.destroy_subscription(self.posture_sub)
        self.posture_sub = None
        self._publish_biped()

    def _on_biped_odom(self, msg: Odometry):
        position = cv.odometry_to_arrays(msg)[1]
        again = self.odom is not None and msg.header.stamp == self.odom.header.stamp
        self.odom = msg
        if again:  # the sim re-publishes t_0 until every controller answers: the window may have gone unmatched
            if self.last_window is not None:
                self.reference_pub.publish(self.last_window)
            return
        self.sequencer.add_odometry(cv.stamp_ns(msg.header.stamp) * 1e-9, position[:2], cv.odometry_yaw(msg))
        self._publish_biped()

    def _on_landing_request(self, msg: StepAdjustment):
        """A landing move (core.walk_sequencer.amend_landing): the moved window goes out on ``reference`` and in
        the reply, which the controller waits for."""
        move = cv.vector3_to_array(msg.move)[:2]
        window, applied, why = self.sequencer.amend_landing(float(msg.takes_over), move)
        reference = None
        if window is not None:
            reference = cv.make_joint_trajectory(
                float(window.t[0]), BIPED_JOINT_NAMES, window.t, window.q, window.qd, window.qdd
            )
            self.last_window = reference
            self.reference_pub.publish(reference)
            for plan in self.sequencer.take_new_plans():
                self._publish_views(plan, float(msg.takes_over))
        self.landing_pub.publish(cv.make_step_adjustment_result(msg.header.stamp, applied, why, reference))

    def _publish_biped(self):
        if self.odom is None:
            return
        t = cv.stamp_ns(self.odom.header.stamp) * 1e-9
        for plan in self.sequencer.take_new_plans():
            self._publish_views(plan, t)
        for failed in self.sequencer.take_failures():
            self._report(failed)
        window = self.sequencer.window(t)
        if window is not None:
            self.last_window = cv.make_joint_trajectory(
                float(window.t[0]), BIPED_JOINT_NAMES, window.t, window.q, window.qd, window.qdd
            )
            self.reference_pub.publish(self.last_window)

    def _publish_views(self, p, now: float):
        feet = p.footholds
        self.view_pubs[topics.FOOTSTEPS].publish(cv.make_path(now, [f.position for f in feet], [f.yaw for f in feet]))
        every = max(1, int(round(0.05 / p.dt)))
        self.view_pubs[topics.ZMP_REFERENCE].publish(cv.make_path(now, p.zmp_ref[::every]))
        self.view_pubs[topics.COM_PATH].publish(cv.make_path(now, p.com[::every]))

    # ------------------------------------------------------------------ UAV
    def _on_uav_odom(self, msg: Odometry):
        cv.odometry_to_arrays(msg)  # rejects one that is not finite before it is kept
        first = self.odom is None
        self.odom = msg
        if first and self.pending is not None:
            self._on_behavior(self.pending)

    def _publish_uav_window(self):
        w = self.uav.window(self._now())
        if w is not None:
            self.reference_pub.publish(
                cv.make_uav_trajectory(
                    float(w.t[0]), w.t, w.position, w.yaw, w.velocity, w.yaw_rate, w.acceleration, w.yaw_acceleration
                )
            )


def _segment(msg: BehaviorState, route: bool) -> np.ndarray:
    """(N, 3) points of a decision's segment: a route to follow (``route``: at least one point, none repeated) or
    whatever it carries; InvalidMessage for those and for a target yaw that is not finite."""
    if not np.isfinite(msg.target_yaw):
        raise cv.InvalidMessage(f"BehaviorState.target_yaw is {msg.target_yaw}, not finite")
    return cv.route_to_array(msg.segment) if route else cv.path_to_array(msg.segment)


def main(args=None) -> int:
    return run_node(MotionPlanner, "motion_planner", args)
