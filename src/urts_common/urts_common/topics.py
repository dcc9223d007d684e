"""Topic names, agent namespaces, frames and QoS profiles: defined here only.

Agent ``agent_{i,j}`` of the paper (i-th agent of team j, i = 1 the UAV)
lives in the namespace ``/team_<j>/uav`` or ``/team_<j>/biped_<i>``. Per-agent
topics are relative names, so a node started in that namespace resolves them
there; global topics are absolute.
"""

from __future__ import annotations

import re

# Global topics.
CLOCK = "/clock"
MAP = "/map"
COVERAGE = "/coverage"  # nav_msgs/OccupancyGrid: the area seen so far (urts_common.coverage_grid)
MARKERS = (
    "/markers"  # visualization_msgs/MarkerArray: agents, victims, team areas, footsteps (urts_bringup.viewer_node)
)
TF = "/tf"  # tf2_msgs/TFMessage: odom -> base_link per agent, the bipeds' links
TF_STATIC = "/tf_static"  # map -> odom per agent, base_link -> the URDF's root link
DETECTIONS = "/detections"
TASKS = "/tasks"
MISSION = "/mission"
DIAGNOSTICS = "/diagnostics"
AGENT_STATUS_ALL = "/agent_status"  # every agent's status, for the ground station
#: std_msgs/String, the agent namespace: a supervisor (the launcher) is starting one of that agent's nodes again,
#: and the sim's lockstep waits for it as for a starting controller (urts_sim_bridge.core.lockstep)
RESTARTING = "/restarting"

#: /diagnostics: the name suffix of a node's status of the messages it rejected, and the key prefix of its count per
#: topic (urts_common.rejections)
REJECTED_INPUT_STATUS = "rejected input"
REJECTED_COUNT_KEY = "rejected:"

# Per-agent topics (relative: resolved in the agent's namespace).
ODOM = "odom"
#: The same odometry every ODOM_THROTTLED_PERIOD_S of sim time (best-effort): for the nodes that only need the
#: latest pose (behaviour, path planner, launcher, viewer), so that they do not wake at the control rate.
ODOM_THROTTLED = "odom/throttled"
ODOM_THROTTLED_PERIOD_S = 0.1
#: The odometry of every ODOM_THROTTLED_PERIOD_S grid point too, but reliable and never degraded: for the motion
#: planners, which cut their reference windows at its stamps and start walks from it; every message of the
#: grid arrives, so a run does not depend on which ones a loaded machine would drop, and a planner does not wake
#: at the control rate.
ODOM_PLANNING = "odom/planning"
ROBOT_DESCRIPTION = "robot_description"  # std_msgs/String, latched: the URDF the sim loaded
MEASUREMENT = "measurement"
COMMAND = "command"
TASK = "task"
PLAN = "plan"
BEHAVIOR = "behavior"
STATUS = "status"
REFERENCE = "reference"
FAULT_ESTIMATE = "fault_estimate"
CONTROLLER_STATUS = "controller_status"
CONTACT = "contact"
FOOTSTEPS = "footsteps"
ZMP_REFERENCE = "zmp_reference"
COM_PATH = "com_path"
COMPUTE_PATH = "compute_path"  # urts_interfaces/action/ComputePathToPose
REPLAN = "replan"  # std_msgs/Empty: the behaviour layer asks for a new plan
MOTION_FAILURE = "motion_failure"  # urts_interfaces/MotionFailure: a decision the motion planner could not move
#: urts_interfaces/StepAdjustment (controller -> motion planner) and StepAdjustmentResult (back): a landing moved
STEP_ADJUSTMENT_REQUEST = "step_adjustment/request"
STEP_ADJUSTMENT_RESULT = "step_adjustment/result"

# Services on the ground station.
MANAGE_TASK = "/manage_task"  # urts_interfaces/srv/ManageTask

# Frames (REP 105).
MAP_FRAME = "map"
ODOM_FRAME = "odom"


def agent_frame(namespace: str, name: str) -> str:
    """A frame of the agent, prefixed with its namespace (REP 105 for several robots), e.g.
    ``team_1/biped_2/l_foot``; a viewer's robot model takes ``team_1/biped_2`` as its TF prefix."""
    return f"{namespace.strip('/')}/{name}"


def base_frame(namespace: str) -> str:
    """The agent's base_link frame id, e.g. ``team_1/uav/base_link``."""
    return agent_frame(namespace, "base_link")


def odom_frame(namespace: str) -> str:
    """The agent's odom frame id, e.g. ``team_1/uav/odom`` (the sim's ground truth: at the map frame)."""
    return agent_frame(namespace, ODOM_FRAME)


def uav_namespace(team: int) -> str:
    return f"/team_{team}/uav"


def biped_namespace(team: int, index: int) -> str:
    """Namespace of agent_{index,team}; index >= 2 (index 1 is the UAV)."""
    if index < 2:
        raise ValueError(f"biped index must be >= 2 (agent 1 of a team is its UAV), got {index}")
    return f"/team_{team}/biped_{index}"


_NS = re.compile(r"^/team_(\d+)/(uav|biped_(\d+))$")


def parse_namespace(namespace: str):
    """``/team_1/biped_2`` -> (team=1, index=2, kind='biped'); UAV index is 1."""
    match = _NS.match(namespace)
    if not match:
        raise ValueError(f"not an agent namespace: {namespace!r} (expected /team_<j>/uav or /team_<j>/biped_<i>)")
    team = int(match.group(1))
    if match.group(2) == "uav":
        return team, 1, "uav"
    return team, int(match.group(3)), "biped"


def qos_profiles():
    """The QoS we chose, built lazily so this module imports without rclpy.

    * ``map``: reliable, transient-local, depth 1 -- late joiners get the map.
    * ``latched``: same, for task lists, plans, behaviours and mission state that late joiners need.
    * ``sensor``: best-effort, keep-last 5 -- status and viewing streams, and what
      most nodes subscribe odom and contact with.
    * ``lockstep``: reliable, keep-last 10 -- measurement and command, where a
      lost message costs a watchdog period, and the sim's odom and contact (the
      biped controller's stabilizer answers t_k only with both of t_k).
    * ``events``: reliable, keep-last 50 -- detections, status and plans.
    * ``decisions``: ``latched`` with a reader queue of 10 -- the motion planner's behaviour input: every
      decision in order even while it plans, the latest one to a late joiner.
    * ``detections``: reliable, transient-local, keep-last 100 -- each victim is reported once, and a ground
      station that joins after a sighting (a biped sees a victim at t_0, before the allocator is up) still
      gets it.
    * ``tf`` and ``tf_static``: as tf2_ros's broadcasters (reliable, depth 100; transient-local, depth 1).
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    def make(depth, reliability, durability=DurabilityPolicy.VOLATILE):
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=reliability, durability=durability)

    return {
        "map": make(1, ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL),
        "latched": make(1, ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL),
        "sensor": make(5, ReliabilityPolicy.BEST_EFFORT),
        "lockstep": make(10, ReliabilityPolicy.RELIABLE),
        "events": make(50, ReliabilityPolicy.RELIABLE),
        "decisions": make(10, ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL),
        "detections": make(100, ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL),
        "tf": make(100, ReliabilityPolicy.RELIABLE),  # as tf2_ros's TransformBroadcaster
        "tf_static": make(1, ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL),
    }
