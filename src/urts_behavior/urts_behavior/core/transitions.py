"""Every transition of the behaviour layer (paper Section II.C, Fig. 2), in one table per agent kind.

A row reads: in any of ``sources``, on ``event`` (and ``guard``, if any), apply
``effects`` in order, then go to ``target``. The first matching row wins; an
event with no matching row is ignored (for example a new plan while a biped
lies fallen: it replans after it gets up anyway).

Two targets are not behaviours:

* ``STAY`` keeps the behaviour (and its timers); only the effects apply.
* ``CONTINUE`` is the one "what next" rule, so that beta_n follows sigma_n
  (eq. (2)) the same way after every step (``BehaviorMachine._what_next``):

  1. a task that has no path: biped ``NO_PATH``; a UAV (it has no planner to
     ask) reports, abandons the task and hovers or stays landed;
  2. a UAV on the ground with work to do: ``TAKE_OFF``;
  3. a plan segment left: that segment's behaviour (walking, turning, look-
     around, flying; running and climbing too, which are then left at once
     through ``UNSUPPORTED``: they are never mapped to walking);
  4. a task whose destination is reached: its final action (put supplies for
     a rescue, get supplies, the UAV's look-around to confirm a victim), or
     for a search, the task is done;
  5. a plan used up short of the destination: ask for a replan and wait idle;
  6. otherwise idle: biped ``STANDING``; UAV ``HOVERING`` in the air,
     ``LANDED`` on the ground.

Entering some behaviours has its own effects (``ON_ENTRY``); entering a
non-exception behaviour whose motion is not supported posts ``UNSUPPORTED``.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum, auto

from urts_behavior.core.behaviors import Behavior, behaviors_of
from urts_common.msg_enums import AgentKind

B = Behavior


class Event(Enum):
    # task (from the ground station)
    TASK_ASSIGNED = auto()
    TASK_CLEARED = auto()  # done, failed, cancelled or preempted
    # plan (from the path planner)
    PLAN_RECEIVED = auto()  # a new or replanned sigma_n
    PLAN_EMPTY = auto()  # the planner found no path
    PLAN_TIMEOUT = auto()  # a task and no plan for plan_wait_s
    # motion (from the motion planner)
    MOTION_FAILED = auto()  # the running decision could not be turned into motion (no footstep plan)
    # odom
    ARRIVED = auto()  # at the end of the moving segment, within tolerance
    HEADING_REACHED = auto()
    ALTITUDE_REACHED = auto()
    TOUCHDOWN = auto()
    # timers
    ACTION_DONE = auto()
    SEGMENT_TIMEOUT = auto()
    REPLAN_RETRY = auto()
    NO_PATH_TIMEOUT = auto()
    IDLE_TIMEOUT = auto()
    # posted by the machine itself
    UNSUPPORTED = auto()
    # exceptions
    FALL_DETECTED = auto()
    UPRIGHT = auto()
    FALL_SETTLED = auto()
    RECOVERY_TIMEOUT = auto()
    STREAM_LOST = auto()  # references or measurements stopped arriving
    STREAM_RESTORED = auto()
    LOST_CONTROL_TIMEOUT = auto()


class Effect(Enum):
    SET_TASK = auto()  # adopt the event's task; keep the plan only if it ends at its destination
    CLEAR_TASK = auto()
    SET_PLAN = auto()  # segment the event's path into beta_n
    CLEAR_PLAN = auto()
    MARK_NO_PATH = auto()  # drop the plan and remember the planner has none
    ADVANCE_SEGMENT = auto()
    QUEUE_TASK = auto()  # hold the event's task until the running action ends
    QUEUE_PLAN = auto()
    ADOPT_QUEUED = auto()
    CLEAR_QUEUE = auto()
    MARK_WAYPOINT_VISITED = auto()
    LOAD_SUPPLIES = auto()
    UNLOAD_SUPPLIES = auto()
    TASK_DONE = auto()
    ABANDON_TASK = auto()  # give the task back: the status says why
    USE_RECOVERY_ATTEMPT = auto()
    MARK_AIRBORNE = auto()
    MARK_LANDED = auto()
    # outward: the node turns these into messages
    REQUEST_REPLAN = auto()
    REPORT_NO_PATH = auto()
    REPORT_NO_SUPPLIES = auto()
    REPORT_UNSUPPORTED = auto()
    REPORT_FAILURE = auto()


class Target(Enum):
    STAY = auto()
    CONTINUE = auto()


class Guard(Enum):
    RECOVERY_ATTEMPTS_LEFT = auto()
    NO_RECOVERY_ATTEMPTS_LEFT = auto()


@dataclass(frozen=True)
class Transition:
    name: str
    sources: frozenset[Behavior]
    event: Event
    target: Behavior | Target
    effects: tuple[Effect, ...] = ()
    guard: Guard | None = None


def _row(name, sources, event, target, *effects, guard=None) -> Transition:
    sources = frozenset({sources}) if isinstance(sources, Behavior) else frozenset(sources)
    return Transition(name, sources, event, target, tuple(effects), guard)


E, F, T = Event, Effect, Target
STAY, CONTINUE = T.STAY, T.CONTINUE

RECOVERABLE = frozenset({B.FALLEN, B.RECOVERING, B.LOST_CONTROL})
EXCEPTIONS = RECOVERABLE | {B.FAILED}


def _live(kind: AgentKind) -> frozenset[Behavior]:
    """Behaviours in which a fall or a lost stream is detected."""
    return behaviors_of(kind) - {B.FALLEN, B.RECOVERING, B.FAILED}


# ------------------------------------------------------------------ biped
_B_FOLLOW = {B.STANDING, B.WALKING, B.TURNING, B.NO_PATH}  # task and plan act at once
_B_TIMED = {B.LOOK_AROUND, B.GET_SUPPLIES, B.PUT_SUPPLIES}  # run to the end, inputs wait

BIPED_ROWS = (
    _row("biped.task", _B_FOLLOW, E.TASK_ASSIGNED, CONTINUE, F.SET_TASK),
    _row("biped.task_cleared", _B_FOLLOW, E.TASK_CLEARED, B.STANDING, F.CLEAR_TASK, F.CLEAR_PLAN),
    _row("biped.plan", _B_FOLLOW, E.PLAN_RECEIVED, CONTINUE, F.SET_PLAN),
    _row("biped.plan_empty", {B.STANDING, B.WALKING, B.TURNING}, E.PLAN_EMPTY, CONTINUE, F.MARK_NO_PATH),
    _row("biped.plan_timeout", B.STANDING, E.PLAN_TIMEOUT, CONTINUE, F.MARK_NO_PATH),
    _row("biped.arrived", B.WALKING, E.ARRIVED, CONTINUE, F.ADVANCE_SEGMENT),
    _row("biped.turned", B.TURNING, E.HEADING_REACHED, CONTINUE, F.ADVANCE_SEGMENT),
    _row("biped.segment_timeout", {B.WALKING, B.TURNING}, E.SEGMENT_TIMEOUT, CONTINUE, F.MARK_NO_PATH),
    _row("biped.motion_failed", {B.WALKING, B.TURNING}, E.MOTION_FAILED, CONTINUE, F.MARK_NO_PATH),
    _row("biped.unsupported", {B.RUNNING, B.CLIMBING}, E.UNSUPPORTED, CONTINUE, F.REPORT_UNSUPPORTED, F.MARK_NO_PATH),
    _row("biped.action.task", _B_TIMED, E.TASK_ASSIGNED, STAY, F.QUEUE_TASK),
    _row("biped.action.plan", _B_TIMED, E.PLAN_RECEIVED, STAY, F.QUEUE_PLAN),
    _row("biped.action.plan_empty", _B_TIMED, E.PLAN_EMPTY, STAY, F.QUEUE_PLAN),
    _row("biped.action.cancel", _B_TIMED, E.TASK_CLEARED, B.STANDING, F.CLEAR_TASK, F.CLEAR_PLAN, F.CLEAR_QUEUE),
    _row(
        "biped.look_around.done",
        B.LOOK_AROUND,
        E.ACTION_DONE,
        CONTINUE,
        F.MARK_WAYPOINT_VISITED,
        F.ADVANCE_SEGMENT,
        F.ADOPT_QUEUED,
    ),
    _row(
        "biped.get_supplies.done", B.GET_SUPPLIES, E.ACTION_DONE, CONTINUE, F.LOAD_SUPPLIES, F.TASK_DONE, F.ADOPT_QUEUED
    ),
    _row(
        "biped.put_supplies.done",
        B.PUT_SUPPLIES,
        E.ACTION_DONE,
        CONTINUE,
        F.UNLOAD_SUPPLIES,
        F.TASK_DONE,
        F.ADOPT_QUEUED,
    ),
    _row("biped.no_path.retry", B.NO_PATH, E.REPLAN_RETRY, STAY, F.REQUEST_REPLAN),
    _row("biped.no_path.escalate", B.NO_PATH, E.NO_PATH_TIMEOUT, B.STANDING, F.REPORT_NO_PATH, F.ABANDON_TASK),
)

# -------------------------------------------------------------------- UAV
_U_FOLLOW = {B.LANDED, B.HOVERING, B.FLYING, B.LANDING}

UAV_ROWS = (
    _row("uav.task", _U_FOLLOW, E.TASK_ASSIGNED, CONTINUE, F.SET_TASK),
    _row("uav.take_off.task", B.TAKE_OFF, E.TASK_ASSIGNED, STAY, F.SET_TASK),
    _row("uav.task_cleared", {B.HOVERING, B.FLYING}, E.TASK_CLEARED, CONTINUE, F.CLEAR_TASK, F.CLEAR_PLAN),
    _row(
        "uav.grounded.task_cleared", {B.LANDED, B.LANDING, B.TAKE_OFF}, E.TASK_CLEARED, STAY, F.CLEAR_TASK, F.CLEAR_PLAN
    ),
    _row("uav.plan", _U_FOLLOW, E.PLAN_RECEIVED, CONTINUE, F.SET_PLAN),
    _row("uav.take_off.plan", B.TAKE_OFF, E.PLAN_RECEIVED, STAY, F.SET_PLAN),
    _row("uav.plan_empty", {B.HOVERING, B.FLYING}, E.PLAN_EMPTY, CONTINUE, F.MARK_NO_PATH),
    _row("uav.motion_failed", B.FLYING, E.MOTION_FAILED, CONTINUE, F.MARK_NO_PATH),
    _row("uav.took_off", B.TAKE_OFF, E.ALTITUDE_REACHED, CONTINUE, F.MARK_AIRBORNE),
    _row("uav.arrived", B.FLYING, E.ARRIVED, CONTINUE, F.ADVANCE_SEGMENT),
    _row("uav.idle_land", B.HOVERING, E.IDLE_TIMEOUT, B.LANDING),
    _row("uav.touchdown", B.LANDING, E.TOUCHDOWN, B.LANDED, F.MARK_LANDED),
    _row("uav.look_around.task", B.UAV_LOOK_AROUND, E.TASK_ASSIGNED, STAY, F.QUEUE_TASK),
    _row("uav.look_around.plan", B.UAV_LOOK_AROUND, E.PLAN_RECEIVED, STAY, F.QUEUE_PLAN),
    _row("uav.look_around.plan_empty", B.UAV_LOOK_AROUND, E.PLAN_EMPTY, STAY, F.QUEUE_PLAN),
    _row(
        "uav.look_around.cancel",
        B.UAV_LOOK_AROUND,
        E.TASK_CLEARED,
        B.HOVERING,
        F.CLEAR_TASK,
        F.CLEAR_PLAN,
        F.CLEAR_QUEUE,
    ),
    _row("uav.look_around.done", B.UAV_LOOK_AROUND, E.ACTION_DONE, CONTINUE, F.TASK_DONE, F.ADOPT_QUEUED),
)


# ------------------------------------------------------------- exceptions
def _exception_rows(kind: AgentKind):
    prefix = "uav" if kind == AgentKind.UAV else "biped"
    live = _live(kind)
    return (
        _row(f"{prefix}.fall", live, E.FALL_DETECTED, B.FALLEN),
        _row(f"{prefix}.fallen.upright", B.FALLEN, E.UPRIGHT, CONTINUE, F.CLEAR_PLAN, F.REQUEST_REPLAN),
        _row(
            f"{prefix}.fallen.recover",
            B.FALLEN,
            E.FALL_SETTLED,
            B.RECOVERING,
            F.USE_RECOVERY_ATTEMPT,
            guard=Guard.RECOVERY_ATTEMPTS_LEFT,
        ),
        _row(
            f"{prefix}.fallen.fail",
            B.FALLEN,
            E.FALL_SETTLED,
            B.FAILED,
            F.REPORT_FAILURE,
            guard=Guard.NO_RECOVERY_ATTEMPTS_LEFT,
        ),
        _row(f"{prefix}.recovered", B.RECOVERING, E.UPRIGHT, CONTINUE, F.CLEAR_PLAN, F.REQUEST_REPLAN),
        _row(f"{prefix}.recovery_timeout", B.RECOVERING, E.RECOVERY_TIMEOUT, B.FALLEN),
        _row(f"{prefix}.lost_control", live - {B.LOST_CONTROL}, E.STREAM_LOST, B.LOST_CONTROL),
        _row(f"{prefix}.control_restored", B.LOST_CONTROL, E.STREAM_RESTORED, CONTINUE, F.CLEAR_PLAN, F.REQUEST_REPLAN),
        _row(f"{prefix}.lost_control.fail", B.LOST_CONTROL, E.LOST_CONTROL_TIMEOUT, B.FAILED, F.REPORT_FAILURE),
        _row(f"{prefix}.exception.task", RECOVERABLE, E.TASK_ASSIGNED, STAY, F.SET_TASK),
        _row(f"{prefix}.exception.task_cleared", RECOVERABLE, E.TASK_CLEARED, STAY, F.CLEAR_TASK, F.CLEAR_PLAN),
    )


#: The table of each agent kind: exceptions first, so they win over everything.
TABLES: dict[AgentKind, tuple[Transition, ...]] = {
    AgentKind.BIPED: _exception_rows(AgentKind.BIPED) + BIPED_ROWS,
    AgentKind.UAV: _exception_rows(AgentKind.UAV) + UAV_ROWS,
}

#: Effects of entering a behaviour, whichever row led there.
ON_ENTRY: dict[Behavior, tuple[Effect, ...]] = {
    B.NO_PATH: (F.REQUEST_REPLAN,),
}

#: Behaviours that end by themselves after a fixed time: (config field, event).
TIMED: dict[Behavior, tuple[str, Event]] = {
    B.LOOK_AROUND: ("look_around_s", E.ACTION_DONE),
    B.GET_SUPPLIES: ("get_supplies_s", E.ACTION_DONE),
    B.PUT_SUPPLIES: ("put_supplies_s", E.ACTION_DONE),
    B.UAV_LOOK_AROUND: ("look_around_s", E.ACTION_DONE),
    B.FALLEN: ("fall_settle_s", E.FALL_SETTLED),
    B.RECOVERING: ("recovery_timeout_s", E.RECOVERY_TIMEOUT),
    B.LOST_CONTROL: ("lost_control_fail_s", E.LOST_CONTROL_TIMEOUT),
}


def find_transition(kind: AgentKind, state: Behavior, event: Event, guard_holds) -> Transition | None:
    """The first row of ``kind``'s table for (state, event) whose guard holds."""
    for row in TABLES[kind]:
        if row.event == event and state in row.sources and (row.guard is None or guard_holds(row.guard)):
            return row
    return None
