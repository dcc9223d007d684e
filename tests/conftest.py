"""Shared fixtures for the system tests: real processes, real DDS on loopback, a domain id per test."""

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
