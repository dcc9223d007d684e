"""urts_planning's own message <-> core conversions (the general ones live in urts_common.conversions)."""

from __future__ import annotations

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import OccupancyGrid, Path

from urts_common.conversions import make_header, make_path, make_point, occupancy_grid_to_array, point_to_array
from urts_common.frames import euler_from_quaternion
from urts_interfaces.msg import MissionStatus, TaskArray
from urts_interfaces.msg import Task as TaskMsg
from urts_planning.core.dispatch import Order
from urts_planning.core.errors import PlanError
from urts_planning.core.occupancy import OccupancyGridMap
from urts_planning.core.tasks import Task, TaskState, TaskType


def grid_from_msg(msg: OccupancyGrid, unknown_is_free: bool = True) -> OccupancyGridMap:
    """OccupancyGridMap from nav_msgs/OccupancyGrid; a rotated origin is refused (ValueError)."""
    q = msg.info.origin.orientation
    if abs(euler_from_quaternion(np.array([q.x, q.y, q.z, q.w]))[2]) > 1e-6:
        raise ValueError("occupancy grids with a rotated origin are not supported")
    data, resolution, origin = occupancy_grid_to_array(msg)
    return OccupancyGridMap(data, resolution, origin, unknown_is_free=unknown_is_free)


def task_to_msg(task: Task, waypoints: np.ndarray | None = None, goal: np.ndarray | None = None) -> TaskMsg:
    """urts_interfaces/Task; ``waypoints``/``goal`` override the task's (the issued route, raised UAV layers)."""
    waypoints = task.waypoints if waypoints is None else waypoints
    goal = task.goal if goal is None else goal
    return TaskMsg(
        id=task.id,
        type=int(task.type),
        state=int(task.state),
        agent=task.agent,
        waypoints=[make_point(p) for p in waypoints],
        goal=make_point(goal),
        victim_id=task.victim_id,
        priority=float(task.priority),
        pinned=bool(task.pinned),
    )


def task_from_msg(msg: TaskMsg) -> Task:
    """A core Task from a commander's message (state and progress start afresh)."""
    return Task(
        msg.id,
        TaskType(msg.type),
        waypoints=[point_to_array(p) for p in msg.waypoints],
        goal=point_to_array(msg.goal),
        agent=msg.agent,
        victim_id=msg.victim_id,
        priority=float(msg.priority),
        pinned=bool(msg.pinned),
    )


def task_array_msg(stamp, tasks) -> TaskArray:
    return TaskArray(header=make_header(stamp), tasks=[task_to_msg(t) for t in tasks])


def idle_task_msg(agent: str) -> TaskMsg:
    """What an agent with an empty queue is told: no id, state DONE, nothing to do."""
    return TaskMsg(id="", type=int(TaskType.SEARCH), state=int(TaskState.DONE), agent=agent)


def order_msg(order: Order) -> TaskMsg:
    """The Task an agent is sent for its order (core.dispatch): the idle task when it has none."""
    if order.task is None:
        return idle_task_msg(order.agent)
    return task_to_msg(order.task, waypoints=order.waypoints, goal=order.goal)


def mission_msg(stamp, summary: dict, agents: dict) -> MissionStatus:
    return MissionStatus(
        header=make_header(stamp),
        victims_total=summary["victims_total"],
        victims_found=summary["victims_found"],
        victims_rescued=summary["victims_rescued"],
        tasks_pending=summary["tasks_pending"],
        tasks_active=summary["tasks_active"],
        tasks_done=summary["tasks_done"],
        coverage=float(summary["coverage"]),
        agents=list(agents),
        agent_health=[a.health.name for a in agents.values()],
        complete=bool(summary["complete"]),
    )


def task_targets(msg: TaskMsg) -> np.ndarray:
    """The points a ground agent must visit in order: the route, or the goal alone."""
    if msg.waypoints:
        return np.array([point_to_array(p) for p in msg.waypoints]).reshape(-1, 3)
    return point_to_array(msg.goal).reshape(1, 3)


def poses_to_path(stamp, poses: np.ndarray):
    """nav_msgs/Path in the map frame from (N, 3) x, y, yaw."""
    poses = np.asarray(poses, float).reshape(-1, 3)
    if len(poses) == 0:
        return Path(header=make_header(stamp))
    return make_path(stamp, poses[:, :2], yaws=poses[:, 2] if len(poses) else None)


def pose_xy_yaw(pose) -> np.ndarray:
    """(3,) x, y, yaw of a geometry_msgs/Pose."""
    q = pose.orientation
    yaw = euler_from_quaternion(np.array([q.x, q.y, q.z, q.w]))[2]
    return np.append(point_to_array(pose.position)[:2], yaw)


def plan_diagnostics(stamp, namespace: str, error: PlanError, message: str, task_id: str) -> DiagnosticArray:
    """A path planner's outcome on /diagnostics: OK for PlanError.NONE, else ERROR with its code."""
    level = DiagnosticStatus.OK if error == PlanError.NONE else DiagnosticStatus.ERROR
    status = DiagnosticStatus(
        level=level,
        name=f"{namespace}/path_planner",
        message=message,
        hardware_id=namespace,
        values=[
            KeyValue(key="error_code", value=str(int(error))),
            KeyValue(key="error", value=error.name),
            KeyValue(key="task_id", value=task_id),
        ],
    )
    return DiagnosticArray(header=make_header(stamp), status=[status])
