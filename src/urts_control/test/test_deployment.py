"""The deployed controller's configuration (core.deployment), without ROS: defaults in their ranges, a spec from
them for both agent kinds, and errors that name the parameter for values that cannot work."""

import pytest

from urts_control.core.deployment import (
    ALL_MEASUREMENTS,
    PARAMETERS,
    SERVO_MEASUREMENTS,
    ControllerConfigError,
    Range,
    default_parameters,
    design_spec,
)


@pytest.mark.parametrize("kind, measured, dofs", [("uav", ALL_MEASUREMENTS, 6), ("biped", SERVO_MEASUREMENTS, 12)])
def test_every_default_lies_in_its_range_and_gives_a_spec(kind, measured, dofs):
    values = default_parameters(kind)
    assert set(values) == set(PARAMETERS)
    for name, (_, text, limits) in PARAMETERS.items():
        assert text, name
        if isinstance(limits, Range):
            assert limits.low <= values[name] <= limits.high, name
            assert not limits.integer or isinstance(values[name], int), name
    spec, channels = design_spec(kind, values, measured)
    assert spec.n_dof == dofs and len(spec.q1) == 3 * dofs and spec.C0 == measured
    assert channels == (("position.x", "position.y", "position.z") if kind == "uav" else ())


@pytest.mark.parametrize(
    "change, named",
    [({"q1_e": [1.0, 2.0]}, "q1_e: needs 1 or 6 values"), ({"sensor_faults": ["position.w"]}, "sensor_faults:")],
)
def test_a_value_that_cannot_work_is_refused_naming_its_parameter(change, named):
    with pytest.raises(ControllerConfigError, match=named):
        design_spec("uav", {**default_parameters("uav"), **change})
