"""Which node processes a scenario needs, with their namespaces and parameters.

The plan mirrors ARCHITECTURE.md: one sim bridge and one ground-station task
allocator; per agent a behaviour FSM, a motion planner and a controller; per
biped a path planner (UAVs follow their waypoints directly, Assumption 2.4).
A node whose package does not provide it yet is left out and reported, never
faked.
"""
from __future__ import annotations

import importlib.util
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

from urts_common.scenario import Scenario


#: The recorder's node name (the launcher stops it last).
RECORDER = "recorder"
#: The nodes every lockstep period waits for: the sim, the controllers, and the motion planners whose reference
#: windows a biped controller waits for. The launcher runs the others at a lower CPU priority (--background-niceness).
LOCKSTEP_NODES = ("sim_bridge", "controller", "motion_planner")


@dataclass(frozen=True)
class NodeSpec:
    name: str           # ROS node name
    module: str         # Python module with main()
    namespace: str      # "" for global nodes
    params: Dict[str, object] = field(default_factory=dict)

    @property
    def on_lockstep_path(self) -> bool:
        return self.name in LOCKSTEP_NODES

    @property
    def label(self) -> str:
        """How the launcher names this child in logs: the fully qualified node name."""
        return f"{self.namespace}/{self.name}" if self.namespace else f"/{self.name}"

    def ros_args(self) -> List[str]:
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


def plan_nodes(scenario: Scenario, scenario_file: str, record_to: Optional[str] = None,
               record_topics: str = "") -> Tuple[List[NodeSpec], List[str]]:
    """(nodes to start, labels of nodes whose code does not exist yet). With ``record_to`` (an MCAP path) a
    recorder comes first, so that it is subscribed before the sim's first period; it runs on wall time (its
    discovery timer must tick while the sim holds t_0)."""
    common = {"scenario_file": scenario_file}
    recording = {"output": record_to, "use_sim_time": False, **({"topics": record_topics} if record_topics else {})}
    recorder = [NodeSpec(RECORDER, "urts_bringup.recorder_node", "", recording)]
    want: List[NodeSpec] = (recorder if record_to else []) + [
        NodeSpec("sim_bridge", "urts_sim_bridge.node", "", dict(common)),
        NodeSpec("task_allocator", "urts_planning.task_allocator_node", "", dict(common)),
        NodeSpec("viewer", "urts_bringup.viewer_node", "", dict(common))]
    for agent in scenario.agents():
        ns = agent.namespace
        if agent.kind == "biped":
            want.append(NodeSpec("path_planner", "urts_planning.path_planner_node", ns, dict(common)))
        want.append(NodeSpec("behavior", "urts_behavior.node", ns, dict(common)))
        want.append(NodeSpec("motion_planner", "urts_motion.node", ns, dict(common)))
        if scenario.control.mode != "none":
            control = {**common, "mode": scenario.control.mode}
            if agent.kind == "biped":
                control["reference_lockstep"] = True  # the biped's motion planner hands out final windows
            want.append(NodeSpec("controller", "urts_control.node", ns, control))
    have = [n for n in want if module_available(n.module)]
    missing = [n.label for n in want if n not in have]
    controllers = any(n.name == "controller" for n in have)
    nodes = [NodeSpec(n.name, n.module, n.namespace, {**n.params, "lockstep": controllers})
             if n.name == "sim_bridge" else n for n in have]
    return nodes, missing
