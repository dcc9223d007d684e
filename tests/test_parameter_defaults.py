"""One home per default (issue 15): every node parameter declared from a core dataclass has that dataclass's default
(or that of the instance the node takes its defaults from) and its documentation as the parameter's description,
read-only unless the field is dynamic and with the field's range, read back from the running node; the scenario,
given on the command line, is the one given."""

from dataclasses import MISSING, fields
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")

from support import free_domain_id  # noqa: E402

from urts_common.scenario import load_scenario  # noqa: E402
from urts_control.core.deployment import ControllerParams, ControllerTarget  # noqa: E402
from urts_control.node import ControllerNode  # noqa: E402
from urts_motion.core.uav_reference import UavReferenceParams  # noqa: E402
from urts_motion.core.walk_sequencer import SequencerParams  # noqa: E402
from urts_motion.node import MotionPlanner  # noqa: E402
from urts_planning.core.allocator import AllocatorConfig  # noqa: E402
from urts_planning.core.deconfliction import LayerConfig  # noqa: E402
from urts_planning.core.peers import PeerConfig  # noqa: E402
from urts_planning.core.planner import PlannerConfig  # noqa: E402
from urts_planning.core.replanning import FollowConfig  # noqa: E402
from urts_planning.core.search_tasks import SearchConfig  # noqa: E402
from urts_planning.core.station import StationConfig  # noqa: E402
from urts_planning.path_planner_node import PathPlannerNode  # noqa: E402
from urts_planning.task_allocator_node import TaskAllocatorNode  # noqa: E402
from urts_sim_bridge.core.config import BridgeConfig  # noqa: E402
from urts_sim_bridge.node import SimBridge  # noqa: E402

SCENARIO = Path(__file__).resolve().parents[1] / "src" / "urts_bringup" / "scenarios" / "default.yaml"

NODES = [
    # the path planner's seed is its scenario's (PlannerConfig.with_scenario)
    (
        PathPlannerNode,
        "/team_1/biped_2",
        [
            (PeerConfig, ""),
            (PlannerConfig, "", PlannerConfig().with_scenario(load_scenario(SCENARIO))),
            (FollowConfig, ""),
        ],
    ),
    (
        TaskAllocatorNode,
        "/",
        [(StationConfig, ""), (AllocatorConfig, ""), (LayerConfig, "uav_"), (SearchConfig, "")],
    ),
    (MotionPlanner, "/team_1/biped_2", [(SequencerParams, "")]),
    (MotionPlanner, "/team_1/uav", [(UavReferenceParams, "")]),
    (SimBridge, "/", [(BridgeConfig, "")]),
    # the controller's defaults are its agent kind's (ControllerParams.for_kind)
    (ControllerNode, "/team_1/uav", [(ControllerTarget, ""), (ControllerParams, "", ControllerParams.for_kind("uav"))]),
    (
        ControllerNode,
        "/team_1/biped_2",
        [(ControllerTarget, ""), (ControllerParams, "", ControllerParams.for_kind("biped"))],
    ),
]


def _plain(value):
    return list(value) if isinstance(value, tuple) else value


@pytest.mark.parametrize(("node_class", "namespace", "configs"), NODES, ids=lambda v: getattr(v, "__name__", None))
def test_every_documented_field_is_a_parameter_with_the_core_default_and_its_description(
    node_class, namespace, configs
):
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=free_domain_id())
    args = ["--ros-args", "-r", f"__ns:={namespace}", "-p", f"scenario_file:={SCENARIO}"]
    node = node_class(context=context, cli_args=args)
    try:
        checked = 0
        for config, prefix, *instance in configs:
            for f in fields(config):
                doc = f.metadata.get("doc")
                if doc is None:
                    continue
                if instance:
                    default = getattr(instance[0], f.name)
                else:
                    default = f.default if f.default is not MISSING else f.default_factory()
                name = prefix + f.name
                value = node.get_parameter(name).value
                if name == "scenario_file":
                    default = str(SCENARIO)
                # a sequence reads back as the list or the tuple it was declared from
                assert _plain(value) == _plain(default), name
                descriptor = node.describe_parameter(name)
                assert descriptor.description == doc, name
                assert descriptor.read_only == (not f.metadata.get("dynamic", False)), name
                limits = f.metadata.get("range")
                declared = [*descriptor.integer_range, *descriptor.floating_point_range]
                assert [(r.from_value, r.to_value) for r in declared] == (
                    [] if limits is None else [(limits.low, limits.high)]
                ), name
                assert (limits is not None and limits.integer) == bool(descriptor.integer_range), name
                checked += 1
        assert checked >= len(configs), "a config without a documented field"
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
