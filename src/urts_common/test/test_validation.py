"""The shared validator on its own: every problem at once, each with its dotted field, one error at the end."""

import pytest

from urts_common.validation import MISSING, FieldReader, ValidationError, describe, is_finite, join, short


class DemoError(ValidationError):
    """An input file's problems, as ScenarioError and SpecError are."""


def test_every_problem_is_collected_with_its_field_and_raised_once_as_file_field_reason_lines():
    data = {"rate": -1, "name": 3, "axes": [1, "b", 3], "extra": True, "inner": {"n": 1.5, "color": "red"}}
    r = FieldReader()
    top = r.mapping(data, "", ("rate", "name", "axes", "inner", "mode"))
    assert r.number(top, "rate", "", positive=True) is None
    assert r.string(top, "name", "") is None
    assert r.vector(top, "axes", "", 3) is None
    assert r.choice(top, "mode", "", ("fast", "slow")) is None
    inner = r.section(top, "inner", "", ("n",))
    assert r.integer(inner, "n", "inner") is None
    assert r.problems == [
        ("extra", "unknown field (allowed: rate, name, axes, inner, mode)"),
        ("rate", "must be positive, got -1"),
        ("name", "must be a string, got int 3"),
        ("axes[1]", "must be a finite number, got str 'b'"),
        ("mode", "missing required field"),
        ("inner.color", "unknown field (allowed: n)"),
        ("inner.n", "must be an integer, got float 1.5"),
    ]
    with pytest.raises(DemoError) as err:
        r.raise_problems(DemoError, "demo.yaml")
    assert isinstance(err.value, ValueError)
    assert err.value.path == "demo.yaml" and err.value.problems == r.problems
    lines = str(err.value).splitlines()
    assert lines[0] == "demo.yaml: extra: unknown field (allowed: rate, name, axes, inner, mode)"
    assert lines[-1] == "demo.yaml: inner.n: must be an integer, got float 1.5"
    assert len(lines) == 7


def test_no_problem_raises_nothing_and_values_come_back_converted():
    data = {"rate": 2, "axes": [1, 2.5], "rows": [[1, 0], [0, 1]], "mode": "fast", "items": [1, 2]}
    r = FieldReader()
    top = r.mapping(data, "", tuple(data))
    assert r.number(top, "rate", "") == 2.0 and isinstance(r.number(top, "rate", ""), float)
    assert r.vector(top, "axes", "", 2) == (1.0, 2.5)
    assert r.matrix(top, "rows", "", 2) == ((1.0, 0.0), (0.0, 1.0))
    assert r.choice(top, "mode", "", ("fast", "slow")) == "fast"
    assert r.sequence(top, "items", "") == [1, 2]
    r.raise_problems(DemoError, "demo.yaml")
    assert r.problems == []


def test_optional_fields_absent_or_null_take_their_default_and_a_required_null_is_a_problem():
    r = FieldReader()
    node = {"a": None}
    assert r.number(node, "a", "top", default=1.5) == 1.5
    assert r.number(node, "b", "top", default=2.0) == 2.0
    assert r.section(node, "a", "top", ("x",), default={}) == {}
    assert r.problems == []
    assert r.number(node, "a", "top") is None
    assert r.problems == [("top.a", "must have a value, got nothing (null)")]
    assert r.get(node, "b", "top", MISSING) is None
    assert r.problems[-1] == ("top.b", "missing required field")


def test_a_node_that_had_a_problem_reads_as_none_without_echoes():
    r = FieldReader()
    section = r.section({"s": [1]}, "s", "top", ("x",))
    assert section is None
    assert r.number(section, "x", "top.s") is None
    assert r.sequence(section, "y", "top.s") == []
    assert r.section(section, "z", "top.s", ("w",)) is None
    assert r.problems == [("top.s", "must be a mapping, got list")]


def test_numbers_that_are_not_finite_or_not_numbers():
    r = FieldReader()
    node = {"nan": float("nan"), "big": 10**400, "flag": True, "neg": -1.0}
    for key in node:
        assert r.number(node, key, "") is None or key == "neg"
    assert r.number(node, "neg", "", nonnegative=True) is None
    assert [f for f, _ in r.problems] == ["nan", "big", "flag", "neg"]
    assert r.problems[1][1].startswith("must be finite, got int 1000") and r.problems[1][1].endswith("...")
    assert r.problems[2][1] == "must be a number, got bool True"
    assert r.problems[3][1] == "must not be negative, got -1.0"


def test_matrix_rows_and_vector_lengths_name_the_row_and_the_count():
    r = FieldReader()
    node = {"m": [[1, 2, 3], [1, 2]], "v": [1, 2], "empty": []}
    assert r.matrix(node, "m", "c", 3) is None
    assert r.vector(node, "v", "c", 3) is None
    assert r.matrix(node, "empty", "c", 3) is None
    assert r.problems == [
        ("c.m[1]", "must be a list of 3 numbers, got 2"),
        ("c.v", "must be a list of 3 numbers, got 2"),
        ("c.empty", "must be a list of rows of 3 numbers, got list"),
    ]


def test_string_and_choice_word_their_reasons():
    r = FieldReader()
    node = {"s": "rover", "c": "rover", "n": 3}
    assert r.string(node, "s", "", choices=("uav", "biped")) is None
    assert r.choice(node, "c", "", ("uav", "biped")) is None
    assert r.choice(node, "n", "", ("uav", "biped")) is None
    assert r.problems == [
        ("s", "unknown value 'rover' (expected one of uav, biped)"),
        ("c", "must be one of uav, biped, got 'rover'"),
        ("n", "must be one of uav, biped, got 3"),
    ]


def test_checked_records_a_field_reason_value_error():
    def check(value, where):
        if value < 0:
            raise ValueError(f"{where}.value: must not be negative")

    r = FieldReader()
    assert r.checked(check, 1, "p")
    assert not r.checked(check, -1, "p")
    assert r.problems == [("p.value", "must not be negative")]


def test_a_problem_of_the_whole_file_has_no_field():
    err = ValidationError("x.yaml", [("", "cannot read YAML"), ("a.b", "bad")])
    assert str(err) == "x.yaml: cannot read YAML\nx.yaml: a.b: bad"


def test_helpers():
    assert join("", "a") == "a" and join("a", "b") == "a.b" and join("", 3) == "3"
    assert describe(None) == "nothing (null)" and describe([1]) == "list" and describe(2.5) == "float 2.5"
    assert short("x" * 100) == repr("x" * 100)[:37] + "..."
    assert not is_finite(10**400) and is_finite(1)
