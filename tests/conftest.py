"""Shared fixtures for the system tests: real processes, real DDS on loopback, a domain id per test."""
import itertools
import os

import pytest

_counter = itertools.count()


@pytest.fixture
def domain_id():
    """A ROS_DOMAIN_ID in 10..99 that no other test of this run uses (ids above 101 collide with ephemeral ports)."""
    return 10 + (os.getpid() + next(_counter)) % 90


@pytest.fixture
def ros_env(domain_id):
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(domain_id)
    return env
