"""Planner error codes, equal to the constants of urts_interfaces/action/ComputePathToPose.

Errors are values in the result, never exceptions across the graph (Nav2's
convention): every entry point of the planner returns one of these.
"""

from __future__ import annotations

from enum import IntEnum


class PlanError(IntEnum):
    NONE = 0
    UNKNOWN = 300
    INVALID_PLANNER = 301
    TF_ERROR = 302
    START_OUTSIDE_MAP = 303
    GOAL_OUTSIDE_MAP = 304
    START_OCCUPIED = 305
    GOAL_OCCUPIED = 306
    TIMEOUT = 307
    NO_VALID_PATH = 308
    NO_MAP = 309
