"""The core enums mirror the .msg constants value for value (parsed from the .msg text)."""

import re
from pathlib import Path

import pytest

from urts_behavior.core.behaviors import BEHAVIOR_INFO, Behavior, Category, behaviors_of
from urts_common.msg_enums import AgentKind, Health, TaskKind

MSG_DIR = Path(__file__).resolve().parents[2] / "urts_interfaces" / "msg"
_CONSTANT = re.compile(r"^\s*uint8\s+([A-Z][A-Z0-9_]*)\s*=\s*(\d+)")


def msg_constants(name: str) -> dict:
    constants = {}
    for line in (MSG_DIR / f"{name}.msg").read_text().splitlines():
        match = _CONSTANT.match(line.split("#", 1)[0])
        if match:
            constants[match.group(1)] = int(match.group(2))
    return constants


def _with_prefix(constants: dict, prefix: str) -> dict:
    return {k[len(prefix) :]: v for k, v in constants.items() if k.startswith(prefix)}


def test_behavior_enum_equals_behavior_state_msg():
    constants = msg_constants("BehaviorState")
    behaviours = {k: v for k, v in constants.items() if not k.startswith("CATEGORY_")}
    assert behaviours == {b.name: b.value for b in Behavior}
    assert _with_prefix(constants, "CATEGORY_") == {c.name: c.value for c in Category}
    assert len(behaviours) == 19  # the parser found every line, not only some


def test_health_agent_type_and_task_type_equal_their_msgs():
    status = msg_constants("AgentStatus")
    assert _with_prefix(status, "HEALTH_") == {h.name: h.value for h in Health}
    assert _with_prefix(status, "TYPE_") == {k.name: k.value for k in AgentKind}
    assert _with_prefix(msg_constants("Task"), "TYPE_") == {k.name: k.value for k in TaskKind}


def test_generated_message_class_agrees_when_built():
    msg = pytest.importorskip("urts_interfaces.msg", reason="urts_interfaces not built (./urts setup)")
    for b in Behavior:
        assert getattr(msg.BehaviorState, b.name) == b.value
    for h in Health:
        assert getattr(msg.AgentStatus, f"HEALTH_{h.name}") == h.value


def test_every_behaviour_has_info_and_the_kinds_split_as_fig_2():
    assert set(BEHAVIOR_INFO) == set(Behavior)
    exceptions = {Behavior.FALLEN, Behavior.RECOVERING, Behavior.FAILED, Behavior.LOST_CONTROL}
    assert behaviors_of(AgentKind.UAV) == {b for b in Behavior if b.value < 10} | exceptions
    assert behaviors_of(AgentKind.BIPED) == {b for b in Behavior if 10 <= b.value < 30} | exceptions
    # Running and climbing are in the set, flagged as having no motion yet.
    assert not BEHAVIOR_INFO[Behavior.RUNNING].supported and not BEHAVIOR_INFO[Behavior.CLIMBING].supported
    assert BEHAVIOR_INFO[Behavior.WALKING].supported and BEHAVIOR_INFO[Behavior.FLYING].supported
