"""The sim bridge's publishers: what the world (core.world.SarWorld) shows, converted and published on its topics.

No policy here: the node decides when (its lockstep loop, core.cadence), this module only converts the world's
values (urts_sim_bridge.conversions) and publishes them.
"""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from urts_common import topics
from urts_common.conversions import make_occupancy_grid
from urts_interfaces.msg import ContactState, TargetDetectionArray
from urts_sim_bridge import conversions as sim_messages

_CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)


class WorldStreams:
    """The publishers of ``world`` on ``node``.

    Parameters
    ----------
    node : rclpy.node.Node
        The sim bridge.
    world : core.world.SarWorld
        What is published.
    links : dict
        Each agent's best-effort link (core.links.DegradedLink) its throttled odometry goes through.
    joins : callable
        ``joins(ns)``: the event callbacks of an agent's lockstep streams (odom, measurement), told of new subscribers.
    """

    def __init__(self, node, world, links, joins):
        self.world, self.links = world, links
        qos = topics.qos_profiles()
        publisher = node.create_publisher
        self.clock = publisher(Clock, topics.CLOCK, _CLOCK_QOS)
        self.map = publisher(OccupancyGrid, topics.MAP, qos["map"])
        self.coverage = publisher(OccupancyGrid, topics.COVERAGE, qos["map"])
        self.tf = publisher(TFMessage, topics.TF, qos["tf"])
        self.tf_static = publisher(TFMessage, topics.TF_STATIC, qos["tf_static"])
        self.detections = publisher(TargetDetectionArray, topics.DETECTIONS, qos["detections"])
        self.diagnostics = publisher(DiagnosticArray, topics.DIAGNOSTICS, qos["events"])
        self.descriptions, self.odom, self.throttled_odom, self.measurement, self.contact = {}, {}, {}, {}, {}
        self.planning_odom = {}
        for ns, agent in world.agents.items():
            self.descriptions[ns] = publisher(String, f"{ns}/{topics.ROBOT_DESCRIPTION}", qos["latched"])
            # odom and contact are reliable (best-effort readers still match): a biped controller's balance
            # stabilizer answers t_k only once it has both of t_k
            self.odom[ns] = publisher(Odometry, f"{ns}/{topics.ODOM}", qos["lockstep"], event_callbacks=joins(ns))
            self.throttled_odom[ns] = publisher(Odometry, f"{ns}/{topics.ODOM_THROTTLED}", qos["sensor"])
            self.planning_odom[ns] = publisher(Odometry, f"{ns}/{topics.ODOM_PLANNING}", qos["lockstep"])
            kind = Odometry if agent.is_uav else JointState
            self.measurement[ns] = publisher(
                kind, f"{ns}/{topics.MEASUREMENT}", qos["lockstep"], event_callbacks=joins(ns)
            )
            if not agent.is_uav:
                self.contact[ns] = publisher(ContactState, f"{ns}/{topics.CONTACT}", qos["lockstep"])

    def period(self, stamp_ns: int, clock: bool, throttled_odom: bool, planning_odom: bool) -> list:
        """Everything the world shows at t_k (/clock too when ``clock``, each agent's throttled odometry when
        ``throttled_odom``, its planning odometry when ``planning_odom``); returns the victims seen for the first
        time (core.perception.Detection)."""
        stamp, world = sim_messages.stamp(stamp_ns), self.world
        # What a controller answers t_k with goes out first, the bipeds' (the slowest answers) before the UAVs':
        # each publish wakes its readers, and on two busy cores the last controller to get its inputs is the one
        # the lockstep waits for. The grid's streams, which no answer of t_k waits for, follow.
        live = [(ns, agent) for ns, agent in world.agents.items() if not world.disabled(ns)]
        odometry = {ns: sim_messages.odometry(stamp, ns, world.odom(ns)) for ns, _ in live}
        for ns, agent in sorted(live, key=lambda item: item[1].is_uav):
            if not agent.is_uav:
                self.odom[ns].publish(odometry[ns])
                self.contact[ns].publish(sim_messages.contact_state(stamp, world.contact(ns)))
            self.measurement[ns].publish(sim_messages.measurement(stamp, ns, agent, world.measured(ns)))
        if clock:
            self.clock.publish(Clock(clock=stamp))
        for ns, agent in live:
            if agent.is_uav:
                self.odom[ns].publish(odometry[ns])
            if planning_odom:
                self.planning_odom[ns].publish(odometry[ns])
            if throttled_odom:
                self.links[ns].send(stamp_ns * 1e-9, odometry[ns])
            for held in self.links[ns].due(stamp_ns * 1e-9):
                self.throttled_odom[ns].publish(held)
        found = world.detect()
        if found:
            self.detections.publish(sim_messages.detections(stamp, found))
        return found

    def fixed(self) -> None:
        """Once: the map, each agent's URDF and its static frames."""
        stamp, world, static = sim_messages.stamp(0), self.world, []
        grid = world.occupancy_grid()
        self.map.publish(make_occupancy_grid(stamp, grid.data, grid.resolution, grid.origin))
        for ns in world.agents:
            self.descriptions[ns].publish(String(data=world.robot_description(ns)))
            static += sim_messages.static_frames(stamp, ns, world.root_link(ns))
        self.tf_static.publish(TFMessage(transforms=static))

    def frames(self, stamp_ns: int) -> None:
        """Every agent's moving frames at t_k on /tf."""
        stamp, world, transforms = sim_messages.stamp(stamp_ns), self.world, []
        for ns in world.agents:
            transforms += sim_messages.moving_frames(
                stamp, ns, world.odom(ns), world.root_link(ns), world.link_poses(ns)
            )
        self.tf.publish(TFMessage(transforms=transforms))

    def area_seen(self, stamp_ns: int, seen) -> None:
        """The area seen so far (core.seen_area.SeenArea) on /coverage."""
        grid = seen.grid
        self.coverage.publish(
            make_occupancy_grid(sim_messages.stamp(stamp_ns), seen.grid_values(), grid.resolution, grid.origin)
        )

    def status(self, stamp_ns: int, rtf: float, enabled: bool, lockstep) -> None:
        """The lockstep's figures (core.lockstep.Lockstep) and the links' on /diagnostics."""
        world = self.world
        self.diagnostics.publish(
            sim_messages.lockstep_status(
                sim_messages.stamp(stamp_ns), world.time, world.step_index, rtf, enabled, lockstep, self.links.values()
            )
        )
