"""The AgentStatus.msg and Task.msg constants as enums, value for value, so a node converts by value.

One definition for every package that reads or writes those messages (the behaviour planner calls the agent and
task types ``AgentKind`` and ``TaskKind``, the ground station ``AgentType`` and ``TaskType``); a test parses the
.msg files and compares (urts_behavior/test/test_msg_constants.py).
"""

from enum import IntEnum


class Health(IntEnum):
    """AgentStatus.msg HEALTH_*."""

    OK = 0
    DEGRADED = 1
    FALLEN = 2
    LOST = 3
    FAILED = 4


class AgentKind(IntEnum):
    """AgentStatus.msg TYPE_*."""

    UAV = 0
    BIPED = 1


class TaskKind(IntEnum):
    """Task.msg TYPE_*."""

    SEARCH = 0
    RESCUE = 1
    CONFIRM = 2
    GET_SUPPLIES = 3
