"""The scenario file: one YAML, validated whole before anything starts.

``load_scenario(path)`` returns a frozen :class:`Scenario` or raises
:class:`ScenarioError` listing every problem as ``file: field: reason``. The
launcher turns that into exit code 2 with nothing started; the nodes call the
same function on the same file, so there is one parser and one schema.

The annotated default, ``src/urts_bringup/scenarios/default.yaml``, documents
every field.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple, Union

import yaml

from urts_common import topics
from urts_common.robots import (BIPED_JOINT_NAMES, BIPED_MEASUREMENT_NAMES, BIPED_PRESETS, QUADROTOR_PRESETS,
                                UAV_COMMAND_NAMES, UAV_MEASUREMENT_NAMES, BipedParams, QuadrotorParams, with_overrides)
from urts_common.signals import validate_profile

AGENT_KINDS = ("uav", "biped")
FAULT_TARGETS = ("sensor", "actuator", "coupling")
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


class ScenarioError(ValueError):
    """Every problem found in one scenario file."""

    def __init__(self, path: str, problems: List[Tuple[str, str]]):
        self.path = str(path)
        self.problems = problems
        lines = [f"{self.path}: {field}: {reason}" if field else f"{self.path}: {reason}"
                 for field, reason in problems]
        super().__init__("\n".join(lines))


# ------------------------------------------------------------------ the model


@dataclass(frozen=True)
class Area:
    size_x: float
    size_y: float
    map_resolution: float


@dataclass(frozen=True)
class Physics:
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

    mean: Tuple[float, float, float]
    gust_amplitude: Tuple[float, float, float]
    gust_period: float


@dataclass(frozen=True)
class UavSensor:
    half_angle_deg: float
    max_range: float


@dataclass(frozen=True)
class BipedSensor:
    range: float
    fov_deg: float


@dataclass(frozen=True)
class AgentSpec:
    namespace: str
    kind: str
    team: int
    index: int
    spawn: Tuple[float, float, float]  # x, y, yaw (m, m, rad) in the map frame
    params: Union[QuadrotorParams, BipedParams]
    sensor: Union[UavSensor, BipedSensor]
    flight_altitude: float = 0.0  # UAV only
    field: str = ""  # where it was declared in the file, for messages


@dataclass(frozen=True)
class Team:
    index: int
    uav: AgentSpec
    bipeds: Tuple[AgentSpec, ...]
    #: x, y (m, map frame) where the team's bipeds get supplies; None: the first biped's spawn point
    depot_position: Optional[Tuple[float, float]] = None

    @property
    def agents(self) -> Tuple[AgentSpec, ...]:
        return (self.uav,) + self.bipeds

    @property
    def depot(self) -> Optional[Tuple[float, float]]:
        """Where the bipeds get supplies: the scenario's ``depot``, or the first biped's spawn (free ground
        the path planner has seen a biped stand on); None for a team without bipeds."""
        if self.depot_position is not None:
            return self.depot_position
        return tuple(self.bipeds[0].spawn[:2]) if self.bipeds else None


@dataclass(frozen=True)
class Obstacle:
    kind: str  # box | polygon
    height: float
    center: Tuple[float, float] = (0.0, 0.0)
    size: Tuple[float, float] = (0.0, 0.0)
    yaw: float = 0.0
    vertices: Tuple[Tuple[float, float], ...] = ()

    def footprint(self) -> Tuple[Tuple[float, float], ...]:
        """Corner points in the map frame (the polygon's own vertices)."""
        if self.kind == "polygon":
            return self.vertices
        hx, hy = self.size[0] / 2, self.size[1] / 2
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return tuple((self.center[0] + c * x - s * y, self.center[1] + s * x + c * y)
                     for x, y in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)))

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        """Point inside the (convex) footprint grown by ``margin``."""
        pts = self.footprint()
        n = len(pts)
        area2 = sum(pts[i][0] * pts[(i + 1) % n][1] - pts[(i + 1) % n][0] * pts[i][1] for i in range(n))
        sign = 1.0 if area2 > 0 else -1.0
        for i in range(n):
            (x0, y0), (x1, y1) = pts[i], pts[(i + 1) % n]
            edge = math.hypot(x1 - x0, y1 - y0)
            cross = sign * ((x1 - x0) * (y - y0) - (y1 - y0) * (x - x0)) / edge
            if cross < -margin:
                return False
        return True


@dataclass(frozen=True)
class Victim:
    id: str
    position: Tuple[float, float]


@dataclass(frozen=True)
class FaultSpec:
    agent: str
    target: str  # sensor | actuator | coupling
    channels: Tuple[int, ...]
    profile: Dict[str, Any]


@dataclass(frozen=True)
class Control:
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
    teams: Tuple[Team, ...]
    obstacles: Tuple[Obstacle, ...]
    victims: Tuple[Victim, ...]
    faults: Tuple[FaultSpec, ...]

    def agents(self) -> List[AgentSpec]:
        return [a for team in self.teams for a in team.agents]

    def agent(self, namespace: str) -> AgentSpec:
        for a in self.agents():
            if a.namespace == namespace:
                return a
        raise KeyError(namespace)

    def faults_for(self, namespace: str) -> List[FaultSpec]:
        return [f for f in self.faults if f.agent == namespace]


# ------------------------------------------------------------------ validation

_MISSING = object()


class _Reader:
    """Walks the YAML tree, collecting (field, reason) problems instead of stopping at the first."""

    def __init__(self):
        self.problems: List[Tuple[str, str]] = []

    def problem(self, field: str, reason: str) -> None:
        self.problems.append((field, reason))

    def mapping(self, node, field: str, allowed: Tuple[str, ...]) -> Optional[dict]:
        if not isinstance(node, dict):
            self.problem(field, f"must be a mapping, got {_kind(node)}")
            return None
        for key in node:
            if key not in allowed:
                self.problem(f"{field}.{key}" if field else str(key),
                             f"unknown field (allowed: {', '.join(allowed)})")
        return node

    def get(self, node: Optional[dict], key: str, field: str, default=_MISSING):
        if node is None:
            return None
        if key not in node:
            if default is _MISSING:
                self.problem(_join(field, key), "missing required field")
                return None
            return default
        return node[key]

    def number(self, node, key, field, default=_MISSING, positive=False, nonnegative=False):
        value = self.get(node, key, field, default)
        if value is None:
            return None
        f = _join(field, key)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.problem(f, f"must be a number, got {_kind(value)}")
            return None
        if not math.isfinite(value):
            self.problem(f, "must be finite")
            return None
        if positive and value <= 0:
            self.problem(f, f"must be positive, got {value}")
            return None
        if nonnegative and value < 0:
            self.problem(f, f"must not be negative, got {value}")
            return None
        return float(value)

    def integer(self, node, key, field, default=_MISSING, minimum=None):
        value = self.get(node, key, field, default)
        if value is None:
            return None
        f = _join(field, key)
        if isinstance(value, bool) or not isinstance(value, int):
            self.problem(f, f"must be an integer, got {_kind(value)}")
            return None
        if minimum is not None and value < minimum:
            self.problem(f, f"must be at least {minimum}, got {value}")
            return None
        return value

    def string(self, node, key, field, default=_MISSING, choices=None):
        value = self.get(node, key, field, default)
        if value is None:
            return None
        f = _join(field, key)
        if not isinstance(value, str):
            self.problem(f, f"must be a string, got {_kind(value)}")
            return None
        if choices is not None and value not in choices:
            self.problem(f, f"unknown value {value!r} (expected one of {', '.join(choices)})")
            return None
        return value

    def vector(self, node, key, field, length, default=_MISSING, positive=False, nonnegative=False):
        value = self.get(node, key, field, default)
        if value is None:
            return None
        f = _join(field, key)
        if not isinstance(value, (list, tuple)) or len(value) != length:
            self.problem(f, f"must be a list of {length} numbers, got {_kind(value)}")
            return None
        out = []
        for i, v in enumerate(value):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                self.problem(f"{f}[{i}]", f"must be a finite number, got {_kind(v)}")
                return None
            if positive and v <= 0:
                self.problem(f"{f}[{i}]", f"must be positive, got {v}")
                return None
            if nonnegative and v < 0:
                self.problem(f"{f}[{i}]", f"must not be negative, got {v}")
                return None
            out.append(float(v))
        return tuple(out)

    def sequence(self, node, key, field, default=_MISSING, nonempty=False):
        value = self.get(node, key, field, default)
        if value is None:
            return []
        f = _join(field, key)
        if not isinstance(value, list):
            self.problem(f, f"must be a list, got {_kind(value)}")
            return []
        if nonempty and not value:
            self.problem(f, "must not be empty")
        return value


def _join(field: str, key) -> str:
    return f"{field}.{key}" if field else str(key)


def _kind(value) -> str:
    if value is None:
        return "nothing (null)"
    return f"{type(value).__name__} {value!r}" if not isinstance(value, (dict, list)) else type(value).__name__


TOP_FIELDS = ("name", "seed", "duration", "area", "physics", "wind", "control", "teams", "obstacles",
              "victims", "faults")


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
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        reason = getattr(exc, "problem", None) or str(exc)
        raise ScenarioError(path, [("", f"YAML syntax error at {where}{reason}")]) from None
    if data is None:
        raise ScenarioError(path, [("", "the file is empty; see src/urts_bringup/scenarios/default.yaml")])
    return parse_scenario(data, path)


def parse_scenario(data, path: str = "<scenario>") -> Scenario:
    r = _Reader()
    top = r.mapping(data, "", TOP_FIELDS)
    if top is None:
        raise ScenarioError(path, r.problems)

    name = r.string(top, "name", "", default="unnamed")
    seed = r.integer(top, "seed", "", default=0, minimum=0)
    duration = r.number(top, "duration", "", default=120.0, positive=True)
    area = _area(r, top)
    physics = _physics(r, top)
    wind = _wind(r, top)
    control_node = r.mapping(top.get("control", {}), "control", ("mode", "biped_actuation"))
    control = Control(
        mode=r.string(control_node, "mode", "control", default="ftc", choices=CONTROL_MODES) or "ftc",
        biped_actuation=r.string(control_node, "biped_actuation", "control", default="servo",
                                 choices=BIPED_ACTUATIONS) or "servo")
    before_teams = len(r.problems)
    teams = _teams(r, top)
    teams_valid = len(r.problems) == before_teams
    obstacles = _obstacles(r, top)
    victims = _victims(r, top)
    agents = [a for t in teams for a in t.agents]
    faults = _faults(r, top, {a.namespace: a.kind for a in agents}, teams_valid)

    if area is not None:
        _check_geometry(r, area, teams, obstacles, victims)
    if r.problems:
        raise ScenarioError(path, r.problems)
    return Scenario(path=path, name=name, seed=seed, duration=duration, area=area, physics=physics, wind=wind,
                    control=control, teams=tuple(teams), obstacles=tuple(obstacles), victims=tuple(victims),
                    faults=tuple(faults))


def _area(r: _Reader, top: dict) -> Optional[Area]:
    node = r.mapping(r.get(top, "area", ""), "area", ("size", "map_resolution"))
    size = r.vector(node, "size", "area", 2, positive=True)
    res = r.number(node, "map_resolution", "area", default=0.1, positive=True)
    if size is None or res is None:
        return None
    if max(size) > MAX_AREA_SIDE_M:
        r.problem("area.size", f"{list(size)} m: a side may be at most {MAX_AREA_SIDE_M:g} m")
        return None
    cells = math.ceil(size[0] / res) * math.ceil(size[1] / res)
    if cells > MAX_MAP_CELLS:
        r.problem("area.map_resolution", f"{res:g} m gives a map of {cells:,} cells over {size[0]:g} x {size[1]:g} m; "
                                         f"at most {MAX_MAP_CELLS:,} (a coarser resolution or a smaller area)")
        return None
    return Area(size_x=size[0], size_y=size[1], map_resolution=res)


def _physics(r: _Reader, top: dict) -> Physics:
    node = r.mapping(top.get("physics", {}), "physics",
                     ("dt", "control_period", "watchdog", "gravity", "solver_iterations"))
    dt = r.number(node, "dt", "physics", default=0.001, positive=True) or 0.001
    period = r.number(node, "control_period", "physics", default=0.01, positive=True) or 0.01
    if node is not None and abs(period / dt - round(period / dt)) > 1e-6:
        r.problem("physics.control_period", f"must be a whole multiple of physics.dt ({dt})")
    return Physics(dt=dt, control_period=period,
                   watchdog_s=r.number(node, "watchdog", "physics", default=WATCHDOG_S, positive=True) or WATCHDOG_S,
                   gravity=r.number(node, "gravity", "physics", default=9.81, positive=True) or 9.81,
                   solver_iterations=r.integer(node, "solver_iterations", "physics", default=50, minimum=1) or 50)


def _wind(r: _Reader, top: dict) -> Wind:
    node = r.mapping(top.get("wind", {}), "wind", ("mean", "gust_amplitude", "gust_period"))
    return Wind(mean=r.vector(node, "mean", "wind", 3, default=[0, 0, 0]) or (0.0, 0.0, 0.0),
                gust_amplitude=r.vector(node, "gust_amplitude", "wind", 3, default=[0, 0, 0],
                                        nonnegative=True) or (0.0, 0.0, 0.0),
                gust_period=r.number(node, "gust_period", "wind", default=4.0, positive=True) or 4.0)


def _model(r: _Reader, node: Optional[dict], field: str, kind: str):
    presets = QUADROTOR_PRESETS if kind == "uav" else BIPED_PRESETS
    preset = r.string(node, "model", field, default="default", choices=tuple(presets))
    overrides = r.get(node, "params", field, default={})
    if preset is None:
        return None
    if not isinstance(overrides, dict):
        r.problem(f"{field}.params", f"must be a mapping of model parameters, got {_kind(overrides)}")
        return None
    if kind == "biped" and "joint_armature" in overrides:
        r.problem(f"{field}.params.joint_armature", "pybullet has no rotor-inertia model, so the simulator cannot "
                  "honour it (it is a parameter of the standalone control simulator only)")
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
        values = value if isinstance(value, (list, tuple)) else [value]
        if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in values):
            r.problem(f"{field}.params.{key}", f"must be numeric, got {_kind(value)}")
            return None
        if key not in ("joint_lower", "drag_force", "drag_torque", "thrust_min") and any(v <= 0 for v in values):
            r.problem(f"{field}.params.{key}", f"must be positive, got {value}")
            return None
    return params


def _agent(r: _Reader, node: dict, field: str, kind: str, team: int, index: int) -> Optional[AgentSpec]:
    uav = kind == "uav"
    allowed = ("type", "spawn", "model", "params", "sensor") + (("flight_altitude",) if uav else ())
    node = r.mapping(node, field, allowed)
    if node is None:
        return None
    spawn = r.vector(node, "spawn", field, 3)
    params = _model(r, node, field, kind)
    sfield = f"{field}.sensor"
    sensor_node = r.mapping(node.get("sensor", {}), sfield,
                            ("half_angle_deg", "max_range") if uav else ("range", "fov_deg"))
    if uav:
        sensor = UavSensor(half_angle_deg=r.number(sensor_node, "half_angle_deg", sfield, default=30.0,
                                                   positive=True) or 30.0,
                           max_range=r.number(sensor_node, "max_range", sfield, default=15.0, positive=True) or 15.0)
        if sensor.half_angle_deg >= 90:
            r.problem(f"{sfield}.half_angle_deg", f"must be below 90 (a downward cone), got {sensor.half_angle_deg}")
    else:
        sensor = BipedSensor(range=r.number(sensor_node, "range", sfield, default=3.0, positive=True) or 3.0,
                             fov_deg=r.number(sensor_node, "fov_deg", sfield, default=90.0, positive=True) or 90.0)
    altitude = r.number(node, "flight_altitude", field, default=5.0, positive=True) if uav else 0.0
    if spawn is None or params is None:
        return None
    ns = topics.uav_namespace(team) if uav else topics.biped_namespace(team, index)
    return AgentSpec(namespace=ns, kind=kind, team=team, index=index, spawn=spawn, params=params, sensor=sensor,
                     flight_altitude=altitude or 0.0, field=field)


def _teams(r: _Reader, top: dict) -> List[Team]:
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
                r.problem(afield, f"must be a mapping, got {_kind(anode)}")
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


def _obstacles(r: _Reader, top: dict) -> List[Obstacle]:
    out = []
    for k, node in enumerate(r.sequence(top, "obstacles", "", default=[])):
        field = f"obstacles[{k}]"
        if not isinstance(node, dict):
            r.problem(field, f"must be a mapping, got {_kind(node)}")
            continue
        kind = r.string(node, "type", field, choices=("box", "polygon"))
        if kind == "box":
            node = r.mapping(node, field, ("type", "center", "size", "yaw"))
            center = r.vector(node, "center", field, 2)
            size = r.vector(node, "size", field, 3, positive=True)
            yaw = r.number(node, "yaw", field, default=0.0)
            if center and size and yaw is not None:
                out.append(Obstacle(kind="box", center=center, size=size[:2], height=size[2], yaw=yaw))
        elif kind == "polygon":
            node = r.mapping(node, field, ("type", "vertices", "height"))
            height = r.number(node, "height", field, positive=True)
            raw = r.sequence(node, "vertices", field)
            verts = []
            for i, v in enumerate(raw):
                if (not isinstance(v, list) or len(v) != 2
                        or any(isinstance(c, bool) or not isinstance(c, (int, float)) for c in v)):
                    r.problem(f"{field}.vertices[{i}]", f"must be [x, y], got {_kind(v)}")
                    break
                verts.append((float(v[0]), float(v[1])))
            else:
                if len(verts) < 3:
                    r.problem(f"{field}.vertices", f"a polygon needs at least 3 vertices, got {len(verts)}")
                elif not _is_convex(verts):
                    r.problem(f"{field}.vertices", "the polygon must be convex (split a concave one into several)")
                elif height is not None:
                    out.append(Obstacle(kind="polygon", vertices=tuple(verts), height=height))
    return out


def _is_convex(pts) -> bool:
    n = len(pts)
    signs = set()
    for i in range(n):
        (x0, y0), (x1, y1), (x2, y2) = pts[i], pts[(i + 1) % n], pts[(i + 2) % n]
        cross = (x1 - x0) * (y2 - y1) - (y1 - y0) * (x2 - x1)
        if abs(cross) > 1e-12:
            signs.add(cross > 0)
    return len(signs) == 1


def _victims(r: _Reader, top: dict) -> List[Victim]:
    out, seen = [], set()
    for k, node in enumerate(r.sequence(top, "victims", "", default=[])):
        field = f"victims[{k}]"
        node = r.mapping(node, field, ("id", "position"))
        vid = r.string(node, "id", field, default=f"victim_{k + 1}")
        pos = r.vector(node, "position", field, 2)
        if vid in seen:
            r.problem(f"{field}.id", f"duplicate victim id {vid!r}")
            continue
        seen.add(vid)
        if vid is not None and pos is not None:
            out.append(Victim(id=vid, position=pos))
    return out


def fault_channel_names(kind: str, target: str) -> Tuple[str, ...]:
    """The vector a fault's channels index (docs/sim.md): an agent's measurement for ``sensor``, its command
    for ``actuator`` and ``coupling``."""
    if target == "sensor":
        return UAV_MEASUREMENT_NAMES if kind == "uav" else BIPED_MEASUREMENT_NAMES
    return UAV_COMMAND_NAMES if kind == "uav" else BIPED_JOINT_NAMES


def _faults(r: _Reader, top: dict, agent_kinds: Dict[str, str], teams_valid: bool = True) -> List[FaultSpec]:
    """``teams_valid``: whether the teams parsed without a problem; if not, an agent the fault names may be
    one that failed to parse, and "no such agent" would only echo that problem."""
    out = []
    for k, node in enumerate(r.sequence(top, "faults", "", default=[])):
        field = f"faults[{k}]"
        node = r.mapping(node, field, ("agent", "target", "channels", "profile"))
        agent = r.string(node, "agent", field)
        if agent is not None and agent not in agent_kinds:
            if teams_valid:
                r.problem(f"{field}.agent", f"no agent {agent!r} in this scenario (agents: {', '.join(agent_kinds)})")
            agent = None
        target = r.string(node, "target", field, choices=FAULT_TARGETS)
        channels = r.sequence(node, "channels", field, nonempty=True)
        if any(isinstance(c, bool) or not isinstance(c, int) or c < 0 for c in channels):
            r.problem(f"{field}.channels", "must be a list of channel indices (integers >= 0)")
            channels = None
        elif agent and target and channels:
            names = fault_channel_names(agent_kinds[agent], target)
            bad = [c for c in channels if c >= len(names)]
            if bad:
                vector = "measurement" if target == "sensor" else "command"
                r.problem(f"{field}.channels", f"channel {bad[0]} is out of range: a {agent_kinds[agent]}'s "
                                               f"{vector} has {len(names)} channels "
                                               f"(0={names[0]} .. {len(names) - 1}={names[-1]}; docs/sim.md)")
                channels = None
        profile = r.get(node, "profile", field)
        if profile is not None:
            try:
                validate_profile(profile, f"{field}.profile")
            except ValueError as exc:
                where, _, reason = str(exc).partition(": ")
                r.problem(where, reason)
                profile = None
        if agent and target and channels and profile:
            out.append(FaultSpec(agent=agent, target=target, channels=tuple(channels), profile=dict(profile)))
    return out


def _check_geometry(r: _Reader, area: Area, teams: List[Team], obstacles: List[Obstacle],
                    victims: List[Victim]) -> None:
    def inside(x, y):
        return 0.0 <= x <= area.size_x and 0.0 <= y <= area.size_y

    box = f"the area [0, {area.size_x:g}] x [0, {area.size_y:g}] m"
    for k, ob in enumerate(obstacles):
        for x, y in ob.footprint():
            if not inside(x, y):
                r.problem(f"obstacles[{k}]", f"extends outside {box} (corner at {x:.2f}, {y:.2f})")
                break
    for k, v in enumerate(victims):
        if not inside(*v.position):
            r.problem(f"victims[{k}].position", f"{list(v.position)} is outside {box}")
        for m, ob in enumerate(obstacles):
            if ob.contains(*v.position):
                r.problem(f"victims[{k}].position", f"is inside obstacles[{m}]: no agent could reach it")
    for team in teams:
        if team.depot_position is None:
            continue
        field = f"teams[{team.index - 1}].depot"
        if not inside(*team.depot_position):
            r.problem(field, f"{list(team.depot_position)} is outside {box}")
        for m, ob in enumerate(obstacles):
            if ob.contains(*team.depot_position, margin=MIN_SPAWN_SEPARATION / 2):
                r.problem(field, f"is inside (or within {MIN_SPAWN_SEPARATION / 2} m of) obstacles[{m}]: "
                                 f"no biped could stand there")
    placed: List[Tuple[str, str, Tuple[float, float, float]]] = []
    for team in teams:
        for a in team.agents:
            field = f"{a.field}.spawn"
            x, y, _ = a.spawn
            if not inside(x, y):
                r.problem(field, f"{[x, y]} is outside {box}")
            for m, ob in enumerate(obstacles):
                if ob.contains(x, y, margin=MIN_SPAWN_SEPARATION / 2):
                    r.problem(field, f"is inside (or within {MIN_SPAWN_SEPARATION / 2} m of) obstacles[{m}]")
            for other_field, other_ns, (ox, oy, _) in placed:
                d = math.hypot(x - ox, y - oy)
                if d < MIN_SPAWN_SEPARATION:
                    r.problem(field, f"overlaps {other_ns} ({other_field}): {d:.2f} m apart, "
                                     f"minimum {MIN_SPAWN_SEPARATION} m")
            placed.append((field, a.namespace, a.spawn))
