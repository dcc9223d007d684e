"""Shared map fixtures; puts this folder on sys.path so tests can import planning_maps."""

import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from planning_maps import empty_map, wall_map  # noqa: E402


@pytest.fixture
def open_map():
    return empty_map()


@pytest.fixture
def door_map():
    """Wall at x = 10 with a 2 m doorway at y in [7, 9]: every path goes through the door."""
    return wall_map(gap_y=(7.0, 9.0))


@pytest.fixture
def closed_map():
    """Wall at x = 10 from edge to edge: left and right halves are not connected."""
    return wall_map(gap_y=None)
