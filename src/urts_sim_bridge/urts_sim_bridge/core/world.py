"""The search-and-rescue world: one simulator class built from a Scenario.

In the spirit of gym-pybullet-drones: one class, its physics options in one
place (:class:`PhysicsOptions`), and the control period decoupled from the
physics step. :meth:`SarWorld.step` advances one control period of
``steps_per_control`` physics steps of ``dt`` with every agent's command held
(zero-order hold); faults on the command path and the wind are evaluated at
every physics step.

World contents (paper Section II): a ground plane over the area [0, size_x]
x [0, size_y] (map frame = pybullet world frame, origin at the area's lower
left corner), static obstacles, victims as small collision-free markers,
and per team one quadrotor (agent 1, on the ground at its spawn) and M-1
bipeds (standing in a crouch at their spawn). Box obstacles are pybullet
boxes; polygon obstacles are the convex hull of their vertices extruded to
their height (the scenario requires convex polygons; split concave ones).

Bipeds have one of two actuations (scenario ``control.biped_actuation``,
docs/sim.md). ``torque``: the command is 12 joint torques, held over the
period like the UAV's thrust and torques. ``servo``: the command is 12 joint
position targets; the joints' position servos (core.biped) track, at every
physics step, a target ramped linearly from the previous period's command to
the new one over the period, with the ramp's slope as target velocity, and
then held until the next command. (Measured with the walking harness: the
walk falls with the targets stepped every 10, 5 or 2 ms; ramped, it walks,
docs/decisions.md.) Command faults add to the torques, or to the position
targets (rad) in servo actuation.

Until controllers answer, every UAV's command is zero (it sits on the
ground); a torque-actuated biped, unpowered, sinks to the ground, and a
servo-actuated one holds its spawn posture.

An agent the scenario disables (``target: agent, kind: disable``) is out of
the run from the first period at or after the fault's start: its motors are
off for good (a UAV keeps only drag and wind and drops, a biped's joints go
free and it collapses), its commands and command faults are ignored, and it
neither sees victims nor adds to the area seen. Its body stays in the world.
The sim bridge also stops its sensor streams (:meth:`SarWorld.disabled`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pybullet

from urts_common.frames import quaternion_from_euler, rotation_from_quaternion
from urts_common.robots import BIPED_JOINT_NAMES, BIPED_MEASUREMENT_NAMES, UAV_COMMAND_NAMES, UAV_MEASUREMENT_NAMES
from urts_common.urdf import biped_urdf, quadrotor_urdf

from .biped import Biped, FootContact
from .faults import AgentFaults, ChannelFault
from .occupancy import OccupancyGrid, rasterize
from .perception import ConeFootprint, Detection, SectorFootprint, VictimDetector
from .quadrotor import Quadrotor
from .rigid import BodyState
from .seen_area import SeenArea
from .wind import WindField

VICTIM_MARKER_RADIUS = 0.15
#: Collision-filter bit that only obstacles carry, so line-of-sight rays ignore agents and the ground.
OBSTACLE_GROUP = 2
#: pybullet's most rays per rayTestBatch call
RAY_BATCH = 16384
GROUND_FRICTION = 1.0
#: A disabled UAV's thrust and torques
MOTORS_OFF = [0.0, 0.0, 0.0, 0.0]


@dataclass(frozen=True)
class UavMeasurement:
    """A UAV's y(t_k) in the odometry's terms: world position, orientation (quaternion x y z w), world linear
    velocity, angular velocity in world axes (the odometry message rotates it into the body)."""

    position: np.ndarray
    orientation: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray


@dataclass(frozen=True)
class JointMeasurement:
    """A biped's y(t_k): joint positions and velocities in BIPED_JOINT_NAMES order."""

    position: np.ndarray
    velocity: np.ndarray


@dataclass(frozen=True)
class PhysicsOptions:
    """Physics settings; the scenario's ``physics`` block fills the first four.

    ``sleep_unpowered_bipeds``: a biped whose applied joint torques are all
    zero, or whose servo targets do not change, may be put to sleep by Bullet
    once it has been at rest for 2 s (Bullet's deactivation time); a sleeping
    body costs nothing per step. Any non-zero torque or changed target wakes
    it at the start of the next control period, and a moving body touching it
    wakes it too, so moving robots never sleep.
    """

    dt: float = 0.001
    steps_per_control: int = 10
    gravity: float = 9.81
    solver_iterations: int = 50
    sleep_unpowered_bipeds: bool = True

    @property
    def control_period(self) -> float:
        return self.dt * self.steps_per_control


class Agent:
    """One agent of the world: its body, its faults and its held command.

    ``servo``: a servo-actuated biped; its command is joint position targets (ActuatorCommand.positions), the
    spawn posture until a first one is set, and ``servo_reached`` is the target its ramp ended on last period.
    ``disabled_from_step``: the first control period it is disabled in (None: never); ``powered`` turns false
    when that period is stepped.
    """

    def __init__(self, spec, body, faults: AgentFaults, footprint, disabled_from_step: int | None = None):
        self.spec = spec
        self.disabled_from_step = disabled_from_step
        self.powered = True
        self.body = body
        self.faults = faults
        self.footprint = footprint
        self.is_uav = isinstance(body, Quadrotor)
        self.servo = not self.is_uav and body.actuation == "servo"
        self.command_names = UAV_COMMAND_NAMES if self.is_uav else tuple(BIPED_JOINT_NAMES)
        self.command_field = "positions" if self.servo else "effort"
        self.measurement_names = UAV_MEASUREMENT_NAMES if self.is_uav else BIPED_MEASUREMENT_NAMES
        self.command = body.spawn_posture.copy() if self.servo else np.zeros(len(self.command_names))
        self.servo_reached = self.command.copy()

    @property
    def namespace(self) -> str:
        return self.spec.namespace


class SarWorld:
    """pybullet DIRECT world of the scenario's area, obstacles, victims and teams."""

    def __init__(self, scenario, options: PhysicsOptions | None = None):
        physics = scenario.physics
        self.options = options or PhysicsOptions(
            dt=physics.dt,
            steps_per_control=physics.steps_per_control,
            gravity=physics.gravity,
            solver_iterations=physics.solver_iterations,
        )
        self.scenario = scenario
        self.client = pybullet.connect(pybullet.DIRECT)
        self._configure_physics()
        for obstacle in scenario.obstacles:
            self._add_obstacle(obstacle)
        for victim in scenario.victims:
            self._add_victim_marker(victim.position)
        self.agents: dict[str, Agent] = {}
        self._wind: dict[str, WindField] = {}
        for spec in scenario.agents():
            self.agents[spec.namespace] = self._spawn(spec)
            if spec.kind == "uav":
                w = scenario.wind
                self._wind[spec.namespace] = WindField(
                    w.mean, w.gust_amplitude, w.gust_period, scenario.seed, spec.team
                )
        self.detector = VictimDetector({v.id: v.position for v in scenario.victims}, self.line_of_sight)
        self.step_index = 0
        self._grid: OccupancyGrid | None = None
        self._seen: SeenArea | None = None
        self._links: dict[str, tuple[str, list[str]]] = {}

    # ------------------------------------------------------------- building

    def _configure_physics(self) -> None:
        o, c = self.options, self.client
        pybullet.setGravity(0.0, 0.0, -o.gravity, physicsClientId=c)
        pybullet.setPhysicsEngineParameter(
            fixedTimeStep=o.dt, numSolverIterations=o.solver_iterations, numSubSteps=0, physicsClientId=c
        )
        plane = pybullet.createCollisionShape(pybullet.GEOM_PLANE, physicsClientId=c)
        self.ground = pybullet.createMultiBody(0.0, plane, physicsClientId=c)
        pybullet.changeDynamics(self.ground, -1, lateralFriction=GROUND_FRICTION, physicsClientId=c)

    def _add_obstacle(self, obstacle) -> int:
        c = self.client
        if obstacle.kind == "box":
            half = [0.5 * obstacle.size[0], 0.5 * obstacle.size[1], 0.5 * obstacle.height]
            shape = pybullet.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half, physicsClientId=c)
            position = [obstacle.center[0], obstacle.center[1], 0.5 * obstacle.height]
            orientation = pybullet.getQuaternionFromEuler([0.0, 0.0, obstacle.yaw])
        else:
            ring = [[x, y, 0.0] for x, y in obstacle.vertices] + [[x, y, obstacle.height] for x, y in obstacle.vertices]
            # A mesh given by vertices only is built as their convex hull: the extruded convex polygon.
            shape = pybullet.createCollisionShape(pybullet.GEOM_MESH, vertices=ring, physicsClientId=c)
            position, orientation = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]
        body = pybullet.createMultiBody(0.0, shape, -1, position, orientation, physicsClientId=c)
        pybullet.changeDynamics(body, -1, lateralFriction=GROUND_FRICTION, physicsClientId=c)
        pybullet.setCollisionFilterGroupMask(body, -1, 1 | OBSTACLE_GROUP, -1, physicsClientId=c)
        return body

    def _add_victim_marker(self, position) -> None:
        visual = pybullet.createVisualShape(
            pybullet.GEOM_SPHERE, radius=VICTIM_MARKER_RADIUS, rgbaColor=[1, 0, 0, 1], physicsClientId=self.client
        )
        pybullet.createMultiBody(
            0.0, -1, visual, [position[0], position[1], VICTIM_MARKER_RADIUS], physicsClientId=self.client
        )

    def _spawn(self, spec) -> Agent:
        x, y, yaw = spec.spawn
        if spec.kind == "uav":
            body = Quadrotor(self.client, spec.params, [x, y, Quadrotor.resting_height() + 1e-3], yaw)
            footprint = ConeFootprint(np.radians(spec.sensor.half_angle_deg), spec.sensor.max_range)
            names = (UAV_MEASUREMENT_NAMES, UAV_COMMAND_NAMES)
        else:
            actuation = self.scenario.control.biped_actuation
            # A servo holding an unchanged target on a body at rest changes nothing either: it may sleep too,
            # and any change of target wakes it (SarWorld.step).
            may_sleep = self.options.sleep_unpowered_bipeds
            body = Biped(self.client, spec.params, (x, y), yaw, may_sleep=may_sleep, actuation=actuation)
            footprint = SectorFootprint(spec.sensor.range, np.radians(spec.sensor.fov_deg))
            names = (BIPED_MEASUREMENT_NAMES, tuple(BIPED_JOINT_NAMES))
        faults = [
            ChannelFault(f.target, tuple(f.channels), f.profile) for f in self.scenario.faults_for(spec.namespace)
        ]
        disabled_at = self.scenario.disabled_at(spec.namespace)
        # the first period whose t_k is not before the fault's start (1e-9: a start on a period's float stamp)
        first_step = None if disabled_at is None else math.ceil(disabled_at / self.options.control_period - 1e-9)
        return Agent(spec, body, AgentFaults(names[0], names[1], faults), footprint, first_step)

    # ------------------------------------------------------------- stepping

    @property
    def time(self) -> float:
        """Sim time t_k (s) at the start of the control period in progress."""
        return self.step_index * self.options.control_period

    def disabled(self, namespace: str) -> bool:
        """Whether the agent is out of the run at t_k (a scenario ``disable`` fault): no motors, no sensing."""
        first = self.agents[namespace].disabled_from_step
        return first is not None and self.step_index >= first

    def set_command(self, namespace: str, command: Sequence[float]) -> None:
        """The command held over the coming control period(s), in the agent's command order."""
        agent = self.agents[namespace]
        command = np.asarray(command, dtype=float)
        if command.shape != agent.command.shape:
            raise ValueError(
                f"{namespace}: command needs {len(agent.command_names)} values ({', '.join(agent.command_names)})"
            )
        agent.command = command

    def step(self) -> None:
        """Advance one control period with the held commands (servo bipeds: ramped targets, module docstring)."""
        o = self.options
        t0 = self.time
        for agent in self.agents.values():
            if agent.powered and self.disabled(agent.namespace):
                agent.powered = False
                if not agent.is_uav:
                    agent.body.go_limp()
        powered = [a for a in self.agents.values() if a.powered]
        unpowered_uavs = [a for a in self.agents.values() if a.is_uav and not a.powered]
        torque_driven = [a for a in powered if not a.servo]
        servo_driven = [a for a in powered if a.servo]
        # Without command faults the saturated input is constant over the period: compute it once.
        held = {
            a.namespace: a.body.saturate(a.command).tolist() for a in torque_driven if not a.faults.affects_commands
        }
        if o.sleep_unpowered_bipeds:
            for agent in torque_driven:
                if not agent.is_uav and (agent.namespace not in held or any(held[agent.namespace])):
                    agent.body.wake_up()
        ramps = {a.namespace: (a.servo_reached, a.command - a.servo_reached) for a in servo_driven}
        if o.sleep_unpowered_bipeds:
            for agent in servo_driven:
                if ramps[agent.namespace][1].any() or agent.faults.affects_commands:
                    agent.body.wake_up()
        for sub in range(o.steps_per_control):
            t = t0 + sub * o.dt
            fraction = (sub + 1) / o.steps_per_control
            for agent in servo_driven:
                start, change = ramps[agent.namespace]
                target = start + fraction * change
                if agent.faults.affects_commands:
                    target = agent.faults.command(t, target)
                agent.body.apply_servo_targets(target, change / o.control_period)
            for agent in torque_driven:
                ns = agent.namespace
                u = held.get(ns)
                if u is None:
                    u = agent.body.saturate(agent.faults.command(t, agent.command)).tolist()
                if agent.is_uav:
                    agent.body.apply_saturated(u, self._wind[ns].force(t))
                else:
                    agent.body.apply_saturated(u)
            for agent in unpowered_uavs:
                agent.body.apply_saturated(MOTORS_OFF, self._wind[agent.namespace].force(t))
            pybullet.stepSimulation(physicsClientId=self.client)
        for agent in servo_driven:
            agent.servo_reached = agent.command.copy()
        self.step_index += 1

    # ------------------------------------------------------------- sensing

    def odom(self, namespace: str) -> BodyState:
        """Ground truth of the agent's base (Assumption 2.1): never faulted."""
        return self.agents[namespace].body.state()

    def measurement(self, namespace: str) -> np.ndarray:
        """Measurement vector y(t_k) for the controller, with sensor faults (eq. (10))."""
        agent = self.agents[namespace]
        return agent.faults.measurement(self.time, agent.body.measurement())

    def measured(self, namespace: str) -> UavMeasurement | JointMeasurement:
        """y(t_k) (faults included) as its message carries it: a UAV's as an odometry, a biped's joints."""
        y = self.measurement(namespace)
        if not self.agents[namespace].is_uav:
            n = len(BIPED_JOINT_NAMES)
            return JointMeasurement(y[:n], y[n:])
        position, euler, velocity, body_rates = np.split(y, 4)  # UAV_MEASUREMENT_NAMES: 3 + 3 + 3 + 3
        orientation = quaternion_from_euler(*euler)
        return UavMeasurement(position, orientation, velocity, rotation_from_quaternion(orientation) @ body_rates)

    def contact(self, namespace: str) -> FootContact:
        agent = self.agents[namespace]
        if agent.is_uav:
            raise ValueError(f"{namespace} is a UAV: it has no feet")
        return agent.body.contact()

    def detect(self) -> list[Detection]:
        """Victims seen for the first time now, by any agent."""
        found = []
        for agent in self.agents.values():
            if self.disabled(agent.namespace):
                continue
            s = agent.body.state()
            found += self.detector.observe(self.time, agent.namespace, s.position, s.rotation, agent.footprint)
        return found

    def link_poses(self, namespace: str) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """(URDF link name, position, quaternion x y z w) of each link of the agent's body after its root, in
        the root link's frame (the base: its inertial frame is the link frame), for /tf."""
        body, c = self.agents[namespace].body.body, self.client
        names = self._link_names(namespace)[1]
        if not names:
            return []
        base = pybullet.invertTransform(*pybullet.getBasePositionAndOrientation(body, physicsClientId=c))
        states = pybullet.getLinkStates(body, list(range(len(names))), computeForwardKinematics=True, physicsClientId=c)
        poses = []
        for name, state in zip(names, states):
            position, orientation = pybullet.multiplyTransforms(*base, state[4], state[5])
            poses.append((name, np.array(position), np.array(orientation)))
        return poses

    def robot_description(self, namespace: str) -> str:
        """The URDF of the agent's body, as loaded (``robot_description``)."""
        spec = self.agents[namespace].spec
        return quadrotor_urdf(spec.params) if spec.kind == "uav" else biped_urdf(spec.params)

    def root_link(self, namespace: str) -> str:
        """The URDF name of the agent body's root link."""
        return self._link_names(namespace)[0]

    def _link_names(self, namespace: str) -> tuple[str, list[str]]:
        """(root link, the other links in pybullet's joint order) of the agent's body, as its URDF names them."""
        if namespace not in self._links:
            body, c = self.agents[namespace].body.body, self.client
            root = pybullet.getBodyInfo(body, physicsClientId=c)[0].decode()
            self._links[namespace] = (
                root,
                [
                    pybullet.getJointInfo(body, j, physicsClientId=c)[12].decode()
                    for j in range(pybullet.getNumJoints(body, physicsClientId=c))
                ],
            )
        return self._links[namespace]

    def observe_area(self) -> SeenArea:
        """Coverage (issue 11): every agent's footprint now, added to the area seen so far."""
        if self._seen is None:
            self._seen = SeenArea(self.occupancy_grid(), self.lines_of_sight)
        for agent in self.agents.values():
            if self.disabled(agent.namespace):
                continue
            s = agent.body.state()
            self._seen.observe(s.position, s.rotation, agent.footprint)
        return self._seen

    def line_of_sight(self, a: np.ndarray, b: np.ndarray) -> bool:
        """True when the segment a-b meets no obstacle (agents, markers and the ground do not block)."""
        return bool(self.lines_of_sight(a, np.atleast_2d(b))[0])

    def lines_of_sight(self, sensor: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """(N,) bool: no obstacle on the segment from ``sensor`` to each of ``targets`` (N, 3)."""
        clear = np.ones(len(targets), dtype=bool)
        for start in range(0, len(targets), RAY_BATCH):
            chunk = targets[start : start + RAY_BATCH].tolist()
            hits = pybullet.rayTestBatch(
                [sensor.tolist()] * len(chunk), chunk, collisionFilterMask=OBSTACLE_GROUP, physicsClientId=self.client
            )
            clear[start : start + len(chunk)] = [hit[0] == -1 for hit in hits]  # only obstacles are in OBSTACLE_GROUP
        return clear

    def occupancy_grid(self) -> OccupancyGrid:
        if self._grid is None:
            area = self.scenario.area
            footprints = [ob.footprint() for ob in self.scenario.obstacles]
            self._grid = rasterize(area.size_x, area.size_y, area.map_resolution, footprints)
        return self._grid

    def close(self) -> None:
        if self.client is not None and pybullet.isConnected(self.client):
            pybullet.disconnect(self.client)
        self.client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
