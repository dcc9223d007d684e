"""The scenario file: one YAML, validated whole before anything starts.

``load_scenario(path)`` returns a frozen :class:`Scenario` or raises
:class:`ScenarioError` listing every problem as ``file: field: reason``. The
launcher turns that into exit code 2 with nothing started; the nodes call the
same function on the same file, so there is one parser and one schema. The
reading machinery (``FieldReader``, the error's format) is
``urts_common.validation``, shared with the control simulator's spec.

The annotated default, ``src/urts_bringup/scenarios/default.yaml``, documents
every field. An optional field left empty (null) takes its default; a required
one left empty is a problem, as is a number that is not finite (``.nan``,
``.inf``, an integer too large for a float).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from urts_common import topics
from urts_common.robots import (
    BIPED_JOINT_NAMES,
    BIPED_MEASUREMENT_NAMES,
    BIPED_PRESETS,
    QUADROTOR_PRESETS,
    UAV_COMMAND_NAMES,
    UAV_MEASUREMENT_NAMES,
    BipedParams,
    QuadrotorParams,
    override_ok,
    with_overrides,
)
from urts_common.signals import PROFILE_PARAMS, make_profile, validate_profile
from urts_common.validation import FieldReader, ValidationError, describe, is_finite, is_number, short

AGENT_KINDS = ("uav", "biped")
FAULT_TARGETS = ("sensor", "actuator", "coupling", "agent")
#: Faults on a whole agent (``target: agent``): ``disable`` takes it out of the mission at ``start`` (the sim bridge
#: turns its motors off and ends its sensor streams: a lost agent, docs/sim.md).
AGENT_FAULT_KINDS = ("disable",)
SIGNAL_FAULT_FIELDS = ("agent", "target", "channels", "profile")
AGENT_FAULT_FIELDS = ("agent", "target", "kind", "start")
CONTROL_MODES = ("ftc", "baseline", "none")
#: How a biped's joints are driven (docs/sim.md): servo = the controller sends joint position targets that
#: position servos track at the physics rate; torque = it sends joint torques held over the control period.
BIPED_ACTUATIONS = ("servo", "torque")
#: Wall s the lockstep waits for a controller before it holds the last command. Long enough for a biped's
#: motion planner to plan a long walk under load (the controller waits for its reference, the sim for the
#: controller: urts_motion.core.walk_sequencer); a controller that is gone for good stalls the run either way.
WATCHDOG_S = 5.0
#: Closest two spawn points may be (m): a biped's foot span plus margin.
MIN_SPAWN_SEPARATION = 0.6
#: Largest area side (m) and map (cells) a scenario may ask for: the map is one OccupancyGrid message (int8
#: per cell) that every planner holds, and the paper's three teams along a road fit well within both.
MAX_AREA_SIDE_M = 1000.0
MAX_MAP_CELLS = 4_000_000
#: Physics step range (s) and most physics steps per control period. A finer step or more steps per period
#: only slow the run (pybullet steps dt at a time); a coarser step holds no foot contact. Together they keep
#: the control period (integer ns in the sim bridge) a sane number.
MIN_PHYSICS_DT = 1e-5
MAX_PHYSICS_DT = 0.1
MAX_STEPS_PER_CONTROL = 10_000
#: Most pybullet constraint-solver iterations (a C int there; 50 is the default).
MAX_SOLVER_ITERATIONS = 10_000
#: Thinnest obstacle side or height (m): thinner is no obstacle the map or the physics can hold.
MIN_OBSTACLE_SIZE_M = 0.01
#: How deep ``sum`` fault profiles may nest.
MAX_PROFILE_DEPTH = 8


class ScenarioError(ValidationError):
    """Every problem found in one scenario file: ``ScenarioError(path, [(field, reason), ...])``, one
    ``file: field: reason`` line each (urts_common.validation)."""


# ------------------------------------------------------------------ the model


@dataclass(frozen=True)
class Area:
    """The search-and-rescue area (``area``): a rectangle from the map origin, split among the teams.

    Attributes
    ----------
    size_x, size_y : float
        Its extent along x and y, m (``area.size``; each at most ``MAX_AREA_SIDE_M``).
    map_resolution : float
        The side of one /map cell, m: at most the area's shorter side, and at most ``MAX_MAP_CELLS`` cells in all.
    """

    size_x: float
    size_y: float
    map_resolution: float


@dataclass(frozen=True)
class Physics:
    """The simulation's steps and world (``physics``): the sim bridge steps pybullet ``dt`` at a time and, in
    lockstep, the controllers once a ``control_period``.

    Attributes
    ----------
    dt : float
        The physics step, s (``MIN_PHYSICS_DT`` .. ``MAX_PHYSICS_DT``).
    control_period : float
        The controllers' period, s: a whole number of physics steps, at most ``MAX_STEPS_PER_CONTROL``.
    watchdog_s : float
        Wall-clock s the lockstep waits for every controller before it holds the last command
        (``physics.watchdog``; ``WATCHDOG_S`` by default).
    gravity : float
        Gravitational acceleration, m/s^2, along -z.
    solver_iterations : int
        pybullet constraint-solver iterations per step (foot contact quality), at most ``MAX_SOLVER_ITERATIONS``.
    """

    dt: float
    control_period: float
    watchdog_s: float
    gravity: float
    solver_iterations: int

    @property
    def steps_per_control(self) -> int:
        return int(round(self.control_period / self.dt))


@dataclass(frozen=True)
class Wind:
    """Force on each UAV (N, map frame): mean plus sinusoidal gusts of random phase."""

    mean: tuple[float, float, float]
    gust_amplitude: tuple[float, float, float]
    gust_period: float


@dataclass(frozen=True)
class UavSensor:
    """A UAV's downward camera (its ``sensor``), fixed to the body: it sees a victim inside a cone about the
    body's -z axis, which tilts with the UAV, when no obstacle blocks the ray (urts_sim_bridge.core.perception).

    Attributes
    ----------
    half_angle_deg : float
        The cone's half-angle, deg (below 90).
    max_range : float
        The longest slant range to a victim it sees, m.
    """

    half_angle_deg: float
    max_range: float


@dataclass(frozen=True)
class BipedSensor:
    """A biped's forward sensor at its pelvis (its ``sensor``): it sees a victim inside a horizontal sector
    centred on the pelvis heading.

    Attributes
    ----------
    range : float
        The longest horizontal distance at which it sees a victim, m.
    fov_deg : float
        The sector's full angle, deg (at most 360: all around).
    """

    range: float
    fov_deg: float


@dataclass(frozen=True)
class AgentSpec:
    namespace: str
    kind: str
    team: int
    index: int
    spawn: tuple[float, float, float]  # x, y, yaw (m, m, rad) in the map frame
    params: QuadrotorParams | BipedParams
    sensor: UavSensor | BipedSensor
    flight_altitude: float = 0.0  # UAV only
    field: str = ""  # where it was declared in the file, for messages


@dataclass(frozen=True)
class Team:
    index: int
    uav: AgentSpec
    bipeds: tuple[AgentSpec, ...]
    #: x, y (m, map frame) where the team's bipeds get supplies; None: the first biped's spawn point
    depot_position: tuple[float, float] | None = None

    @property
    def agents(self) -> tuple[AgentSpec, ...]:
        return (self.uav,) + self.bipeds

    @property
    def depot(self) -> tuple[float, float] | None:
        """Where the bipeds get supplies: the scenario's ``depot``, or the first biped's spawn (free ground
        the path planner has seen a biped stand on); None for a team without bipeds."""
        if self.depot_position is not None:
            return self.depot_position
        return tuple(self.bipeds[0].spawn[:2]) if self.bipeds else None


@dataclass(frozen=True)
class Obstacle:
    kind: str  # box | polygon
    height: float
    center: tuple[float, float] = (0.0, 0.0)
    size: tuple[float, float] = (0.0, 0.0)
    yaw: float = 0.0
    vertices: tuple[tuple[float, float], ...] = ()

    def footprint(self) -> tuple[tuple[float, float], ...]:
        """Corner points in the map frame (the polygon's own vertices)."""
        if self.kind == "polygon":
            return self.vertices
        hx, hy = self.size[0] / 2, self.size[1] / 2
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return tuple(
            (self.center[0] + c * x - s * y, self.center[1] + s * x + c * y)
            for x, y in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))
        )

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        """Point inside the (convex) footprint grown by ``margin``."""
        pts = self.footprint()
        n = len(pts)
        area2 = sum(pts[i][0] * pts[(i + 1) % n][1] - pts[(i + 1) % n][0] * pts[i][1] for i in range(n))
        sign = 1.0 if area2 > 0 else -1.0
        for i in range(n):
            (x0, y0), (x1, y1) = pts[i], pts[(i + 1) % n]
            edge = math.hypot(x1 - x0, y1 - y0)
            if edge == 0.0:  # corners that coincide (a box thinner than a float can tell apart) bound nothing
                continue
            cross = sign * ((x1 - x0) * (y - y0) - (y1 - y0) * (x - x0)) / edge
            if cross < -margin:
                return False
        return True


@dataclass(frozen=True)
class Victim:
    """A victim to find (``victims``), inside the area and outside every obstacle.

    Attributes
    ----------
    id : str
        Its name in detections and reports (``victim_<n>`` by default, unique in the scenario).
    position : tuple of float
        Its x, y in the map frame, m.
    """

    id: str
    position: tuple[float, float]


@dataclass(frozen=True)
class FaultSpec:
    """A fault or disturbance the sim bridge adds to one agent's signals (paper eqs. (10)-(11)).

    Attributes
    ----------
    agent : str
        The agent's namespace, e.g. ``/team_1/uav``.
    target : str
        ``sensor`` (added to its measurement), ``actuator`` (added to its command) or ``coupling``
        (communication interference, added to its command).
    channels : tuple of int
        Indices into that measurement or command vector (``fault_channel_names``), none twice.
    profile : dict
        The signal added to each channel over sim time: ``kind`` and its parameters (urts_common.signals),
        finite over the whole run.
    """

    agent: str
    target: str
    channels: tuple[int, ...]
    profile: dict[str, Any]


@dataclass(frozen=True)
class AgentDisable:
    """A ``target: agent, kind: disable`` fault: the agent is out of the mission from ``start`` (sim s) on."""

    agent: str
    start: float


@dataclass(frozen=True)
class Links:
    """Degraded best-effort links (issue 13, item 4; the sim applies them: urts_sim_bridge.core.links).

    Attributes
    ----------
    drop : float
        Probability that a message of a best-effort stream is lost, in [0, 1).
    delay : float
        Sim seconds each kept message is held, at most ``MAX_LINK_DELAY_S``.
    """

    drop: float = 0.0
    delay: float = 0.0

    @property
    def nominal(self) -> bool:
        return self.drop == 0.0 and self.delay == 0.0


@dataclass(frozen=True)
class Control:
    """How the agents are controlled (``control``).

    Attributes
    ----------
    mode : str
        ``ftc`` (the H-infinity observer-based FL-PID fault-tolerant controller), ``baseline`` (the same without
        the fault states) or ``none`` (zero commands).
    biped_actuation : str
        ``servo`` (joint position targets, tracked by position servos at the physics rate) or ``torque`` (joint
        torques held over the control period): ``BIPED_ACTUATIONS``.
    """

    mode: str
    biped_actuation: str = "servo"


@dataclass(frozen=True)
class Scenario:
    path: str
    name: str
    seed: int
    duration: float
    area: Area
    physics: Physics
    wind: Wind
    control: Control
    teams: tuple[Team, ...]
    obstacles: tuple[Obstacle, ...]
    victims: tuple[Victim, ...]
    faults: tuple[FaultSpec, ...]
    disables: tuple[AgentDisable, ...] = ()
    links: Links = Links()

    def agents(self) -> list[AgentSpec]:
        return [a for team in self.teams for a in team.agents]

    def agent(self, namespace: str) -> AgentSpec:
        for a in self.agents():
            if a.namespace == namespace:
                return a
        raise KeyError(namespace)

    def faults_for(self, namespace: str) -> list[FaultSpec]:
        return [f for f in self.faults if f.agent == namespace]

    def disabled_at(self, namespace: str) -> float | None:
        """Sim time from which the agent is disabled, or None if it never is."""
        return next((d.start for d in self.disables if d.agent == namespace), None)


# ------------------------------------------------------------------ validation

TOP_FIELDS = (
    "name",
    "seed",
    "duration",
    "area",
    "physics",
    "wind",
    "control",
    "teams",
    "obstacles",
    "victims",
    "faults",
    "links",
)
#: A held message older than this is no message to a node that plans on it (sim s).
MAX_LINK_DELAY_S = 5.0


def default_scenario_path() -> str:
    """The shipped, annotated default scenario (source tree or colcon share dir)."""
    here = Path(__file__).resolve()
    src_tree = here.parents[2] / "urts_bringup" / "scenarios" / "default.yaml"
    if src_tree.exists():
        return str(src_tree)
    try:
        from ament_index_python.packages import get_package_share_directory

        return os.path.join(get_package_share_directory("urts_bringup"), "default.yaml")
    except Exception as exc:  # pragma: no cover - only without both layouts
        raise FileNotFoundError("cannot find the default scenario (urts_bringup)") from exc


def load_scenario(path) -> Scenario:
    """Read and validate one scenario file; raise ScenarioError with every problem."""
    path = str(path)
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ScenarioError(path, [("", f"cannot read the file: {exc.strerror or exc}")]) from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(path, [("", f"not a text file: byte {exc.start} is not UTF-8")]) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        reason = getattr(exc, "problem", None) or str(exc)
        raise ScenarioError(path, [("", f"YAML syntax error at {where}{reason}")]) from None
    except RecursionError:
        raise ScenarioError(path, [("", "YAML nested too deeply to read")]) from None
    if data is None:
        raise ScenarioError(path, [("", "the file is empty; see src/urts_bringup/scenarios/default.yaml")])
    return parse_scenario(data, path)


def parse_scenario(data, path: str = "<scenario>") -> Scenario:
    r = FieldReader()
    top = r.mapping(data, "", TOP_FIELDS)
    if top is None:
        r.raise_problems(ScenarioError, path)

    name = r.string(top, "name", "", default="unnamed")
    seed = r.integer(top, "seed", "", default=0, minimum=0)
    duration = r.number(top, "duration", "", default=120.0, positive=True)
    area = _area(r, top)
    physics = _physics(r, top)
    wind = _wind(r, top, physics.dt)
    control_node = r.mapping(top.get("control", {}), "control", ("mode", "biped_actuation"))
    control = Control(
        mode=r.string(control_node, "mode", "control", default="ftc", choices=CONTROL_MODES) or "ftc",
        biped_actuation=r.string(control_node, "biped_actuation", "control", default="servo", choices=BIPED_ACTUATIONS)
        or "servo",
    )
    before_teams = len(r.problems)
    teams = _teams(r, top)
    teams_valid = len(r.problems) == before_teams
    obstacles = _obstacles(r, top)
    victims = _victims(r, top)
    agents = [a for t in teams for a in t.agents]
    faults, disables = _faults(r, top, {a.namespace: a.kind for a in agents}, teams_valid, duration or 120.0)
    links = _links(r, top)

    if area is not None:
        _check_geometry(r, area, teams, obstacles, victims)
    r.raise_problems(ScenarioError, path)
    return Scenario(
        path=path,
        name=name,
        seed=seed,
        duration=duration,
        area=area,
        physics=physics,
        wind=wind,
        control=control,
        teams=tuple(teams),
        obstacles=tuple(ob for _, ob in obstacles),
        victims=tuple(v for _, v in victims),
        faults=tuple(faults),
        disables=tuple(disables),
        links=links,
    )


def _links(r: FieldReader, top: dict) -> Links:
    node = r.mapping(top.get("links", {}), "links", ("drop", "delay"))
    drop = r.number(node, "drop", "links", default=Links.drop, nonnegative=True)
    if drop is not None and drop >= 1.0:
        r.problem("links.drop", f"must be below 1 (a probability; 1 loses every message), got {drop:g}")
        drop = None
    delay = r.number(node, "delay", "links", default=Links.delay, nonnegative=True)
    if delay is not None and delay > MAX_LINK_DELAY_S:
        r.problem("links.delay", f"must be at most {MAX_LINK_DELAY_S:g} s, got {delay:g}")
        delay = None
    return Links(drop=Links.drop if drop is None else drop, delay=Links.delay if delay is None else delay)


def _area(r: FieldReader, top: dict) -> Area | None:
    node = r.get(top, "area", "")
    if node is None:
        return None
    node = r.mapping(node, "area", ("size", "map_resolution"))
    size = r.vector(node, "size", "area", 2, positive=True)
    res = r.number(node, "map_resolution", "area", default=0.1, positive=True)
    if size is None or res is None:
        return None
    if max(size) > MAX_AREA_SIDE_M:
        r.problem("area.size", f"{list(size)} m: a side may be at most {MAX_AREA_SIDE_M:g} m")
        return None
    if res > min(size):
        r.problem(
            "area.map_resolution",
            f"{res:g} m is coarser than the area ({size[0]:g} x {size[1]:g} m): "
            f"a map cell may be at most the area's shorter side",
        )
        return None
    nx, ny = size[0] / res, size[1] / res  # a tiny resolution overflows these to inf, which math.ceil refuses
    cells = math.ceil(nx) * math.ceil(ny) if math.isfinite(nx * ny) else math.inf
    if cells > MAX_MAP_CELLS:
        count = f"{cells:,}" if math.isfinite(cells) else "too many"
        r.problem(
            "area.map_resolution",
            f"{res:g} m gives a map of {count} cells over {size[0]:g} x {size[1]:g} m; "
            f"at most {MAX_MAP_CELLS:,} (a coarser resolution or a smaller area)",
        )
        return None
    return Area(size_x=size[0], size_y=size[1], map_resolution=res)


def _physics(r: FieldReader, top: dict) -> Physics:
    node = r.mapping(
        top.get("physics", {}), "physics", ("dt", "control_period", "watchdog", "gravity", "solver_iterations")
    )
    dt = r.number(node, "dt", "physics", default=0.001, positive=True)
    if dt is not None and not MIN_PHYSICS_DT <= dt <= MAX_PHYSICS_DT:
        r.problem("physics.dt", f"must be {MIN_PHYSICS_DT:g} .. {MAX_PHYSICS_DT:g} s, got {dt:g}")
        dt = None
    period = r.number(node, "control_period", "physics", default=0.01, positive=True)
    if dt is not None and period is not None:
        _check_steps_per_control(r, dt, period)
    return Physics(
        dt=dt or 0.001,
        control_period=period or 0.01,
        watchdog_s=r.number(node, "watchdog", "physics", default=WATCHDOG_S, positive=True) or WATCHDOG_S,
        gravity=r.number(node, "gravity", "physics", default=9.81, positive=True) or 9.81,
        solver_iterations=r.integer(
            node, "solver_iterations", "physics", default=50, minimum=1, maximum=MAX_SOLVER_ITERATIONS
        )
        or 50,
    )


def _check_steps_per_control(r: FieldReader, dt: float, period: float) -> None:
    """The control period is a whole number (1 .. MAX_STEPS_PER_CONTROL) of physics steps."""
    steps = period / dt  # may overflow to inf (a huge period): compared below, never rounded
    if steps < 1 - 1e-6:
        r.problem("physics.control_period", f"must be at least physics.dt ({dt:g} s), got {period:g}")
    elif steps > MAX_STEPS_PER_CONTROL:
        r.problem(
            "physics.control_period",
            f"is {steps:.3g} physics steps of {dt:g} s; at most "
            f"{MAX_STEPS_PER_CONTROL:,} (a shorter period or a longer dt)",
        )
    elif abs(steps - round(steps)) > 1e-6:
        r.problem("physics.control_period", f"must be a whole multiple of physics.dt ({dt})")


def _wind(r: FieldReader, top: dict, dt: float) -> Wind:
    """``dt``: the physics step, at which the sim samples the gusts."""
    node = r.mapping(top.get("wind", {}), "wind", ("mean", "gust_amplitude", "gust_period"))
    period = r.number(node, "gust_period", "wind", default=4.0, positive=True)
    if period is not None and period < 2 * dt:
        r.problem("wind.gust_period", f"must be at least two physics steps ({2 * dt:g} s), got {period:g}")
        period = None
    return Wind(
        mean=r.vector(node, "mean", "wind", 3, default=[0, 0, 0]) or (0.0, 0.0, 0.0),
        gust_amplitude=r.vector(node, "gust_amplitude", "wind", 3, default=[0, 0, 0], nonnegative=True)
        or (0.0, 0.0, 0.0),
        gust_period=period or 4.0,
    )


def _model(r: FieldReader, node: dict | None, field: str, kind: str):
    presets = QUADROTOR_PRESETS if kind == "uav" else BIPED_PRESETS
    preset = r.string(node, "model", field, default="default", choices=tuple(presets))
    overrides = r.get(node, "params", field, default={})
    if preset is None:
        return None
    if not isinstance(overrides, dict):
        r.problem(f"{field}.params", f"must be a mapping of model parameters, got {describe(overrides)}")
        return None
    if kind == "biped" and "joint_armature" in overrides:
        r.problem(
            f"{field}.params.joint_armature",
            "pybullet has no rotor-inertia model, so the simulator cannot "
            "honour it (it is a parameter of the standalone control simulator only)",
        )
        return None
    try:
        params = with_overrides(presets[preset], overrides)
    except KeyError as exc:
        r.problem(f"{field}.params.{exc.args[0]}", f"unknown {kind} model parameter")
        return None
    except TypeError as exc:
        r.problem(f"{field}.params", str(exc))
        return None
    for key, value in overrides.items():
        if not override_ok(r, f"{field}.params.{key}", key, value, getattr(presets[preset], key)):
            return None
    return params


def _agent(r: FieldReader, node: dict, field: str, kind: str, team: int, index: int) -> AgentSpec | None:
    uav = kind == "uav"
    allowed = ("type", "spawn", "model", "params", "sensor") + (("flight_altitude",) if uav else ())
    node = r.mapping(node, field, allowed)
    if node is None:
        return None
    spawn = r.vector(node, "spawn", field, 3)
    params = _model(r, node, field, kind)
    sfield = f"{field}.sensor"
    sensor_node = r.mapping(
        node.get("sensor", {}), sfield, ("half_angle_deg", "max_range") if uav else ("range", "fov_deg")
    )
    if uav:
        sensor = UavSensor(
            half_angle_deg=r.number(sensor_node, "half_angle_deg", sfield, default=30.0, positive=True) or 30.0,
            max_range=r.number(sensor_node, "max_range", sfield, default=15.0, positive=True) or 15.0,
        )
        if sensor.half_angle_deg >= 90:
            r.problem(f"{sfield}.half_angle_deg", f"must be below 90 (a downward cone), got {sensor.half_angle_deg}")
    else:
        sensor = BipedSensor(
            range=r.number(sensor_node, "range", sfield, default=3.0, positive=True) or 3.0,
            fov_deg=r.number(sensor_node, "fov_deg", sfield, default=90.0, positive=True) or 90.0,
        )
        if sensor.fov_deg > 360:
            r.problem(f"{sfield}.fov_deg", f"must be at most 360 (all around), got {sensor.fov_deg:g}")
    altitude = r.number(node, "flight_altitude", field, default=5.0, positive=True) if uav else 0.0
    if spawn is None or params is None:
        return None
    ns = topics.uav_namespace(team) if uav else topics.biped_namespace(team, index)
    return AgentSpec(
        namespace=ns,
        kind=kind,
        team=team,
        index=index,
        spawn=spawn,
        params=params,
        sensor=sensor,
        flight_altitude=altitude or 0.0,
        field=field,
    )


def _teams(r: FieldReader, top: dict) -> list[Team]:
    """Each team is one UAV (agent 1) and M-1 bipeds (agents 2..M), paper Section II."""
    teams = []
    for j, node in enumerate(r.sequence(top, "teams", "", nonempty=True), start=1):
        field = f"teams[{j - 1}]"
        node = r.mapping(node, field, ("agents", "depot"))
        depot = r.vector(node, "depot", field, 2, default=None)
        uav, bipeds = None, []
        entries = r.sequence(node, "agents", field, nonempty=True) if node is not None else []
        for k, anode in enumerate(entries):
            afield = f"{field}.agents[{k}]"
            if not isinstance(anode, dict):
                r.problem(afield, f"must be a mapping, got {describe(anode)}")
                continue
            kind = r.string(anode, "type", afield, choices=AGENT_KINDS)
            if kind == "uav":
                if uav is not None:
                    r.problem(f"{afield}.type", "a team has exactly one UAV (agent 1 of the team)")
                    continue
                uav = _agent(r, anode, afield, "uav", j, 1)
            elif kind == "biped":
                b = _agent(r, anode, afield, "biped", j, len(bipeds) + 2)
                if b is not None:
                    bipeds.append(b)
        if entries and uav is None and not any(f.startswith(field) for f, _ in r.problems):
            r.problem(f"{field}.agents", "a team needs one agent of type uav")
        if uav is not None:
            teams.append(Team(index=j, uav=uav, bipeds=tuple(bipeds), depot_position=depot))
    return teams


def _obstacles(r: FieldReader, top: dict) -> list[tuple[str, Obstacle]]:
    """The valid obstacles, each with the field it was declared in (an invalid one before it shifts the
    list's index)."""
    out = []
    for k, node in enumerate(r.sequence(top, "obstacles", "", default=[])):
        field = f"obstacles[{k}]"
        if not isinstance(node, dict):
            r.problem(field, f"must be a mapping, got {describe(node)}")
            continue
        kind = r.string(node, "type", field, choices=("box", "polygon"))
        if kind == "box":
            node = r.mapping(node, field, ("type", "center", "size", "yaw"))
            center = r.vector(node, "center", field, 2)
            size = _at_least(r, r.vector(node, "size", field, 3, positive=True), f"{field}.size", MIN_OBSTACLE_SIZE_M)
            yaw = r.number(node, "yaw", field, default=0.0)
            if center and size and yaw is not None:
                out.append((field, Obstacle(kind="box", center=center, size=size[:2], height=size[2], yaw=yaw)))
        elif kind == "polygon":
            node = r.mapping(node, field, ("type", "vertices", "height"))
            height = _at_least(
                r, r.number(node, "height", field, positive=True), f"{field}.height", MIN_OBSTACLE_SIZE_M
            )
            before = len(r.problems)
            raw = r.sequence(node, "vertices", field)
            verts = _vertices(r, raw, f"{field}.vertices") if len(r.problems) == before else None
            if verts is not None and height is not None:
                out.append((field, Obstacle(kind="polygon", vertices=verts, height=height)))
    return out


def _at_least(r: FieldReader, value, field: str, minimum: float):
    """``value`` (a number or a tuple of them, None if already reported) if no part is below ``minimum``."""
    if value is None:
        return None
    for i, v in enumerate(value if isinstance(value, tuple) else (value,)):
        if v < minimum:
            where = f"{field}[{i}]" if isinstance(value, tuple) else field
            r.problem(where, f"must be at least {minimum:g} m, got {v:g}")
            return None
    return value


def _vertices(r: FieldReader, raw: list, field: str) -> tuple[tuple[float, float], ...] | None:
    """A polygon's vertices: at least 3 finite [x, y] points, none repeating the one before, enclosing a
    convex area."""
    verts = []
    for i, v in enumerate(raw):
        if not isinstance(v, list) or len(v) != 2 or not all(is_number(c) for c in v):
            r.problem(f"{field}[{i}]", f"must be [x, y], got {describe(v)}")
            return None
        if not all(is_finite(c) for c in v):
            r.problem(f"{field}[{i}]", f"must be finite, got [{', '.join(short(c) for c in v)}]")
            return None
        point = (float(v[0]), float(v[1]))
        if verts and math.hypot(point[0] - verts[-1][0], point[1] - verts[-1][1]) < 1e-9:
            r.problem(f"{field}[{i}]", f"repeats vertices[{i - 1}] {list(point)}")
            return None
        verts.append(point)
    if len(verts) < 3:
        r.problem(field, f"a polygon needs at least 3 vertices, got {len(verts)}")
        return None
    if math.hypot(verts[0][0] - verts[-1][0], verts[0][1] - verts[-1][1]) < 1e-9:
        r.problem(
            f"{field}[{len(verts) - 1}]", "repeats vertices[0] (the polygon closes by itself; list each corner once)"
        )
        return None
    if abs(_signed_area(verts)) < 1e-9:
        r.problem(field, "the polygon has no area (its vertices lie on one line)")
        return None
    if not _is_convex(verts):
        r.problem(field, "the polygon must be convex (split a concave one into several)")
        return None
    return tuple(verts)


def _signed_area(pts) -> float:
    n = len(pts)
    return 0.5 * sum(pts[i][0] * pts[(i + 1) % n][1] - pts[(i + 1) % n][0] * pts[i][1] for i in range(n))


def _is_convex(pts) -> bool:
    """Every turn the same way, and once around in all: a star's turns agree too, but it winds twice."""
    n = len(pts)
    signs = set()
    turning = 0.0
    for i in range(n):
        (x0, y0), (x1, y1), (x2, y2) = pts[i], pts[(i + 1) % n], pts[(i + 2) % n]
        cross = (x1 - x0) * (y2 - y1) - (y1 - y0) * (x2 - x1)
        dot = (x1 - x0) * (x2 - x1) + (y1 - y0) * (y2 - y1)
        if abs(cross) > 1e-12:
            signs.add(cross > 0)
        turning += math.atan2(cross, dot)
    return len(signs) == 1 and abs(abs(turning) - 2 * math.pi) < 1e-6


def _victims(r: FieldReader, top: dict) -> list[tuple[str, Victim]]:
    """The valid victims, each with the field it was declared in."""
    out, seen = [], set()
    for k, node in enumerate(r.sequence(top, "victims", "", default=[])):
        field = f"victims[{k}]"
        node = r.mapping(node, field, ("id", "position"))
        vid = r.string(node, "id", field, default=f"victim_{k + 1}")
        pos = r.vector(node, "position", field, 2)
        if vid is None:
            continue
        if vid in seen:
            r.problem(f"{field}.id", f"duplicate victim id {vid!r}")
            continue
        seen.add(vid)
        if pos is not None:
            out.append((field, Victim(id=vid, position=pos)))
    return out


def fault_channel_names(kind: str, target: str) -> tuple[str, ...]:
    """The vector a fault's channels index (docs/sim.md): an agent's measurement for ``sensor``, its command
    for ``actuator`` and ``coupling``."""
    if target == "sensor":
        return UAV_MEASUREMENT_NAMES if kind == "uav" else BIPED_MEASUREMENT_NAMES
    return UAV_COMMAND_NAMES if kind == "uav" else BIPED_JOINT_NAMES


def _faults(
    r: FieldReader, top: dict, agent_kinds: dict[str, str], teams_valid: bool = True, duration: float = 120.0
) -> tuple[list[FaultSpec], list[AgentDisable]]:
    """The signal faults and the disabled agents. ``teams_valid``: whether the teams parsed without a problem;
    if not, an agent the fault names may be one that failed to parse, and "no such agent" would only echo that
    problem. ``duration``: the run's length (s), over which each profile must stay finite."""
    out, disables = [], []
    for k, node in enumerate(r.sequence(top, "faults", "", default=[])):
        field = f"faults[{k}]"
        whole_agent = isinstance(node, dict) and node.get("target") == "agent"
        node = r.mapping(node, field, AGENT_FAULT_FIELDS if whole_agent else SIGNAL_FAULT_FIELDS)
        agent = r.string(node, "agent", field)
        if agent is not None and agent not in agent_kinds:
            if teams_valid:
                r.problem(f"{field}.agent", f"no agent {agent!r} in this scenario (agents: {', '.join(agent_kinds)})")
            agent = None
        target = r.string(node, "target", field, choices=FAULT_TARGETS)
        if whole_agent:
            disable = _agent_fault(r, node, field, agent, duration, disables)
            if disable is not None:
                disables.append(disable)
            continue
        channels = r.sequence(node, "channels", field, nonempty=True)
        if any(isinstance(c, bool) or not isinstance(c, int) or c < 0 for c in channels):
            r.problem(f"{field}.channels", "must be a list of channel indices (integers >= 0)")
            channels = None
        elif len(set(channels)) < len(channels):
            twice = next(c for i, c in enumerate(channels) if c in channels[:i])
            r.problem(f"{field}.channels", f"channel {short(twice)} is listed twice")
            channels = None
        elif agent and target and channels:
            names = fault_channel_names(agent_kinds[agent], target)
            bad = [c for c in channels if c >= len(names)]
            if bad:
                vector = "measurement" if target == "sensor" else "command"
                r.problem(
                    f"{field}.channels",
                    f"channel {short(bad[0])} is out of range: a {agent_kinds[agent]}'s "
                    f"{vector} has {len(names)} channels "
                    f"(0={names[0]} .. {len(names) - 1}={names[-1]}; docs/sim.md)",
                )
                channels = None
        profile = _profile(r, r.get(node, "profile", field), f"{field}.profile", duration)
        if agent and target and channels and profile:
            out.append(FaultSpec(agent=agent, target=target, channels=tuple(channels), profile=dict(profile)))
    return out, disables


def _agent_fault(
    r: FieldReader, node: dict, field: str, agent: str | None, duration: float, earlier: list[AgentDisable]
) -> AgentDisable | None:
    """A ``target: agent`` fault (its agent already checked, None if it has a problem); None if it has one."""
    kind = r.string(node, "kind", field, choices=AGENT_FAULT_KINDS)
    start = r.number(node, "start", field, nonnegative=True)
    if start is not None and start >= duration:
        r.problem(f"{field}.start", f"{start:g} s is not before the end of the run (duration {duration:g} s)")
        start = None
    if agent is not None and any(d.agent == agent for d in earlier):
        r.problem(f"{field}.agent", f"{agent} is disabled by an earlier fault already")
        agent = None
    if agent is None or kind is None or start is None:
        return None
    return AgentDisable(agent=agent, start=start)


def _profile(r: FieldReader, profile, field: str, duration: float) -> dict | None:
    """A fault profile checked by urts_common.signals.validate_profile, and for what that leaves out: field
    names that are strings and nesting it can recurse through (before it), finite numbers (after it; a ramp
    or attack may ``stop: .inf``, never). None if it has a problem."""
    if profile is None:
        return None
    problem = _profile_problem(profile, field, 0, finite=False)
    if problem is None:
        try:
            validate_profile(profile, field)
        except ValueError as exc:
            where, _, reason = str(exc).partition(": ")
            problem = (where, reason)
    if problem is None:
        problem = _profile_problem(profile, field, 0, finite=True)
    if problem is None:
        problem = _profile_output_problem(profile, field, duration)
    if problem is not None:
        r.problem(*problem)
        return None
    return profile


def _profile_problem(spec, field: str, depth: int, finite: bool) -> tuple[str, str] | None:
    """The first (field, reason) in ``spec`` or its sum terms: a field name that is not a string, nesting
    deeper than MAX_PROFILE_DEPTH, a kind or a parameter of the wrong type (named here: validate_profile
    would quote the whole value), and with ``finite`` a number that is not finite."""
    if not isinstance(spec, dict):
        return None  # validate_profile names it
    if depth > MAX_PROFILE_DEPTH:
        return field, f"sum profiles may nest at most {MAX_PROFILE_DEPTH} deep"
    kind = spec.get("kind")
    if kind is not None and not isinstance(kind, str):
        return f"{field}.kind", f"must be a string, got {describe(kind)}"
    for key, value in spec.items():
        if not isinstance(key, str):
            return field, f"field names must be strings, got {describe(key)}"
        if key in PROFILE_PARAMS.get(kind, {}) and not is_number(value):
            return f"{field}.{key}", f"must be a number, got {describe(value)}"
        if key == "terms" and kind == "sum" and isinstance(value, list):
            for i, term in enumerate(value):
                problem = _profile_problem(term, f"{field}.terms[{i}]", depth + 1, finite)
                if problem is not None:
                    return problem
        elif finite and is_number(value) and not is_finite(value) and not (key == "stop" and value == math.inf):
            return f"{field}.{key}", f"must be finite, got {describe(value)}"
    return None


def _profile_output_problem(profile: dict, field: str, duration: float) -> tuple[str, str] | None:
    """A valid profile whose value is not finite somewhere in the run: finite parameters can still overflow
    (a huge offset plus a huge amplitude, a huge frequency) or meet inf * 0 (an attack's rise far below a
    float's step at its edges). Bounded from the parameters, then sampled over [0, duration] and at each
    start and stop."""
    bound = _profile_bound(profile, duration)
    if not math.isfinite(bound):
        return field, "can reach beyond floating point (its amplitudes, offsets or values add up to inf)"
    f = make_profile(profile)
    times = sorted(
        {duration * i / 200 for i in range(201)} | {t for t in _profile_edges(profile) if 0.0 <= t <= duration}
    )
    for t in times:
        try:
            value = f(t)
        except (ValueError, OverflowError):  # math.sin(inf) is a domain error
            value = math.nan
        if not math.isfinite(value):
            return field, (
                f"is {value} at t = {t:g} s (a parameter too large, or a time scale too short, for floating point)"
            )
    return None


def _profile_bound(spec: dict, duration: float) -> float:
    """Largest |value| the profile can take in [0, duration] (an upper bound; inf if that overflows)."""
    if spec["kind"] == "sum":
        return sum(_profile_bound(term, duration) for term in spec["terms"])
    p = {**PROFILE_PARAMS[spec["kind"]], **{k: float(v) for k, v in spec.items() if k != "kind"}}
    if spec["kind"] in ("sine", "square"):
        return abs(p["offset"]) + abs(p["amplitude"])
    if spec["kind"] == "ramp":
        return abs(p["slope"]) * max(0.0, min(p["stop"], duration) - p["start"])
    return abs(p["value"])


def _profile_edges(spec: dict):
    yield from (float(spec[k]) for k in ("start", "stop") if k in spec and math.isfinite(spec[k]))
    for term in spec.get("terms", ()):
        yield from _profile_edges(term)


def _check_geometry(
    r: FieldReader,
    area: Area,
    teams: list[Team],
    declared_obstacles: list[tuple[str, Obstacle]],
    victims: list[tuple[str, Victim]],
) -> None:
    def inside(x, y):
        return 0.0 <= x <= area.size_x and 0.0 <= y <= area.size_y

    box = f"the area [0, {area.size_x:g}] x [0, {area.size_y:g}] m"
    obstacles = []  # (field, obstacle) whose footprint is finite: the others contain nothing meaningful
    for ob_field, ob in declared_obstacles:
        corners = ob.footprint()
        for x, y in corners:
            if not inside(x, y):
                r.problem(ob_field, f"extends outside {box} (corner at {x:.6g}, {y:.6g})")
                break
        if all(math.isfinite(c) for corner in corners for c in corner):
            obstacles.append((ob_field, ob))
    for v_field, v in victims:
        if not inside(*v.position):
            r.problem(f"{v_field}.position", f"{list(v.position)} is outside {box}")
        for ob_field, ob in obstacles:
            if ob.contains(*v.position):
                r.problem(f"{v_field}.position", f"is inside {ob_field}: no agent could reach it")
    for team in teams:
        if team.depot_position is None:
            continue
        field = f"teams[{team.index - 1}].depot"
        if not inside(*team.depot_position):
            r.problem(field, f"{list(team.depot_position)} is outside {box}")
        for ob_field, ob in obstacles:
            if ob.contains(*team.depot_position, margin=MIN_SPAWN_SEPARATION / 2):
                r.problem(
                    field,
                    f"is inside (or within {MIN_SPAWN_SEPARATION / 2} m of) {ob_field}: no biped could stand there",
                )
    placed: list[tuple[str, str, tuple[float, float, float]]] = []
    for team in teams:
        for a in team.agents:
            field = f"{a.field}.spawn"
            x, y, _ = a.spawn
            if not inside(x, y):
                r.problem(field, f"{[x, y]} is outside {box}")
            for ob_field, ob in obstacles:
                if ob.contains(x, y, margin=MIN_SPAWN_SEPARATION / 2):
                    r.problem(field, f"is inside (or within {MIN_SPAWN_SEPARATION / 2} m of) {ob_field}")
            for other_field, other_ns, (ox, oy, _) in placed:
                d = math.hypot(x - ox, y - oy)
                if d < MIN_SPAWN_SEPARATION:
                    r.problem(
                        field, f"overlaps {other_ns} ({other_field}): {d:.2f} m apart, minimum {MIN_SPAWN_SEPARATION} m"
                    )
            placed.append((field, a.namespace, a.spawn))
