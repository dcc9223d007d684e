"""The behaviour set B of paper eq. (2) and Fig. 2, and the values the messages use.

``Behavior`` and ``Category`` mirror the constants of
urts_interfaces/msg/BehaviorState.msg value for value (a test parses the .msg
files and compares); ``Health``, ``AgentKind`` and ``TaskKind`` are
urts_common.msg_enums', shared with the ground station.

The paper splits B into "moving" behaviours (the position changes: walk,
run, climb, fly) and "actions" (it does not: get or put supplies, rotate to
look around, no path found, the robot falls). We keep falls and lost control
apart as "exceptions" (the message's CATEGORY_EXCEPTION) because they are
entered from any behaviour and never by the plan. Turning in place is an
action: the position does not change, only the heading.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from urts_common.msg_enums import AgentKind, Health


class Category(IntEnum):
    MOVING = 0
    ACTION = 1
    EXCEPTION = 2


class Behavior(IntEnum):
    # UAV
    TAKE_OFF = 0
    FLYING = 1
    HOVERING = 2
    UAV_LOOK_AROUND = 3
    LANDING = 4
    LANDED = 5
    # biped
    STANDING = 10
    WALKING = 11
    TURNING = 12
    LOOK_AROUND = 13
    GET_SUPPLIES = 14
    PUT_SUPPLIES = 15
    NO_PATH = 16
    RUNNING = 17
    CLIMBING = 18
    # exceptions (both kinds)
    FALLEN = 30
    RECOVERING = 31
    FAILED = 32
    LOST_CONTROL = 33


_UAV = frozenset({AgentKind.UAV})
_BIPED = frozenset({AgentKind.BIPED})
_BOTH = _UAV | _BIPED


@dataclass(frozen=True)
class BehaviorInfo:
    category: Category
    #: False where the motion planner has no motion design for it yet
    #: (BehaviorState.supported); the FSM never maps such a behaviour to another.
    supported: bool
    kinds: frozenset[AgentKind]


_M, _A, _E = Category.MOVING, Category.ACTION, Category.EXCEPTION

BEHAVIOR_INFO: dict[Behavior, BehaviorInfo] = {
    Behavior.TAKE_OFF: BehaviorInfo(_M, True, _UAV),
    Behavior.FLYING: BehaviorInfo(_M, True, _UAV),
    Behavior.HOVERING: BehaviorInfo(_A, True, _UAV),
    Behavior.UAV_LOOK_AROUND: BehaviorInfo(_A, True, _UAV),
    Behavior.LANDING: BehaviorInfo(_M, True, _UAV),
    Behavior.LANDED: BehaviorInfo(_A, True, _UAV),
    Behavior.STANDING: BehaviorInfo(_A, True, _BIPED),
    Behavior.WALKING: BehaviorInfo(_M, True, _BIPED),
    Behavior.TURNING: BehaviorInfo(_A, True, _BIPED),
    Behavior.LOOK_AROUND: BehaviorInfo(_A, True, _BIPED),
    Behavior.GET_SUPPLIES: BehaviorInfo(_A, True, _BIPED),
    Behavior.PUT_SUPPLIES: BehaviorInfo(_A, True, _BIPED),
    Behavior.NO_PATH: BehaviorInfo(_A, True, _BIPED),
    Behavior.RUNNING: BehaviorInfo(_M, False, _BIPED),
    Behavior.CLIMBING: BehaviorInfo(_M, False, _BIPED),
    Behavior.FALLEN: BehaviorInfo(_E, True, _BOTH),
    # No get-up motion exists: recovery succeeds only if the body is upright again.
    Behavior.RECOVERING: BehaviorInfo(_E, False, _BOTH),
    Behavior.FAILED: BehaviorInfo(_E, True, _BOTH),
    Behavior.LOST_CONTROL: BehaviorInfo(_E, True, _BOTH),
}


def category_of(behavior: Behavior) -> Category:
    return BEHAVIOR_INFO[behavior].category


def is_supported(behavior: Behavior) -> bool:
    return BEHAVIOR_INFO[behavior].supported


def behaviors_of(kind: AgentKind) -> frozenset[Behavior]:
    """Every behaviour an agent of this kind may be in."""
    return frozenset(b for b, info in BEHAVIOR_INFO.items() if kind in info.kinds)


def health_of(behavior: Behavior) -> Health:
    """Health implied by the behaviour alone (DEGRADED is added by the machine)."""
    return {
        Behavior.FALLEN: Health.FALLEN,
        Behavior.RECOVERING: Health.FALLEN,
        Behavior.LOST_CONTROL: Health.LOST,
        Behavior.FAILED: Health.FAILED,
    }.get(behavior, Health.OK)
