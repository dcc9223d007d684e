"""task_allocator: the ground station (paper Section II.A, Remark 1).

Subscribes /map (transient-local), /coverage (the area seen, from the sim),
/detections and /agent_status; publishes
/tasks (every task and its state), each agent's current task on
``<agent ns>/task`` (latched) and /mission; serves /manage_task (the
commander's add / cancel / pin). The maths is in core.allocator,
core.search_tasks and core.deconfliction; who the agents are in core.station,
what each is sent in core.dispatch.
"""

from __future__ import annotations

import sys

from nav_msgs.msg import OccupancyGrid

from urts_common import topics
from urts_common.conversions import InvalidMessage, check_task, finite_values, point_to_array
from urts_common.coverage_grid import seen_fraction
from urts_common.lean_node import LeanNode
from urts_common.node_main import run_node
from urts_common.parameters import declare_dataclass
from urts_common.rejections import InputRejections
from urts_interfaces.msg import AgentStatus, MissionStatus, TargetDetectionArray, TaskArray
from urts_interfaces.msg import Task as TaskMsg
from urts_interfaces.srv import ManageTask
from urts_planning import conversions
from urts_planning.core.allocator import AllocatorConfig, TaskAllocator
from urts_planning.core.deconfliction import LayerConfig
from urts_planning.core.dispatch import Dispatch
from urts_planning.core.search_tasks import SearchConfig, make_search_tasks
from urts_planning.core.station import StationConfig
from urts_planning.core.tasks import Health


class TaskAllocatorNode(LeanNode):
    def __init__(self, **node_kwargs):
        super().__init__("task_allocator", **node_kwargs)
        station = declare_dataclass(self, StationConfig)
        self.allocator = TaskAllocator(declare_dataclass(self, AllocatorConfig))
        layers = declare_dataclass(self, LayerConfig, prefix="uav_")
        # the search parameters as declared: the scenario replaces some of their values in the roster
        roster = station.roster(declare_dataclass(self, SearchConfig))
        self.search, self.teams = roster.search, roster.teams
        for agent in roster.agents:
            self.allocator.add_agent(agent)
        self.allocator.depots.update(roster.depots)
        self.dispatch = Dispatch(self.allocator, self.search.uav_altitude, layers)
        self.search_generated = False
        self.dirty = False

        qos = topics.qos_profiles()
        self.tasks_pub = self.create_publisher(TaskArray, topics.TASKS, qos["latched"])
        self.mission_pub = self.create_publisher(MissionStatus, topics.MISSION, qos["latched"])
        self.task_pubs = {
            name: self.create_publisher(TaskMsg, f"{name}/{topics.TASK}", qos["latched"])
            for name in self.allocator.agents
        }
        self.create_subscription(OccupancyGrid, topics.MAP, self._on_map, qos["map"])
        self.create_subscription(OccupancyGrid, topics.COVERAGE, self._on_coverage, qos["map"])
        # a detection or status that cannot be used is rejected (urts_common.rejections); the tasks stay as they are
        self.rejections = InputRejections(self)
        self.create_subscription(
            TargetDetectionArray,
            topics.DETECTIONS,
            self.rejections.guard(topics.DETECTIONS, self._on_detections),
            qos["detections"],
        )
        self.create_subscription(
            AgentStatus,
            topics.AGENT_STATUS_ALL,
            self.rejections.guard(topics.AGENT_STATUS_ALL, self._on_status),
            qos["events"],
        )
        self.create_service(ManageTask, topics.MANAGE_TASK, self._on_manage)
        self.create_timer(station.period, self._on_timer)
        self.get_logger().info(f"ground station for {len(self.allocator.agents)} agents in {len(self.teams)} team(s)")

    # --------------------------------------------------------- callbacks
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_map(self, msg: OccupancyGrid) -> None:
        if self.search_generated:
            return  # routes are made once per mission; the planners adapt them to later maps
        try:
            grid = conversions.grid_from_msg(msg)
        except ValueError as exc:
            self.get_logger().error(f"/map ignored: {exc}")
            return
        tasks = make_search_tasks(grid, self.teams, self.search)
        for task in tasks:
            self.allocator.add_task(task)
        self.search_generated = True
        self.get_logger().info(f"{len(tasks)} search tasks over {len(self.teams)} team area(s)")
        self._reassign_and_publish()

    def _on_coverage(self, msg: OccupancyGrid) -> None:
        self.allocator.coverage = seen_fraction(msg.data)

    def _on_detections(self, msg: TargetDetectionArray) -> None:
        for detection in msg.detections:
            if not detection.victim_id:
                raise InvalidMessage("TargetDetection.victim_id is empty")
            finite_values("TargetDetection.position", point_to_array(detection.position))
        created = []
        for detection in msg.detections:
            p = detection.position
            created += self.allocator.on_detection(detection.victim_id, (p.x, p.y, p.z), detection.agent)
        if created:
            self.get_logger().info(f"detection: new tasks {', '.join(created)}")
            self._reassign_and_publish()

    def _on_status(self, msg: AgentStatus) -> None:
        if msg.agent not in self.allocator.agents:
            raise InvalidMessage(f"AgentStatus.agent {msg.agent!r} is not an agent of this mission")
        if msg.health not in set(Health):
            raise InvalidMessage(f"AgentStatus.health {msg.health} of {msg.agent} is not a health value")
        position = finite_values("AgentStatus.pose.position", point_to_array(msg.pose.position))
        finite_values("AgentStatus.task_progress", msg.task_progress)
        dirty = self.allocator.update_agent(
            msg.agent,
            self._now(),
            position=position,
            health=Health(msg.health),
            payload=msg.payload,
            task_id=msg.task_id,
            progress=msg.task_progress,
        )
        if dirty and self.allocator.agents[msg.agent].dropped:
            self.get_logger().warn(f"{msg.agent} is {Health(msg.health).name}: its tasks are reassigned")
            self._reassign_and_publish()  # at once: the 2 s budget for reassignment starts now
        elif dirty:
            self.dirty = True

    def _on_manage(self, request: ManageTask.Request, response: ManageTask.Response) -> ManageTask.Response:
        task_id = request.task.id
        if request.operation == ManageTask.Request.ADD:
            try:
                check_task(request.task, new=True)
                task_id = self.allocator.add_task(conversions.task_from_msg(request.task))
                ok, text = True, f"task {task_id!r} added"
                if request.task.pinned and request.task.agent:
                    ok, text = self.allocator.pin(task_id, request.task.agent)
            except ValueError as exc:
                ok, text = False, str(exc)
        elif request.operation == ManageTask.Request.CANCEL:
            ok, text = self.allocator.cancel(task_id)
        elif request.operation == ManageTask.Request.PIN:
            ok, text = self.allocator.pin(task_id, request.task.agent)
        else:
            ok, text = False, f"unknown operation {request.operation}; use ADD=0, CANCEL=1 or PIN=2"
        if ok:
            self._reassign_and_publish()
        response.success, response.message, response.task_id = ok, text, task_id
        return response

    def _on_timer(self) -> None:
        unavailable = self.allocator.check_timeouts(self._now())
        for name in unavailable:
            agent = self.allocator.agents[name]
            why = agent.health.name if agent.dropped else f"silent for {self.allocator.config.silent_after:g} s"
            self.get_logger().warn(f"{name} is {why}: its tasks are reassigned")
        if unavailable or self.dirty:
            self._reassign_and_publish()
        else:
            self._publish()

    # ------------------------------------------------------------ output
    def _reassign_and_publish(self) -> None:
        self.allocator.reassign()
        self.dirty = False
        self._publish()

    def _publish(self) -> None:
        stamp = self._now()
        self.tasks_pub.publish(conversions.task_array_msg(stamp, self.allocator.tasks.values()))
        self.mission_pub.publish(conversions.mission_msg(stamp, self.allocator.summary(), self.allocator.agents))
        for order in self.dispatch.changed():  # latched: send changes only
            self.task_pubs[order.agent].publish(conversions.order_msg(order))


def main(args=None) -> int:
    return run_node(TaskAllocatorNode, "task_allocator", args)


if __name__ == "__main__":
    sys.exit(main())
