"""Messages only the sim bridge builds, from its core's values (the shared conversions are urts_common's)."""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from urts_common import topics
from urts_common.conversions import make_header, make_joint_state, make_odometry, make_point, make_transform_stamped
from urts_interfaces.msg import ContactState, TargetDetection, TargetDetectionArray

#: The name of the sim's lockstep status on /diagnostics (the launcher and the benches read it by this name).
LOCKSTEP_STATUS = "sim_bridge: lockstep"


def stamp(ns: int) -> Time:
    """The Time of integer nanoseconds (exact: the lockstep matches stamps)."""
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def odometry(stamp, ns: str, state):
    """An agent's ground truth (core.rigid.BodyState) as nav_msgs/Odometry of its base frame."""
    return make_odometry(
        stamp,
        state.position,
        state.orientation,
        state.linear_velocity,
        state.angular_velocity,
        child_frame_id=topics.base_frame(ns),
    )


def measurement(stamp, ns: str, agent, y):
    """What an agent's sensors read (core.world): a UAV's as nav_msgs/Odometry, a biped's joints as JointState."""
    if agent.is_uav:
        return make_odometry(
            stamp, y.position, y.orientation, y.velocity, y.angular_velocity, child_frame_id=topics.base_frame(ns)
        )
    return make_joint_state(stamp, agent.command_names, position=y.position, velocity=y.velocity)


def static_frames(stamp, ns: str, root_link: str) -> list:
    """An agent's fixed frames: map -> its odom (the sim's poses are ground truth) and, when the URDF's root link is
    not the base frame, base -> root."""
    frames = [make_transform_stamped(stamp, topics.MAP_FRAME, topics.odom_frame(ns), np.zeros(3))]
    root = topics.agent_frame(ns, root_link)
    if root != topics.base_frame(ns):
        frames.append(make_transform_stamped(stamp, topics.base_frame(ns), root, np.zeros(3)))
    return frames


def moving_frames(stamp, ns: str, state, root_link: str, link_poses) -> list:
    """An agent's odom -> base at its ground truth (core.rigid.BodyState) and each of its links in its root link's
    frame (``(link, position, orientation)``)."""
    root = topics.agent_frame(ns, root_link)
    base = make_transform_stamped(
        stamp, topics.odom_frame(ns), topics.base_frame(ns), state.position, state.orientation
    )
    return [base] + [
        make_transform_stamped(stamp, root, topics.agent_frame(ns, link), position, orientation)
        for link, position, orientation in link_poses
    ]


def contact_state(stamp, contact) -> ContactState:
    """A biped's feet (core.biped.FootContact) as urts_interfaces/ContactState; no ZMP without load."""
    return ContactState(
        header=make_header(stamp),
        left_normal_force=float(contact.left_normal_force),
        right_normal_force=float(contact.right_normal_force),
        zmp=make_point(contact.zmp if contact.zmp_valid else np.zeros(3)),
        zmp_valid=bool(contact.zmp_valid),
        left_contact=bool(contact.left_contact),
        right_contact=bool(contact.right_contact),
    )


def detections(stamp, found) -> TargetDetectionArray:
    """Victims seen for the first time (core.perception.Detection) as one TargetDetectionArray."""
    header = make_header(stamp)
    return TargetDetectionArray(
        header=header,
        detections=[
            TargetDetection(
                header=header,
                victim_id=d.victim_id,
                position=make_point(d.position),
                agent=d.agent,
                range=float(d.range),
            )
            for d in found
        ],
    )


def lockstep_status(stamp, sim_time: float, step: int, rtf: float, enabled: bool, lockstep, links) -> DiagnosticArray:
    """The sim's lockstep figures (core.lockstep.Lockstep, core.links.DegradedLink per agent) on /diagnostics:
    totals, then per agent its misses, its mean answer wait and the periods that mean is over."""
    misses = lockstep.misses
    values = (
        [
            KeyValue(key="sim_time", value=f"{sim_time:.3f}"),
            KeyValue(key="step", value=str(step)),
            KeyValue(key="real_time_factor", value=f"{rtf:.3f}"),
            KeyValue(key="lockstep", value=str(enabled).lower()),
            KeyValue(key="missed_steps", value=str(lockstep.total_misses)),
            KeyValue(key="best_effort_sent", value=str(sum(link.sent for link in links))),
            KeyValue(key="best_effort_dropped", value=str(sum(link.dropped for link in links))),
        ]
        + [KeyValue(key=f"missed_steps{ns}", value=str(n)) for ns, n in misses.items()]
        + [
            KeyValue(key=f"mean_answer_wait_ms{ns}", value=f"{1e3 * lockstep.mean_answer_wait_s(ns):.3f}")
            for ns in misses
        ]
        + [KeyValue(key=f"answered_periods{ns}", value=str(n)) for ns, n in lockstep.answers_timed.items()]
    )
    status = DiagnosticStatus(
        level=DiagnosticStatus.OK if lockstep.total_misses == 0 else DiagnosticStatus.WARN,
        name=LOCKSTEP_STATUS,
        hardware_id="urts_sim",
        message=f"rtf {rtf:.2f}, {lockstep.total_misses} missed steps",
        values=values,
    )
    return DiagnosticArray(header=make_header(stamp, ""), status=[status])
