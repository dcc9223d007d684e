"""viewer: /markers (visualization_msgs/MarkerArray) for RViz and Foxglove (issue 11, item 5).

Thin rclpy shell around ``viewer_markers``: it keeps the latest of each input
and, every ``period`` sim s, publishes the whole picture (a DELETEALL first, so
that a shorter footstep plan leaves no stale soles). Inputs: /map (team
areas, partitioned as the ground station does), /detections, /tasks (which
victims are served), per agent ``odom`` and ``behavior``, per biped the motion
planner's ``footsteps``. The robots themselves are drawn from their
``robot_description`` and /tf; the area seen from /coverage.
"""

from __future__ import annotations

import sys

import numpy as np
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from rcl_interfaces.msg import ParameterDescriptor
from visualization_msgs.msg import Marker, MarkerArray

from urts_bringup import viewer_markers as vm
from urts_bringup.run_report import Recording
from urts_common import conversions as cv
from urts_common import topics
from urts_common.frames import yaw_quaternion
from urts_common.lean_node import LeanNode
from urts_common.node_main import run_node
from urts_common.robots import BipedParams
from urts_common.scenario import default_scenario_path, load_scenario
from urts_interfaces.msg import BehaviorState, TargetDetectionArray, TaskArray
from urts_planning.conversions import grid_from_msg
from urts_planning.core.partition import partition_teams


class Viewer(LeanNode):
    def __init__(self, **node_kwargs):
        super().__init__("viewer", **node_kwargs)
        scenario_file = self.declare_parameter(
            "scenario_file",
            "",
            ParameterDescriptor(
                description="Scenario YAML (its agents and teams); empty = the built-in default", read_only=True
            ),
        ).value
        period = self.declare_parameter(
            "period", 0.5, ParameterDescriptor(description="Sim s between /markers", read_only=True)
        ).value
        scenario = load_scenario(scenario_file or default_scenario_path())
        self.teams = len(scenario.teams)
        sole = BipedParams()
        self.sole = (sole.foot_length, sole.foot_width)
        self.areas, self.events = [], Recording()  # detections and victims served, as the launcher records them
        self.agents = {a.namespace: (np.zeros(3), "") for a in scenario.agents()}
        self.footholds = {}
        qos = topics.qos_profiles()
        self.pub = self.create_publisher(MarkerArray, topics.MARKERS, qos["latched"])
        self.create_subscription(OccupancyGrid, topics.MAP, self._on_map, qos["map"])
        self.create_subscription(TargetDetectionArray, topics.DETECTIONS, self.events.on_detections, qos["detections"])
        self.create_subscription(TaskArray, topics.TASKS, self.events.on_tasks, qos["latched"])
        for agent in scenario.agents():
            ns = agent.namespace
            self.create_subscription(
                Odometry, f"{ns}/{topics.ODOM_THROTTLED}", lambda m, ns=ns: self._on_odom(ns, m), qos["sensor"]
            )
            self.create_subscription(
                BehaviorState, f"{ns}/{topics.BEHAVIOR}", lambda m, ns=ns: self._on_behavior(ns, m), qos["latched"]
            )
            if agent.kind == "biped":
                self.create_subscription(
                    Path, f"{ns}/{topics.FOOTSTEPS}", lambda m, ns=ns: self._on_footsteps(ns, m), qos["latched"]
                )
        self.create_timer(float(period), self._publish)

    def _on_map(self, msg: OccupancyGrid) -> None:
        self.areas = [(r.x_min, r.x_max, r.y_min, r.y_max) for r in partition_teams(grid_from_msg(msg), self.teams)]

    def _on_odom(self, ns: str, msg: Odometry) -> None:
        self.agents[ns] = (cv.odometry_to_arrays(msg)[1], self.agents[ns][1])

    def _on_behavior(self, ns: str, msg: BehaviorState) -> None:
        self.agents[ns] = (self.agents[ns][0], msg.name)

    def _on_footsteps(self, ns: str, msg: Path) -> None:
        self.footholds[ns] = cv.path_to_planar_poses(msg)

    def _publish(self) -> None:
        served = self.events.served_by_victim
        specs = (
            vm.agent_labels(self.agents)
            + vm.team_area_markers(self.areas)
            + vm.victim_markers({vid: (d["position"], vid in served) for vid, d in self.events.found_by_victim.items()})
        )
        for ns, footholds in self.footholds.items():
            specs += vm.footstep_markers(ns, footholds, self.sole)
        stamp = self.get_clock().now().to_msg()
        self.pub.publish(MarkerArray(markers=[Marker(action=Marker.DELETEALL)] + [_marker(stamp, s) for s in specs]))


def _marker(stamp, spec: vm.MarkerSpec) -> Marker:
    marker = Marker(
        header=cv.make_header(stamp, topics.MAP_FRAME),
        ns=spec.ns,
        id=spec.id,
        type=spec.kind,
        action=Marker.ADD,
        pose=cv.make_pose(spec.position, yaw_quaternion(spec.yaw)),
        scale=cv.make_vector3(spec.scale),
        text=spec.text,
        points=[cv.make_point(p) for p in spec.points],
    )
    marker.color.r, marker.color.g, marker.color.b, marker.color.a = spec.color
    return marker


def main(args=None) -> int:
    return run_node(Viewer, "viewer", args)


if __name__ == "__main__":
    sys.exit(main())
