"""The node's parameters: every machine setting is one, overrides reach the machine, bad input exits 2."""

import os
import subprocess
import sys
from dataclasses import fields
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")

from support import free_domain_id  # noqa: E402

from urts_behavior.core.fall_detection import FallThresholds  # noqa: E402
from urts_behavior.core.machine import MachineConfig  # noqa: E402
from urts_behavior.core.segmentation import SegmentationConfig  # noqa: E402
from urts_behavior.node import BehaviorNode  # noqa: E402
from urts_common.msg_enums import AgentKind  # noqa: E402
from urts_common.scenario import load_scenario  # noqa: E402

SCENARIO = Path(__file__).resolve().parents[2] / "urts_bringup" / "scenarios" / "default.yaml"


def make_node(namespace, *params):
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=free_domain_id())
    args = ["--ros-args", "-r", f"__ns:={namespace}"]
    for p in params:
        args += ["-p", p]
    node = BehaviorNode(context=context, cli_args=args)
    return node, context


def close(node, context):
    node.destroy_node()
    rclpy.shutdown(context=context)


def test_every_machine_setting_is_a_documented_parameter_with_the_kinds_default():
    node, context = make_node("/team_1/biped_3")
    try:
        expected = MachineConfig.for_kind(AgentKind.BIPED)
        for config, defaults, prefix in (
            (MachineConfig, expected, ""),
            (SegmentationConfig, expected.segmentation, ""),
            (FallThresholds, expected.fall, "fall."),
        ):
            for f in fields(config):
                if f.name in ("segmentation", "fall"):
                    continue
                assert f.metadata.get("doc"), f"{config.__name__}.{f.name} has no doc"
                assert node.describe_parameter(prefix + f.name).description == f.metadata["doc"]
                value = getattr(defaults, f.name)
                declared = node.get_parameter(prefix + f.name).value
                assert declared == (f.metadata["off"][0] if value is None else value), prefix + f.name
        assert node.config == expected
    finally:
        close(node, context)


def test_overrides_reach_the_machine_and_off_values_disable():
    node, context = make_node(
        "/team_1/biped_3",
        "look_around_s:=4.0",
        "turn_threshold:=0.0",
        "fall.fallen_height:=-1.0",
        "fall.upright_height:=-1.0",
        "max_recovery_attempts:=3",
    )
    try:
        assert node.kind == AgentKind.BIPED
        cfg = node.config
        assert cfg.look_around_s == 4.0 and cfg.max_recovery_attempts == 3
        assert cfg.segmentation.turn_threshold is None and cfg.fall.fallen_height is None
        assert cfg.put_supplies_s == MachineConfig().put_supplies_s  # untouched keeps the default
        assert node.describe_parameter("no_path_escalate_s").description
    finally:
        close(node, context)


def test_uav_defaults_and_the_scenario_flight_altitude():
    node, context = make_node("/team_1/uav", f"scenario_file:={SCENARIO}")
    try:
        altitude = load_scenario(SCENARIO).agent("/team_1/uav").flight_altitude
        assert node.kind == AgentKind.UAV and node.config.plan_from_task
        assert node.config.takeoff_altitude == pytest.approx(altitude)
        assert node.config.segmentation.turn_threshold is None and node.config.fall.fallen_height is None
    finally:
        close(node, context)


def test_a_namespace_that_is_no_agent_exits_2():
    code = "import sys; from urts_behavior.node import main; sys.exit(main())"
    run = subprocess.run(
        [sys.executable, "-c", code, "--ros-args", "-r", "__ns:=/somewhere"],
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": str(free_domain_id())},
    )
    assert run.returncode == 2 and "not an agent namespace" in run.stderr
