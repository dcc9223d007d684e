"""Which node processes a scenario needs, with their namespaces and parameters.

The plan mirrors ARCHITECTURE.md: one sim bridge and one ground-station task
allocator; per agent a behaviour FSM, a motion planner and a controller; per
biped a path planner (UAVs follow their waypoints directly, Assumption 2.4).
A node whose package does not provide it yet is left out and reported, never
faked. ``group_nodes`` puts the nodes into processes (``--compose``); ``only_parts`` keeps the part of the
mission one host runs (``--only``): the ground (the sim bridge, the ground station, the viewer and the recorder)
or a team's agents.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Sequence
from dataclasses import dataclass, field

from urts_common import topics
from urts_common.scenario import Scenario

#: The recorder's node name (the launcher stops it last).
RECORDER = "recorder"
#: The nodes every lockstep period waits for: the sim, the controllers, and the motion planners whose reference
#: windows a biped controller waits for. The launcher runs the others at a lower CPU priority (--background-niceness).
LOCKSTEP_NODES = ("sim_bridge", "controller", "motion_planner")
#: --compose: each node its own process; one process per agent (the global nodes alone); one process for every
#: node but the sim bridge and the recorder.
COMPOSE_NONE, COMPOSE_AGENT, COMPOSE_ALL_BUT_SIM = "none", "agent", "all-but-sim"
COMPOSE_MODES = (COMPOSE_NONE, COMPOSE_AGENT, COMPOSE_ALL_BUT_SIM)
#: Never composed: the sim bridge spins its own lockstep loop, and the recorder drains its subscriptions itself and
#: is stopped after the others so that it records the end.
OWN_PROCESS = ("sim_bridge", RECORDER)
#: --only: the part of the mission without an agent namespace (the sim, the ground station, viewer, recorder).
GROUND = "ground"


@dataclass(frozen=True)
class NodeSpec:
    name: str  # ROS node name
    code: str  # "package.module:NodeClass": the module has main(), the class is the node (composition)
    namespace: str  # "" for global nodes
    params: dict[str, object] = field(default_factory=dict)

    @property
    def module(self) -> str:
        return self.code.partition(":")[0]

    @property
    def on_lockstep_path(self) -> bool:
        return self.name in LOCKSTEP_NODES

    @property
    def part(self) -> str:
        """The part of the mission this node belongs to (``--only``): GROUND, or its agent's team (``team_1``)."""
        if not self.namespace:
            return GROUND
        return f"team_{topics.parse_namespace(self.namespace)[0]}"

    @property
    def label(self) -> str:
        """How the launcher names this child in logs: the fully qualified node name."""
        return f"{self.namespace}/{self.name}" if self.namespace else f"/{self.name}"

    def ros_args(self) -> list[str]:
        args = ["--ros-args", "-r", f"__node:={self.name}"]
        if self.namespace:
            args += ["-r", f"__ns:={self.namespace}"]
        for key, value in {"use_sim_time": True, **self.params}.items():
            args += ["-p", f"{key}:={_param_text(value)}"]
        return args


def _param_text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def module_available(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except ModuleNotFoundError:
        return False


def plan_nodes(
    scenario: Scenario, scenario_file: str, record_to: str | None = None, record_topics: str = ""
) -> tuple[list[NodeSpec], list[str]]:
    """(nodes to start, labels of nodes whose code does not exist yet). With ``record_to`` (an MCAP path) a
    recorder comes first, so that it is subscribed before the sim's first period; it runs on wall time (its
    discovery timer must tick while the sim holds t_0)."""
    common = {"scenario_file": scenario_file}
    recording = {"output": record_to, "use_sim_time": False, **({"topics": record_topics} if record_topics else {})}
    recorder = [NodeSpec(RECORDER, "urts_bringup.recorder_node:Recorder", "", recording)]
    want: list[NodeSpec] = (recorder if record_to else []) + [
        NodeSpec("sim_bridge", "urts_sim_bridge.node:SimBridge", "", dict(common)),
        NodeSpec("task_allocator", "urts_planning.task_allocator_node:TaskAllocatorNode", "", dict(common)),
        NodeSpec("viewer", "urts_bringup.viewer_node:Viewer", "", dict(common)),
    ]
    for agent in scenario.agents():
        ns = agent.namespace
        if agent.kind == "biped":
            want.append(NodeSpec("path_planner", "urts_planning.path_planner_node:PathPlannerNode", ns, dict(common)))
        want.append(NodeSpec("behavior", "urts_behavior.node:BehaviorNode", ns, dict(common)))
        want.append(NodeSpec("motion_planner", "urts_motion.node:MotionPlanner", ns, dict(common)))
        if scenario.control.mode != "none":
            control = {**common, "mode": scenario.control.mode}
            if agent.kind == "biped":
                control["reference_lockstep"] = True  # the biped's motion planner hands out final windows
            want.append(NodeSpec("controller", "urts_control.node:ControllerNode", ns, control))
    have = [n for n in want if module_available(n.module)]
    missing = [n.label for n in want if n not in have]
    controllers = any(n.name == "controller" for n in have)
    nodes = [
        NodeSpec(n.name, n.code, n.namespace, {**n.params, "lockstep": controllers}) if n.name == "sim_bridge" else n
        for n in have
    ]
    return nodes, missing


def group_nodes(nodes: Sequence[NodeSpec], compose: str) -> list[tuple[str, list[NodeSpec]]]:
    """(process label, its nodes) for each process of ``compose`` (COMPOSE_MODES), in the order of ``nodes``'
    first member: a node alone keeps its own label, an agent's process is labelled with the agent's namespace."""

    def key(spec: NodeSpec) -> str:
        if spec.name in OWN_PROCESS or compose == COMPOSE_NONE:
            return spec.label
        if compose == COMPOSE_AGENT:
            return spec.namespace or spec.label  # the global nodes stay alone
        return COMPOSE_ALL_BUT_SIM

    groups: dict[str, list[NodeSpec]] = {}
    for spec in nodes:
        groups.setdefault(key(spec), []).append(spec)
    return [(members[0].label if len(members) == 1 else label, members) for label, members in groups.items()]


def mission_parts(scenario: Scenario) -> list[str]:
    """The parts ``--only`` may name for ``scenario``: GROUND and each team (``team_1``, ...)."""
    return [GROUND] + sorted({f"team_{topics.parse_namespace(a.namespace)[0]}" for a in scenario.agents()})


def only_parts(nodes: Sequence[NodeSpec], scenario: Scenario, parts: Sequence[str]) -> list[NodeSpec]:
    """The nodes of ``parts`` (``mission_parts``); ValueError naming a part that ``scenario`` does not have."""
    known = mission_parts(scenario)
    unknown = [p for p in parts if p not in known]
    if unknown:
        raise ValueError(f"--only: no part {', '.join(unknown)} in this scenario (its parts: {', '.join(known)})")
    return [n for n in nodes if n.part in parts]
