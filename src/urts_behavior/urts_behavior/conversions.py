"""The behaviour layer's own messages <-> core types.

General conversions (paths, poses, odometry, time) come from
urts_common.conversions; only the mapping of Task, BehaviorState and
AgentStatus onto this package's core dataclasses lives here.
"""

from __future__ import annotations

import numpy as np
from nav_msgs.msg import Odometry, Path

from urts_behavior.core.behaviors import category_of, is_supported
from urts_behavior.core.machine import AgentPose, Snapshot, Status
from urts_behavior.core.task import TaskSpec
from urts_common.conversions import make_header, make_path, make_pose, odometry_to_arrays, point_to_array
from urts_common.frames import euler_from_quaternion, tilt_angle, yaw_quaternion
from urts_common.msg_enums import AgentKind, TaskKind
from urts_common.topics import MAP_FRAME
from urts_interfaces.msg import AgentStatus, BehaviorState, Task

#: Task states after which the task no longer binds the agent.
ENDED_TASK_STATES = frozenset({Task.STATE_DONE, Task.STATE_FAILED, Task.STATE_CANCELLED, Task.STATE_PREEMPTED})


def task_from_msg(msg: Task) -> TaskSpec | None:
    """The assignment in a Task message; None for the idle message (empty id)."""
    if not msg.id:
        return None
    waypoints = np.array([point_to_array(p) for p in msg.waypoints]).reshape(-1, 3)
    return TaskSpec(msg.id, TaskKind(msg.type), waypoints, point_to_array(msg.goal), float(msg.priority))


def pose_from_odometry(msg: Odometry) -> AgentPose:
    _, position, quaternion, _, _ = odometry_to_arrays(msg)
    return AgentPose(position, float(euler_from_quaternion(quaternion)[2]), tilt_angle(quaternion))


def behavior_state_msg(snapshot: Snapshot, stamp) -> BehaviorState:
    header = make_header(stamp, MAP_FRAME)
    segment = make_path(stamp, snapshot.segment) if len(snapshot.segment) else Path(header=header)
    b = snapshot.behavior
    return BehaviorState(
        header=header,
        behavior=int(b),
        name=b.name,
        category=int(category_of(b)),
        supported=is_supported(b),
        segment=segment,
        segment_index=snapshot.segment_index,
        task_id=snapshot.task_id,
        target_yaw=float(snapshot.target_yaw),
    )


def agent_status_msg(status: Status, stamp, agent: str, kind: AgentKind) -> AgentStatus:
    return AgentStatus(
        header=make_header(stamp, MAP_FRAME),
        agent=agent,
        agent_type=int(kind),
        pose=make_pose(status.position, yaw_quaternion(status.yaw)),
        behavior=status.behavior.name,
        task_id=status.task_id,
        task_progress=float(status.task_progress),
        health=int(status.health),
        payload=int(status.payload),
        message=status.message,
    )
