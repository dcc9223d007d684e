"""Shared fixtures for the system tests (real processes, real DDS on loopback, a domain id per test), and the
order of the whole suite's collection."""

import os

import pytest
from support import free_domain_id


@pytest.fixture
def domain_id():
    return free_domain_id()


@pytest.fixture
def ros_env(domain_id):
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(domain_id)
    return env


def pytest_collection_modifyitems(items):
    """Tests marked ``heavy`` first (a stable sort): ``./urts test`` runs the unit tests on every core with
    xdist's work stealing, and a minute-long test started last would leave the other cores idle."""
    items.sort(key=lambda item: item.get_closest_marker("heavy") is None)
