"""Fuzzing the scenario loader (hypothesis): a broken scenario is a ScenarioError, never a traceback.

The default scenario's document is mutated a few times per example: random leaves and subtrees replaced by
random YAML values (null, bools, integers, floats with nan, inf and huge ones, strings, lists, mappings) or by
a copy of another subtree, keys deleted, unknown keys added. ``parse_scenario`` must then either return a
scenario that holds up (finite numbers, everything inside the area) or raise ScenarioError naming fields and
reasons; any other exception is a defect of the loader. A second property does the same for the file's text
through ``load_scenario``.
"""

import copy
import math
from dataclasses import fields, is_dataclass

import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from support import DEFAULT_SCENARIO

from urts_common.scenario import Scenario, ScenarioError, fault_channel_names, load_scenario, parse_scenario
from urts_common.signals import sample

DEFAULT_TEXT = DEFAULT_SCENARIO.read_text()
DEFAULT_DATA = yaml.safe_load(DEFAULT_TEXT)
# and a fault on a whole agent, for the mutations to reach its fields too
DEFAULT_DATA["faults"].append({"agent": "/team_1/biped_3", "target": "agent", "kind": "disable", "start": 30.0})


def _field_names(node, out):
    if isinstance(node, dict):
        for key, value in node.items():
            out.add(key)
            _field_names(value, out)
    elif isinstance(node, list):
        for item in node:
            _field_names(item, out)
    return out


#: Real field names (and a few profile ones) so that added keys are sometimes known ones.
FIELD_NAMES = sorted(
    _field_names(DEFAULT_DATA, set())
    | {"terms", "period", "stop", "start", "depot", "vertices", "height", "mass", "inertia", "leg_masses", "watchdog"}
)

special_numbers = st.sampled_from(
    [
        0,
        1,
        -1,
        0.0,
        -0.0,
        1e-300,
        5e-324,
        1e300,
        1.7e308,
        -1e300,
        10**400,
        -(10**400),
        2**63,
        math.nan,
        math.inf,
        -math.inf,
        0.001,
        0.01,
        20.0,
        3,
    ]
)
numbers = st.one_of(
    special_numbers,
    st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-30.0, 30.0),
)
scalars = st.one_of(
    st.none(),
    st.booleans(),
    numbers,
    st.text(max_size=8),
    st.sampled_from(
        [
            "uav",
            "biped",
            "box",
            "polygon",
            "sensor",
            "actuator",
            "coupling",
            "sum",
            "bias",
            "ftc",
            "/team_1/uav",
            "/team_1/biped_2",
            "default",
            "paper",
            "agent",
            "disable",
            "",
        ]
    ),
)
keys = st.one_of(st.sampled_from(FIELD_NAMES), st.text(max_size=6), st.integers(-3, 3), st.none(), st.booleans())
yaml_values = st.recursive(
    scalars,
    lambda children: st.one_of(
        st.lists(children, max_size=4),
        st.lists(numbers, min_size=1, max_size=4),
        st.dictionaries(keys, children, max_size=4),
    ),
    max_leaves=12,
)


def _paths(node, prefix=()):
    """Every place in the document: (path, value), the root first."""
    yield prefix, node
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for key, value in list(items):
        yield from _paths(value, prefix + (key,))


def _at(node, path):
    for key in path:
        node = node[key]
    return node


def _mutate(data, draw):
    """One random edit in place; returns the document (the root may be replaced)."""
    places = list(_paths(data))
    path, target = places[draw(st.integers(0, len(places) - 1))]
    action = draw(st.sampled_from(["replace", "replace", "copy", "delete", "add"]))
    if action == "add" and isinstance(target, (dict, list)):
        value = draw(yaml_values)
        if isinstance(target, dict):
            target[draw(keys)] = value
        else:
            target.append(copy.deepcopy(draw(st.sampled_from(target))) if target and draw(st.booleans()) else value)
        return data
    if not path:  # the root itself: replace it (rarely useful, so only when drawn)
        return draw(yaml_values) if action == "replace" else data
    parent, key = _at(data, path[:-1]), path[-1]
    if action == "delete":
        del parent[key]
    elif action == "copy":
        parent[key] = copy.deepcopy(places[draw(st.integers(0, len(places) - 1))][1])
    else:
        parent[key] = draw(yaml_values)
    return data


def _numbers_in(value):
    if is_dataclass(value):
        for f in fields(value):
            yield from _numbers_in(getattr(value, f.name))
    elif isinstance(value, (tuple, list)):
        for v in value:
            yield from _numbers_in(v)
    elif isinstance(value, dict):
        for v in value.values():
            yield from _numbers_in(v)
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        yield value


def _assert_sound(s: Scenario):
    """What an accepted scenario promises the nodes."""
    assert isinstance(s.seed, int) and s.seed >= 0  # any size: it seeds numpy's SeedSequence
    numbers = list(
        _numbers_in((s.duration, s.area, s.physics, s.wind, s.teams, s.obstacles, [v.position for v in s.victims]))
    )
    assert all(math.isfinite(v) for v in numbers), numbers
    profile_numbers = [v for f in s.faults for v in _numbers_in(f.profile)]
    assert all(math.isfinite(v) or v == math.inf for v in profile_numbers), profile_numbers  # stop: .inf
    for f in s.faults:
        assert all(math.isfinite(v) for v in sample(f.profile, [k * s.duration / 50 for k in range(51)])), f
    assert s.teams and s.physics.steps_per_control >= 1 and s.physics.dt > 0
    assert s.wind.gust_period >= 2 * s.physics.dt
    assert 0 < s.area.map_resolution <= min(s.area.size_x, s.area.size_y)
    for point in [a.spawn[:2] for a in s.agents()] + [v.position for v in s.victims]:
        assert 0 <= point[0] <= s.area.size_x and 0 <= point[1] <= s.area.size_y, point
    for f in s.faults:
        assert all(0 <= c < len(fault_channel_names(s.agent(f.agent).kind, f.target)) for c in f.channels)
    assert len({d.agent for d in s.disables}) == len(s.disables)
    for d in s.disables:
        s.agent(d.agent)
        assert 0 <= d.start < s.duration, d


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_a_mutated_scenario_parses_or_raises_scenario_error(data):
    doc = copy.deepcopy(DEFAULT_DATA)
    for _ in range(data.draw(st.integers(1, 4), label="edits")):
        doc = _mutate(doc, data.draw)
    try:
        scenario = parse_scenario(doc, "fuzz.yaml")
    except ScenarioError as err:
        assert err.problems and all(isinstance(f, str) and isinstance(r, str) and r for f, r in err.problems)
        assert all(len(line) < 400 for line in str(err).splitlines()), str(err)
        event("rejected")
        return
    event("accepted")
    _assert_sound(scenario)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(
        st.tuples(
            st.integers(0, len(DEFAULT_TEXT)),
            st.integers(0, 12),
            st.sampled_from(
                [
                    "",
                    "[",
                    "]",
                    "{",
                    "}",
                    ":",
                    " ",
                    "\n",
                    "-",
                    "'",
                    '"',
                    "\t",
                    "&a",
                    "*a",
                    "!!",
                    ".nan",
                    ".inf",
                    "1e400",
                    "?",
                    ",",
                    "#",
                    "\x00",
                    "null",
                    "\udcff",
                ]
            ),
        ),  # written as the byte 0xff: not UTF-8
        min_size=1,
        max_size=4,
    )
)
def test_a_mangled_scenario_file_loads_or_raises_scenario_error(tmp_path_factory, edits):
    text = DEFAULT_TEXT
    for at, cut, insert in edits:
        at = min(at, len(text))
        text = text[:at] + insert + text[at + cut :]
    path = tmp_path_factory.mktemp("fuzz") / "mangled.yaml"
    path.write_bytes(text.encode("utf-8", errors="surrogateescape"))
    try:
        scenario = load_scenario(path)
    except ScenarioError as err:
        assert err.problems and str(path) in str(err)
        event("rejected")
        return
    event("accepted")
    _assert_sound(scenario)


def test_the_fuzzed_document_starts_valid():
    _assert_sound(parse_scenario(copy.deepcopy(DEFAULT_DATA)))
