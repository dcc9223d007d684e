"""The deployed controller's configuration (core.deployment), without ROS: defaults in their ranges, a spec from
them for both agent kinds, and errors that name the parameter for values that cannot work."""

from dataclasses import fields, replace

import pytest

from urts_control.core.deployment import (
    ALL_MEASUREMENTS,
    SERVO_MEASUREMENTS,
    ControllerConfigError,
    ControllerParams,
    ControllerTarget,
    design_spec,
)


@pytest.mark.parametrize("kind, measured, dofs", [("uav", ALL_MEASUREMENTS, 6), ("biped", SERVO_MEASUREMENTS, 12)])
def test_every_default_lies_in_its_range_and_gives_a_spec(kind, measured, dofs):
    values = ControllerParams.for_kind(kind)
    for f in fields(ControllerParams):
        assert f.metadata["doc"], f.name
        assert getattr(values, f.name) is not None, f.name  # the kind's weights fill the kind-free None
        limits = f.metadata.get("range")
        if limits is not None:
            assert limits.low <= getattr(values, f.name) <= limits.high, f.name
            assert not limits.integer or isinstance(getattr(values, f.name), int), f.name
    spec, channels = design_spec(kind, values, measured)
    assert spec.n_dof == dofs and len(spec.q1) == 3 * dofs and spec.C0 == measured
    assert channels == (("position.x", "position.y", "position.z") if kind == "uav" else ())


@pytest.mark.parametrize(
    "change, named",
    [({"q1_e": [1.0, 2.0]}, "q1_e: needs 1 or 6 values"), ({"sensor_faults": ["position.w"]}, "sensor_faults:")],
)
def test_a_value_that_cannot_work_is_refused_naming_its_parameter(change, named):
    with pytest.raises(ControllerConfigError, match=named):
        design_spec("uav", replace(ControllerParams.for_kind("uav"), **change))


@pytest.mark.parametrize(
    "agent_kind, namespace, kind",
    [("", "/team_1/uav", "uav"), ("", "/team_2/biped_3", "biped"), ("biped", "/anywhere", "biped")],
)
def test_the_agent_kind_is_the_parameter_s_or_the_namespace_s(agent_kind, namespace, kind):
    assert ControllerTarget(agent_kind=agent_kind).kind(namespace) == kind


@pytest.mark.parametrize(
    "target, namespace, named",
    [
        (ControllerTarget(), "/robot", "agent_kind: empty and"),
        (ControllerTarget(agent_kind="boat"), "/team_1/uav", "agent_kind: must be uav or biped"),
        (ControllerTarget(scenario_file="/no/such.yaml"), "/team_1/uav", "scenario_file:"),
        (ControllerTarget(), "/team_9/uav", "scenario_file: .* has no agent"),
    ],
)
def test_a_target_the_scenario_cannot_give_is_refused_naming_its_parameter(target, namespace, named):
    with pytest.raises(ControllerConfigError, match=named):
        target.scenario_agent(namespace, target.kind(namespace))


def test_a_controller_of_the_wrong_kind_for_its_agent_is_refused():
    target = ControllerTarget(agent_kind="biped")
    with pytest.raises(ControllerConfigError, match="agent_kind: biped controller for /team_1/uav"):
        target.scenario_agent("/team_1/uav", target.kind("/team_1/uav"))
    agent, physics, _ = ControllerTarget().scenario_agent("/team_1/uav", "uav")
    assert agent.kind == "uav" and physics.control_period > 0
