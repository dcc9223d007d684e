"""Message <-> numpy conversions shared by every node: the only place they live.

Functions named ``make_*`` build messages from arrays; ``*_to_arrays`` /
``*_to_array`` read them back. Times are float seconds of sim time; a stamp
argument may be a float or a builtin_interfaces/Time.

Readers of what other nodes send (trajectories, paths, commands, joint states, odometry) raise
:class:`InvalidMessage`, naming the field and why, for content that no node can use: values that are not finite,
rows of the wrong length, times that do not increase, missing or repeated names. A node rejects such a message
(urts_common.rejections) and keeps what it had (issue 13, item 6).
"""

from __future__ import annotations

import array
from collections.abc import Sequence

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, Transform, TransformStamped, Twist, Vector3
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from trajectory_msgs.msg import (
    JointTrajectory,
    JointTrajectoryPoint,
    MultiDOFJointTrajectory,
    MultiDOFJointTrajectoryPoint,
)

from urts_common.frames import euler_from_quaternion, rotation_from_quaternion, yaw_quaternion
from urts_common.topics import MAP_FRAME


class InvalidMessage(ValueError):
    """A message whose content cannot be used; the text names the field and why."""


def finite_values(field: str, values) -> np.ndarray:
    """``values`` as a float array; InvalidMessage naming ``field`` when one is not finite."""
    array = np.asarray(values, dtype=float)
    if not np.isfinite(array).all():
        bad = np.argwhere(~np.isfinite(array))[0]
        where = "".join(f"[{i}]" for i in bad) if array.ndim else ""
        raise InvalidMessage(f"{field}{where} is {array[tuple(bad)]}, not finite")
    return array


def rotation(field: str, quaternion) -> np.ndarray:
    """``quaternion`` (x, y, z, w) as an array; InvalidMessage naming ``field`` unless it is finite with a norm
    near 1 (between 0.5 and 2: a publisher's rounding is fine, (0, 0, 0, 0) is no rotation)."""
    q = finite_values(field, quaternion)
    if not 0.5 < np.linalg.norm(q) < 2.0:
        raise InvalidMessage(f"{field} {q.tolist()} is not a rotation (norm {np.linalg.norm(q):.3g})")
    return q


def readable(convert, messages) -> list:
    """``convert(m)`` of each of ``messages`` that it reads; one it raises InvalidMessage for is left out (a
    recording holds the messages its nodes rejected too)."""
    out = []
    for m in messages:
        try:
            out.append(convert(m))
        except InvalidMessage:
            continue
    return out


def _names(field: str, names: Sequence[str], expected: Sequence[str]) -> list[int]:
    """Index in ``names`` of each of ``expected``; InvalidMessage for a repeated or missing name."""
    names = list(names)
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise InvalidMessage(f"{field} repeats {', '.join(map(repr, repeated))}")
    missing = [n for n in expected if n not in names]
    if missing:
        raise InvalidMessage(f"{field} lacks {', '.join(map(repr, missing))} (has {len(names)} of {len(expected)})")
    return [names.index(n) for n in expected]


def _increasing(field: str, times: np.ndarray) -> np.ndarray:
    if len(times) == 0:
        raise InvalidMessage(f"{field}: no points")
    finite_values(field, times)
    if len(times) > 1 and not np.all(np.diff(times) > 0.0):
        raise InvalidMessage(f"{field}: the points' times do not increase")
    return times


# ------------------------------------------------------------------ time


def to_time(t: float) -> Time:
    sec = int(np.floor(t))
    return Time(sec=sec, nanosec=min(int(round((t - sec) * 1e9)), 999_999_999))


def to_duration(t: float) -> Duration:
    sec = int(np.floor(t))
    return Duration(sec=sec, nanosec=min(int(round((t - sec) * 1e9)), 999_999_999))


def seconds(stamp) -> float:
    """Float seconds of a Time or Duration."""
    return stamp.sec + stamp.nanosec * 1e-9


def stamp_ns(stamp) -> int:
    """Integer nanoseconds of a Time or Duration (exact, for matching stamps)."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _ns_to_seconds(ns: int) -> float:
    """Float seconds of integer nanoseconds, rounded exactly as :func:`seconds` of the same Time."""
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return sec + nanosec * 1e-9


def _offsets_from_stamp(stamp, times):
    """(header stamp, time_from_start of each of ``times``) for a trajectory message.

    Each point's absolute time is ``times[i]`` rounded to the nanosecond on its own, and the offset is the
    integer difference from the stamp: a sample repeated in two windows with different stamps reads back
    (:func:`_point_times`) as the same float. Offsets computed in floats differed in the last bits between
    windows, and a controller that sampled one window or the other, as wall timing had it, made two runs of
    the same decisions part (docs/decisions.md, session 7).
    """
    header_stamp = stamp if isinstance(stamp, Time) else to_time(float(stamp))
    origin = stamp_ns(header_stamp)
    offsets = []
    for t in np.asarray(times, dtype=float):
        delta = stamp_ns(to_time(float(t))) - origin
        offsets.append(Duration(sec=delta // 1_000_000_000, nanosec=delta % 1_000_000_000))
    return header_stamp, offsets


def _point_times(msg) -> np.ndarray:
    """Absolute float times of a trajectory message's points (the inverse of :func:`_offsets_from_stamp`)."""
    origin = stamp_ns(msg.header.stamp)
    return np.array([_ns_to_seconds(origin + stamp_ns(p.time_from_start)) for p in msg.points], dtype=float)


def make_header(stamp, frame_id: str = MAP_FRAME) -> Header:
    return Header(stamp=stamp if isinstance(stamp, Time) else to_time(float(stamp)), frame_id=frame_id)


# ------------------------------------------------------------------ geometry


def make_point(p) -> Point:
    p = np.asarray(p, dtype=float)
    return Point(x=float(p[0]), y=float(p[1]), z=float(p[2]) if p.size > 2 else 0.0)


def point_to_array(p) -> np.ndarray:
    return np.array([p.x, p.y, p.z])


def make_vector3(v) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def vector3_to_array(v) -> np.ndarray:
    return np.array([v.x, v.y, v.z])


def make_quaternion(q) -> Quaternion:
    return Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))


def quaternion_to_array(q) -> np.ndarray:
    return np.array([q.x, q.y, q.z, q.w])


def make_pose(position, orientation=(0.0, 0.0, 0.0, 1.0)) -> Pose:
    return Pose(position=make_point(position), orientation=make_quaternion(orientation))


def pose_to_arrays(pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    """(position (3,), quaternion xyzw (4,))."""
    return point_to_array(pose.position), quaternion_to_array(pose.orientation)


def make_pose_stamped(stamp, position, yaw: float = 0.0, frame_id: str = MAP_FRAME) -> PoseStamped:
    return PoseStamped(header=make_header(stamp, frame_id), pose=make_pose(position, yaw_quaternion(yaw)))


# ------------------------------------------------------------------ odometry


def make_odometry(
    stamp,
    position,
    orientation,
    linear_velocity,
    angular_velocity,
    frame_id: str = MAP_FRAME,
    child_frame_id: str = "base_link",
) -> Odometry:
    """Odometry from world-frame velocities.

    As nav_msgs/Odometry specifies, the pose is in ``frame_id`` and the twist
    in ``child_frame_id`` (the body), so the velocities are rotated into the
    body frame here and back in :func:`odometry_to_arrays`.
    """
    R = rotation_from_quaternion(orientation)
    msg = Odometry(header=make_header(stamp, frame_id), child_frame_id=child_frame_id)
    msg.pose.pose = make_pose(position, orientation)
    msg.twist.twist = Twist(
        linear=make_vector3(R.T @ np.asarray(linear_velocity, dtype=float)),
        angular=make_vector3(R.T @ np.asarray(angular_velocity, dtype=float)),
    )
    return msg


def odometry_to_arrays(msg: Odometry, finite: bool = True):
    """(t, position (3,), quaternion (4,), world linear velocity (3,), world angular velocity (3,)); InvalidMessage
    for a value that is not finite or an orientation that is no rotation, unless ``finite`` is False (a
    controller answers such a measurement with its own safe command rather than not at all)."""
    position, orientation = pose_to_arrays(msg.pose.pose)
    twist = np.array([vector3_to_array(msg.twist.twist.linear), vector3_to_array(msg.twist.twist.angular)])
    if finite:
        p = finite_values("Odometry.pose.position", position)
        q = rotation("Odometry.pose.orientation", orientation)
        twist = finite_values("Odometry.twist", twist)
    else:
        p, q = position, orientation
    R = rotation_from_quaternion(q)
    return seconds(msg.header.stamp), p, q, R @ twist[0], R @ twist[1]


def odometry_yaw(msg: Odometry) -> float:
    return float(euler_from_quaternion(quaternion_to_array(msg.pose.pose.orientation))[2])


# ------------------------------------------------------------------ paths


def make_path(stamp, points, yaws: Sequence[float] | None = None, frame_id: str = MAP_FRAME) -> Path:
    """nav_msgs/Path from (N, 2) or (N, 3) points; orientation from ``yaws`` or the path heading."""
    pts = np.asarray(points, dtype=float)
    pts = pts.reshape(-1, pts.shape[-1] if pts.size else 3)  # [] is an empty path
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    if yaws is None:
        d = np.diff(pts[:, :2], axis=0)
        yaws = np.arctan2(d[:, 1], d[:, 0]) if len(d) else np.zeros(0)
        yaws = np.append(yaws, yaws[-1] if len(yaws) else 0.0)[: len(pts)]
    header = make_header(stamp, frame_id)
    return Path(
        header=header,
        poses=[PoseStamped(header=header, pose=make_pose(p, yaw_quaternion(y))) for p, y in zip(pts, yaws)],
    )


def path_to_array(msg: Path) -> np.ndarray:
    """(N, 3) positions (N = 0 for an empty path); InvalidMessage for one that is not finite."""
    return finite_values("path.poses", [point_to_array(ps.pose.position) for ps in msg.poses]).reshape(-1, 3)


def route_to_array(msg: Path, min_step: float = 1e-6) -> np.ndarray:
    """(N >= 1, 3) positions of a path an agent is to follow: InvalidMessage for an empty one, one that is not
    finite, or one that repeats a point (two poses closer than ``min_step``, m: no heading between them)."""
    points = path_to_array(msg)
    if len(points) == 0:
        raise InvalidMessage("path.poses: empty")
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    if np.any(steps < min_step):
        i = int(np.argmax(steps < min_step))
        raise InvalidMessage(f"path.poses[{i + 1}] repeats the pose before it ({np.round(points[i], 6).tolist()})")
    return points


def path_to_planar_poses(msg: Path) -> np.ndarray:
    """(N, 3) x, y, yaw of a path's poses."""
    poses = [pose_to_arrays(ps.pose) for ps in msg.poses]
    return np.array([[p[0], p[1], euler_from_quaternion(q)[2]] for p, q in poses]).reshape(-1, 3)


# ------------------------------------------------------------------ tasks


def check_task(msg, new: bool = False) -> None:
    """InvalidMessage for a urts_interfaces/Task that no agent can act on: a type or state out of its constants,
    a goal, waypoint or priority that is not finite, a search without waypoints, or an empty id on anything but
    the idle message (id "" and state DONE: nothing to do). A ``new`` task (a commander's ADD) may have no id:
    the ground station makes one."""
    from urts_interfaces.msg import Task

    if not msg.id and not new:
        if msg.state != Task.STATE_DONE:
            raise InvalidMessage(
                f"Task.id is empty with state {msg.state}: only the idle message (state DONE) has none"
            )
        return
    if msg.type not in (Task.TYPE_SEARCH, Task.TYPE_RESCUE, Task.TYPE_CONFIRM, Task.TYPE_GET_SUPPLIES):
        raise InvalidMessage(f"Task.type {msg.type} of {msg.id!r} is not a task type")
    if msg.state > Task.STATE_PREEMPTED:
        raise InvalidMessage(f"Task.state {msg.state} of {msg.id!r} is not a task state")
    finite_values("Task.goal", point_to_array(msg.goal))
    finite_values("Task.waypoints", [point_to_array(p) for p in msg.waypoints])
    finite_values("Task.priority", msg.priority)
    if msg.type == Task.TYPE_SEARCH and not msg.waypoints:
        raise InvalidMessage(f"Task.waypoints: search task {msg.id!r} has none")


# ------------------------------------------------------------------ joints


def make_joint_state(stamp, names, position=None, velocity=None, effort=None) -> JointState:
    msg = JointState(header=make_header(stamp, ""), name=list(names))
    for field, values in (("position", position), ("velocity", velocity), ("effort", effort)):
        if values is not None:
            setattr(msg, field, [float(v) for v in values])
    return msg


def joint_state_to_arrays(msg: JointState, names: Sequence[str], finite: bool = True):
    """(t, q, qd, effort) reordered to ``names``; missing fields come back as zeros.

    Raises InvalidMessage naming a joint the message lacks or repeats, a field of the wrong length, or (unless
    ``finite`` is False: a controller answers such a measurement with a safe command) a value that is not finite.
    """
    order = _names("JointState.name", msg.name, names)

    def pick(field):
        values = getattr(msg, field)
        if not len(values):
            return np.zeros(len(names))
        if len(values) != len(msg.name):
            raise InvalidMessage(f"JointState.{field} has {len(values)} values for {len(msg.name)} names")
        picked = np.array([values[i] for i in order], dtype=float)
        return finite_values(f"JointState.{field}", picked) if finite else picked

    return seconds(msg.header.stamp), pick("position"), pick("velocity"), pick("effort")


def make_joint_trajectory(stamp, names, times, positions, velocities=None, accelerations=None) -> JointTrajectory:
    """JointTrajectory whose ``time_from_start`` is relative to header.stamp."""
    header_stamp, offsets = _offsets_from_stamp(stamp, times)
    msg = JointTrajectory(header=make_header(header_stamp, ""), joint_names=list(names))
    q = np.asarray(positions, dtype=float)
    qd = None if velocities is None else np.asarray(velocities, dtype=float)
    qdd = None if accelerations is None else np.asarray(accelerations, dtype=float)
    for k, offset in enumerate(offsets):
        point = JointTrajectoryPoint(positions=q[k].tolist(), time_from_start=offset)
        if qd is not None:
            point.velocities = qd[k].tolist()
        if qdd is not None:
            point.accelerations = qdd[k].tolist()
        msg.points.append(point)
    return msg


def joint_trajectory_to_arrays(msg: JointTrajectory, names: Sequence[str] | None = None):
    """(absolute times (K,), q (K, n), qd (K, n), qdd (K, n)); absent derivatives are zeros. With ``names``,
    the columns in that order (a joint missing or repeated is invalid, one not in ``names`` is dropped).

    Raises InvalidMessage for no points, times that do not increase, a row of the wrong length, positions
    missing, or a value that is not finite.
    """
    n = len(msg.joint_names)
    order = list(range(n)) if names is None else _names("JointTrajectory.joint_names", msg.joint_names, names)
    times = _increasing("JointTrajectory.points", _point_times(msg))

    def stack(field, required=False):
        rows = []
        for k, p in enumerate(msg.points):
            row = getattr(p, field)
            if len(row) != n and (required or len(row)):
                raise InvalidMessage(f"JointTrajectory.points[{k}].{field} has {len(row)} values for {n} joints")
            rows.append(row if len(row) else np.zeros(n))
        return finite_values(f"JointTrajectory.points[].{field}", rows).reshape(-1, n)[:, order]

    return times, stack("positions", required=True), stack("velocities"), stack("accelerations")


# ------------------------------------------------------------------ UAV trajectory


def make_uav_trajectory(
    stamp,
    times,
    position,
    yaw,
    velocity,
    yaw_rate,
    acceleration,
    yaw_acceleration,
    frame_id: str = MAP_FRAME,
    joint_name: str = "base_link",
) -> MultiDOFJointTrajectory:
    """The UAV reference r = [x, y, z, psi] with its first two derivatives (paper Section III.A)."""
    header_stamp, offsets = _offsets_from_stamp(stamp, times)
    msg = MultiDOFJointTrajectory(header=make_header(header_stamp, frame_id), joint_names=[joint_name])
    for k, offset in enumerate(offsets):
        msg.points.append(
            MultiDOFJointTrajectoryPoint(
                transforms=[
                    Transform(translation=make_vector3(position[k]), rotation=make_quaternion(yaw_quaternion(yaw[k])))
                ],
                velocities=[Twist(linear=make_vector3(velocity[k]), angular=make_vector3([0.0, 0.0, yaw_rate[k]]))],
                accelerations=[
                    Twist(linear=make_vector3(acceleration[k]), angular=make_vector3([0.0, 0.0, yaw_acceleration[k]]))
                ],
                time_from_start=offset,
            )
        )
    return msg


def uav_trajectory_to_arrays(msg: MultiDOFJointTrajectory):
    """(times (K,), position (K,3), yaw (K,), velocity (K,3), yaw_rate (K,), acceleration (K,3), yaw_acc (K,)).

    Raises InvalidMessage for no points, times that do not increase, a point without its transform, or a value
    that is not finite."""
    times = _increasing("MultiDOFJointTrajectory.points", _point_times(msg))
    pos, yaw, vel, yaw_rate, acc, yaw_acc = [], [], [], [], [], []
    for k, p in enumerate(msg.points):
        if len(p.transforms) != 1:
            raise InvalidMessage(f"MultiDOFJointTrajectory.points[{k}] has {len(p.transforms)} transforms, not 1")
        q = rotation(f"MultiDOFJointTrajectory.points[{k}].rotation", quaternion_to_array(p.transforms[0].rotation))
        pos.append(vector3_to_array(p.transforms[0].translation))
        yaw.append(euler_from_quaternion(q)[2])
        v = p.velocities[0] if p.velocities else Twist()
        a = p.accelerations[0] if p.accelerations else Twist()
        vel.append(vector3_to_array(v.linear))
        yaw_rate.append(v.angular.z)
        acc.append(vector3_to_array(a.linear))
        yaw_acc.append(a.angular.z)
    for field, values in (
        ("translation", pos),
        ("velocities.linear", vel),
        ("accelerations.linear", acc),
        ("velocities.angular.z", yaw_rate),
        ("accelerations.angular.z", yaw_acc),
    ):
        finite_values(f"MultiDOFJointTrajectory.points[].{field}", values)
    return (
        np.array(times),
        np.array(pos).reshape(-1, 3),
        np.array(yaw),
        np.array(vel).reshape(-1, 3),
        np.array(yaw_rate),
        np.array(acc).reshape(-1, 3),
        np.array(yaw_acc),
    )


# ------------------------------------------------------------------ actuator commands


#: ActuatorCommand fields that carry one value per channel name: torque actuation, servo (position) actuation.
COMMAND_FIELDS = ("effort", "positions")


def make_command(stamp, names, effort=(), positions=()):
    """ActuatorCommand with ``effort`` (torque actuation) or ``positions`` (servo actuation), in ``names`` order."""
    from urts_interfaces.msg import ActuatorCommand

    return ActuatorCommand(
        header=make_header(stamp, ""),
        name=list(names),
        effort=[float(e) for e in effort],
        positions=[float(p) for p in positions],
    )


def make_motion_failure(stamp, decided_at: float, behavior: str, code: int, reason: str):
    """urts_interfaces/MotionFailure: the decision of ``behavior`` stamped ``decided_at`` (sim s) could not be
    moved, found at ``stamp``; ``code`` a MotionFailure code (the footstep planner's FootstepErrorCode or OTHER)."""
    from urts_interfaces.msg import MotionFailure

    return MotionFailure(
        header=make_header(stamp, ""), decided_at=to_time(decided_at), behavior=behavior, code=code, reason=reason
    )


def make_step_adjustment(stamp, landing_time: float, takes_over: float, move):
    """urts_interfaces/StepAdjustment: the landing at ``landing_time`` should move by ``move`` (xy, m, the pelvis'
    yaw-aligned frame), decided at ``stamp``, the reference changed from ``takes_over`` on (sim s)."""
    from urts_interfaces.msg import StepAdjustment

    return StepAdjustment(
        header=make_header(stamp, ""),
        landing_time=float(landing_time),
        takes_over=float(takes_over),
        move=make_vector3([*np.asarray(move, float)[:2], 0.0]),
    )


def make_step_adjustment_result(stamp, move=None, reason: str = "", reference: JointTrajectory | None = None):
    """urts_interfaces/StepAdjustmentResult to the request of ``stamp``: moved by ``move`` with the new
    ``reference`` window, or (``move`` None) not moved, and why."""
    from urts_interfaces.msg import StepAdjustmentResult

    moved = move is not None
    return StepAdjustmentResult(
        header=make_header(stamp, ""),
        moved=moved,
        move=make_vector3([*np.asarray(move, float)[:2], 0.0] if moved else [0.0, 0.0, 0.0]),
        reason=reason,
        reference=reference if reference is not None else JointTrajectory(),
    )


def command_to_array(msg, names: Sequence[str], field: str = "effort") -> np.ndarray:
    """``field`` (effort | positions) reordered to ``names``; raises InvalidMessage naming a missing or repeated
    channel or a count that does not match (values that are not finite come back as they are: the sim answers
    the lockstep with them and holds the last command)."""
    if field not in COMMAND_FIELDS:
        raise ValueError(f"field must be one of {COMMAND_FIELDS}, got {field!r}")
    values = getattr(msg, field)
    if len(values) != len(msg.name):
        raise InvalidMessage(f"ActuatorCommand has {len(values)} {field} for {len(msg.name)} names")
    return np.array([values[i] for i in _names("ActuatorCommand.name", msg.name, names)], dtype=float)


# ------------------------------------------------------------------ occupancy grid


def make_transform_stamped(stamp, parent: str, child: str, position, orientation=(0.0, 0.0, 0.0, 1.0)):
    """geometry_msgs/TransformStamped: ``child``'s pose in ``parent`` (quaternion x, y, z, w), for /tf."""
    msg = TransformStamped(header=make_header(stamp, parent), child_frame_id=child)
    msg.transform = Transform(translation=make_vector3(position), rotation=make_quaternion(orientation))
    return msg


def make_occupancy_grid(
    stamp, grid: np.ndarray, resolution: float, origin=(0.0, 0.0), frame_id: str = MAP_FRAME
) -> OccupancyGrid:
    """``grid[row, col]``: row = y index, col = x index, values -1 unknown, 0 free, 100 occupied."""
    grid = np.asarray(grid, dtype=np.int8)
    msg = OccupancyGrid(header=make_header(stamp, frame_id))
    msg.info.resolution = float(resolution)
    msg.info.height, msg.info.width = int(grid.shape[0]), int(grid.shape[1])
    msg.info.origin = make_pose([origin[0], origin[1], 0.0])
    msg.info.map_load_time = msg.header.stamp
    msg.data = array.array("b", grid.tobytes())
    return msg


def occupancy_grid_to_array(msg: OccupancyGrid):
    """(grid int8 (height, width), resolution, origin (x, y))."""
    grid = np.array(msg.data, dtype=np.int8).reshape(msg.info.height, msg.info.width)
    return grid, msg.info.resolution, (msg.info.origin.position.x, msg.info.origin.position.y)
