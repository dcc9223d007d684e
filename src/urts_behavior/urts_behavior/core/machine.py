"""The behaviour layer of one agent: it holds beta_n (eq. (2)) at every moment.

``BehaviorMachine`` turns inputs (task, plan, odom, reference arrivals) and
the passing of time into events, and runs them through the transition table
of ``transitions.py``; it never leaves an agent without a behaviour. All times
are float seconds of sim time passed in by the caller, so the machine runs
the same inside a node, a test or a notebook.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np

from urts_behavior.core.behaviors import Behavior, Category, behaviors_of, category_of, health_of, is_supported
from urts_behavior.core.fall_detection import FallDetector, FallThresholds, Posture
from urts_behavior.core.segmentation import Segment, SegmentationConfig, length_ahead, segment_plan
from urts_behavior.core.task import TaskSpec, final_action
from urts_behavior.core.transitions import EXCEPTIONS, ON_ENTRY, TIMED, Effect, Event, Guard, Target, find_transition
from urts_common.frames import wrap_angle
from urts_common.msg_enums import AgentKind, Health, TaskKind
from urts_common.parameters import parameter

B = Behavior
_EMPTY = np.zeros((0, 3))
#: A decision's stamp read back from a message (integer nanoseconds) against the machine's float seconds, s
DECISION_STAMP_TOLERANCE_S = 1e-6


@dataclass(frozen=True)
class MachineConfig:
    """Tolerances, durations and timeouts. Defaults per kind from ``for_kind``."""

    arrival_tolerance: float = parameter(
        0.15, "Distance to a segment's end that counts as arrived, m (horizontal for a biped)"
    )
    goal_tolerance: float = parameter(
        0.3, "Horizontal distance to the task destination that counts as there, m (>= arrival_tolerance)"
    )
    yaw_tolerance: float = parameter(0.15, "Heading error that ends a turn in place, rad")
    takeoff_altitude: float = parameter(
        2.0, "UAV take-off altitude when the route gives none, m (scenario: flight_altitude)"
    )
    altitude_tolerance: float = parameter(0.15, "Altitude error that ends a take-off, m")
    landed_height: float = parameter(0.1, "Height above ground that counts as touched down, m")
    look_around_s: float = parameter(8.0, "Duration of a look-around, sim s")
    get_supplies_s: float = parameter(3.0, "Duration of getting supplies, sim s")
    put_supplies_s: float = parameter(3.0, "Duration of putting supplies down, sim s")
    plan_wait_s: float = parameter(5.0, "A task and no plan for this long counts as no path, sim s")
    replan_retry_s: float = parameter(2.0, "In no-path, ask for a replan this often, sim s")
    no_path_escalate_s: float = parameter(10.0, "In no-path this long: give the task back to the ground station, sim s")
    segment_margin_s: float = parameter(10.0, "Walking/turning segment budget = margin + length / min speed, sim s")
    min_walk_speed: float = parameter(0.03, "Slowest walking that still counts as progress, m/s")
    min_yaw_rate: float = parameter(0.1, "Slowest turning in place that still counts as progress, rad/s")
    fall_settle_s: float = parameter(1.0, "Time lying still after a fall before a recovery attempt, sim s")
    recovery_timeout_s: float = parameter(5.0, "A recovery attempt that does not end upright within this fails, sim s")
    max_recovery_attempts: int = parameter(1, "Recovery attempts before a fall is a permanent failure")
    measurement_timeout_s: float = parameter(1.0, "Odom silence that counts as lost control, sim s")
    # The motion planner is not in lockstep: sim time runs on while it computes a new pattern.
    reference_timeout_s: float = parameter(
        3.0, "Reference silence while moving that counts as lost control, sim s (0: not checked)"
    )
    # Before the very first reference: the motion planner may still be discovering us (DDS discovery takes
    # up to 3 s wall, which is 7 sim s at a real-time factor of 2.5).
    first_reference_timeout_s: float = parameter(
        10.0, "The same before the first reference ever arrives (start-up discovery), sim s"
    )
    lost_control_fail_s: float = parameter(5.0, "Lost control this long is a permanent failure, sim s")
    land_after_idle_s: float = parameter(30.0, "A UAV hovering with nothing to do lands after this, sim s")
    initial_payload: int = parameter(1, "Supply units carried at start")
    payload_capacity: int = parameter(1, "Supply units after getting supplies")
    run_priority: float = parameter(
        math.inf, "Tasks at least this urgent ask for running (not supported yet: reported, never walked)"
    )
    look_around_at_search_waypoints: bool = parameter(True, "Stop and look around at each search waypoint on the path")
    plan_from_task: bool = parameter(
        False, "Follow the task's waypoints directly instead of a planner's plan (UAVs, Assumption 2.4)"
    )
    segmentation: SegmentationConfig = SegmentationConfig()
    fall: FallThresholds = field(default_factory=FallThresholds.biped)

    def __post_init__(self):
        if self.goal_tolerance < self.arrival_tolerance:
            raise ValueError("goal_tolerance must be >= arrival_tolerance")
        for name in (
            "arrival_tolerance",
            "yaw_tolerance",
            "altitude_tolerance",
            "measurement_timeout_s",
            "lost_control_fail_s",
            "min_walk_speed",
            "min_yaw_rate",
        ):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0")
        if self.max_recovery_attempts < 0 or self.initial_payload < 0 or self.payload_capacity < self.initial_payload:
            raise ValueError("need max_recovery_attempts >= 0 and 0 <= initial_payload <= payload_capacity")

    @staticmethod
    def for_kind(kind: AgentKind, **overrides) -> MachineConfig:
        if kind == AgentKind.UAV:
            base = MachineConfig(
                arrival_tolerance=0.3,
                goal_tolerance=0.5,
                max_recovery_attempts=0,
                initial_payload=0,
                payload_capacity=0,
                look_around_at_search_waypoints=False,
                plan_from_task=True,
                segmentation=SegmentationConfig(turn_threshold=None, max_walk_slope=None),
                fall=FallThresholds.uav(),
            )
        else:
            base = MachineConfig()
        return replace(base, **overrides)


@dataclass(frozen=True)
class AgentPose:
    """What odom tells the behaviour layer: map-frame position, heading, base tilt."""

    position: np.ndarray
    yaw: float = 0.0
    tilt: float = 0.0


@dataclass(frozen=True)
class Snapshot:
    """The behaviour now: what BehaviorState carries."""

    behavior: Behavior
    segment: np.ndarray  # (M, 3); empty for actions and exceptions
    segment_index: int
    task_id: str
    target_yaw: float
    since: float

    @property
    def category(self) -> Category:
        return category_of(self.behavior)

    @property
    def supported(self) -> bool:
        return is_supported(self.behavior)


@dataclass(frozen=True)
class Status:
    """What AgentStatus carries for the ground station."""

    position: np.ndarray
    yaw: float
    behavior: Behavior
    task_id: str
    task_progress: float
    health: Health
    payload: int
    message: str


@dataclass
class Step:
    """What one input did: behaviours entered (in order), effects applied, rows fired."""

    entered: list[Snapshot] = field(default_factory=list)
    effects: list[Effect] = field(default_factory=list)
    rows: list[str] = field(default_factory=list)

    @property
    def replan_requested(self) -> bool:
        return Effect.REQUEST_REPLAN in self.effects


class StreamLoss(Enum):
    MEASUREMENT = "measurements (odom) stopped arriving"
    REFERENCE = "references stopped arriving while moving"


class BehaviorMachine:
    """Behaviour FSM of one agent. Feed it with ``on_*`` and ``tick``; read ``snapshot`` and ``status``."""

    def __init__(self, kind: AgentKind, now: float, config: MachineConfig | None = None, pose: AgentPose | None = None):
        self.kind = AgentKind(kind)
        self.config = config or MachineConfig.for_kind(self.kind)
        self._fall = FallDetector(self.config.fall)
        self._now = float(now)
        self.pose = pose or AgentPose(np.zeros(3))
        self.task: TaskSpec | None = None
        self.payload = self.config.initial_payload
        self._airborne = False
        self._plan: np.ndarray | None = None
        self._segments: list[Segment] = []
        self._length_from = np.zeros(0)
        self._index = 0
        self._stop_waypoints: list[int] = []  # task waypoint index of each segmentation stop
        self._visited: set = set()
        self._uav_next_waypoint = 0
        self._no_path = False
        self._no_path_since: float | None = None
        self._last_replan_request = -math.inf
        self._task_since = self._now
        self._queued_task: TaskSpec | None = None
        self._queued_plan: np.ndarray | None = None
        self._recovery_attempts = 0
        self._last_odom = self._now
        self._last_reference = -math.inf
        self._reference_restarted_at = -math.inf  # a node on the reference's path was started again then
        self._loss: StreamLoss | None = None
        self._progress = 0.0
        self._plan_length = 0.0
        self._report_task_id = ""
        self._message = ""
        self._degraded = False
        self._step = Step()
        self.state = B.LANDED if self.kind == AgentKind.UAV else B.STANDING
        self._entered_at = self._now
        self._segment: Segment | None = None
        self._segment_points = _EMPTY
        self._segment_budget = math.inf
        self._target_yaw = self.pose.yaw

    # ------------------------------------------------------------ inputs
    def on_task(self, task: TaskSpec | None, now: float) -> Step:
        """The current assignment (None: none). A re-publication of the same task changes nothing."""
        self._begin(now)
        current = self._queued_task or self.task
        if task is None:
            if current is not None:
                self._fire(Event.TASK_CLEARED)
        elif current is None or not task.same_as(current):
            self._fire(Event.TASK_ASSIGNED, task)
        return self._end()

    def on_task_ended(self, task_id: str, now: float) -> Step:
        """The ground station closed a task (done, failed, cancelled, preempted)."""
        self._begin(now)
        if self._queued_task is not None and self._queued_task.id == task_id:
            self._queued_task = None  # it never started: nothing to stop
        elif self.task is not None and self.task.id == task_id:
            self._fire(Event.TASK_CLEARED)
        return self._end()

    def on_plan(self, points, now: float) -> Step:
        """A new or replanned sigma_n, (N, 3) in the map frame; empty: the planner found no path."""
        self._begin(now)
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        self._fire(Event.PLAN_RECEIVED if len(pts) else Event.PLAN_EMPTY, pts)
        return self._end()

    def on_odom(self, pose: AgentPose, now: float) -> Step:
        self._begin(now)
        self.pose = AgentPose(np.asarray(pose.position, dtype=float).reshape(3), float(pose.yaw), float(pose.tilt))
        self._last_odom = self._now
        posture = self._fall.update(self.pose.tilt, self._height(), self._now)
        if posture == Posture.FALLEN:
            self._fire(Event.FALL_DETECTED)
        elif posture == Posture.UPRIGHT:
            self._fire(Event.UPRIGHT)
        if self.state == B.LOST_CONTROL and self._loss == StreamLoss.MEASUREMENT:
            self._fire(Event.STREAM_RESTORED)
        self._track_uav_waypoints()
        arrival = self._arrival_event()
        if arrival is not None:
            self._fire(arrival)
        return self._end()

    def on_reference(self, now: float) -> Step:
        """A reference (motion planner output) arrived; only its timing matters here."""
        self._begin(now)
        self._last_reference = self._now
        if self.state == B.LOST_CONTROL and self._loss == StreamLoss.REFERENCE:
            self._fire(Event.STREAM_RESTORED)
        return self._end()

    def on_motion_failure(self, decided_at: float, now: float) -> Step:
        """The motion planner could not turn the decision stamped ``decided_at`` into motion (a footstep plan that
        failed, urts_interfaces/MotionFailure). If it is the running one, its plan is dropped and another asked
        for at once, as when its time budget runs out, seconds sooner; a failure of an older decision is stale."""
        self._begin(now)
        if decided_at >= self._entered_at - DECISION_STAMP_TOLERANCE_S:
            self._fire(Event.MOTION_FAILED)
        return self._end()

    def on_restart(self, now: float) -> Step:
        """A node on this agent's reference path (motion planner, controller) is being started again: its new
        reference stream gets the start-up allowance (``first_reference_timeout_s``) from now, as the first did
        (discovery of the new node can take seconds of wall time while sim time runs)."""
        self._begin(now)
        self._last_reference = -math.inf
        self._reference_restarted_at = self._now
        return self._end()

    def tick(self, now: float) -> Step:
        """Let time pass: timers and stream watchdogs."""
        self._begin(now)
        for event in self._due_events():
            self._fire(event)
        return self._end()

    def fire(self, event: Event, payload=None, now: float | None = None) -> Step:
        """Run one raw event through the table (tests and tools; the ``on_*`` inputs derive events)."""
        self._begin(self._now if now is None else now)
        self._fire(event, payload)
        return self._end()

    # ----------------------------------------------------------- outputs
    def snapshot(self) -> Snapshot:
        task_id = self.task.id if self.task is not None else ""
        return Snapshot(self.state, self._segment_points, self._index, task_id, self._target_yaw, self._entered_at)

    def status(self) -> Status:
        health = health_of(self.state)
        if health == Health.OK and self._degraded:
            health = Health.DEGRADED
        task_id = self.task.id if self.task is not None else self._report_task_id
        return Status(
            self.pose.position.copy(),
            self.pose.yaw,
            self.state,
            task_id,
            self._progress,
            health,
            self.payload,
            self._message,
        )

    @property
    def segments(self) -> tuple[Segment, ...]:
        return tuple(self._segments)

    @property
    def queued_task(self) -> TaskSpec | None:
        return self._queued_task

    # ------------------------------------------------------- the engine
    def _begin(self, now: float) -> None:
        self._now = max(self._now, float(now))
        self._step = Step()

    def _end(self) -> Step:
        self._update_progress()
        return self._step

    def _fire(self, event: Event, payload=None) -> None:
        row = find_transition(self.kind, self.state, event, self._guard)
        if row is None:
            return
        self._step.rows.append(row.name)
        self._apply_all(row.effects, payload)
        if row.target is Target.STAY:
            return
        if row.target is Target.CONTINUE:
            target, segment, effects = self._what_next()
            self._apply_all(effects, None)
        else:
            target, segment = row.target, None
        self._enter(target, segment)

    def _guard(self, guard: Guard) -> bool:
        left = self._recovery_attempts < self.config.max_recovery_attempts
        return left if guard == Guard.RECOVERY_ATTEMPTS_LEFT else not left

    def _enter(self, behavior: Behavior, segment: Segment | None) -> None:
        assert behavior in behaviors_of(self.kind), f"{behavior.name} is not a {self.kind.name} behaviour"
        self.state = behavior
        self._entered_at = self._now
        self._segment = segment
        self._segment_points, self._target_yaw = self._motion_for(behavior, segment)
        self._segment_budget = self._budget_for(behavior, segment)
        if category_of(behavior) == Category.MOVING and is_supported(behavior):
            self._no_path_since = None  # it moves again: a later no-path starts its own clock
        if behavior == B.NO_PATH and self._no_path_since is None:
            self._no_path_since = self._now
        self._step.entered.append(self.snapshot())
        self._apply_all(ON_ENTRY.get(behavior, ()), None)
        if not is_supported(behavior) and behavior not in EXCEPTIONS:
            self._fire(Event.UNSUPPORTED)

    def _motion_for(self, behavior: Behavior, segment: Segment | None) -> tuple[np.ndarray, float]:
        """The path slice and heading BehaviorState carries for ``behavior``."""
        here, yaw = self.pose.position, self.pose.yaw
        if behavior == B.TAKE_OFF:
            return np.array([here, [here[0], here[1], self._takeoff_altitude()]]), yaw
        if behavior == B.LANDING:
            return np.array([here, [here[0], here[1], 0.0]]), yaw
        if segment is not None and category_of(behavior) == Category.MOVING:
            return segment.points, segment.target_yaw
        if segment is not None and behavior == B.TURNING:
            return _EMPTY, segment.target_yaw
        return _EMPTY, yaw

    def _what_next(self) -> tuple[Behavior, Segment | None, tuple[Effect, ...]]:
        """CONTINUE: the "what next" rule documented in transitions.py, steps 1-6."""
        uav = self.kind == AgentKind.UAV
        idle = (B.HOVERING if self._airborne else B.LANDED) if uav else B.STANDING
        task = self.task
        if self._no_path and task is not None:  # 1
            return (idle, None, (Effect.REPORT_NO_PATH, Effect.ABANDON_TASK)) if uav else (B.NO_PATH, None, ())
        if uav and not self._airborne and (self._index < len(self._segments) or task is not None):  # 2
            return B.TAKE_OFF, None, ()
        if uav and task is not None and self._plan is None and self.config.plan_from_task:
            self._set_plan(self._uav_remaining_route())  # built up here, so it starts where the UAV is
        if self._index < len(self._segments):  # 3
            segment = self._segments[self._index]
            return segment.behavior, segment, ()
        had_plan = self._plan is not None
        self._clear_plan()
        if (
            task is not None
            and task.destination is not None
            and self._within(task.destination, self.config.goal_tolerance, horizontal=True)
        ):
            action = final_action(self.kind, task.kind)  # 4
            if action is None:
                return idle, None, (Effect.TASK_DONE,)
            if action == B.PUT_SUPPLIES and self.payload == 0:
                return idle, None, (Effect.REPORT_NO_SUPPLIES, Effect.ABANDON_TASK)
            return action, None, ()
        if task is not None and had_plan:  # 5
            return idle, None, (Effect.REQUEST_REPLAN,)
        return idle, None, ()  # 6

    # ---------------------------------------------------------- effects
    def _apply_all(self, effects, payload) -> None:
        for effect in effects:
            self._apply(effect, payload)
            self._step.effects.append(effect)

    def _apply(self, effect: Effect, payload) -> None:
        EFFECT_HANDLERS[effect](self, payload)

    def _clear_task(self, _payload=None) -> None:
        self._report_task_id, self._message = (self.task.id if self.task else ""), "task withdrawn"
        self.task = None

    def _mark_no_path(self, _payload=None) -> None:
        self._clear_plan()
        self._no_path = True

    def _advance_segment(self, _payload=None) -> None:
        self._index = min(self._index + 1, len(self._segments))

    def _clear_queue(self, _payload=None) -> None:
        self._queued_task = self._queued_plan = None

    def _mark_waypoint_visited(self, _payload=None) -> None:
        if self._segment is not None and self._segment.stop_index is not None:
            self._visited.add(self._stop_waypoints[self._segment.stop_index])

    def _report_failure(self, _payload=None) -> None:
        cause = self._loss.value if self.state == B.LOST_CONTROL and self._loss else "fallen, not recovered"
        self._report(f"permanent failure: {cause}", degraded=False)

    def _report(self, message: str, degraded: bool) -> None:
        self._message = message
        self._degraded = self._degraded or degraded

    def _set_task(self, task: TaskSpec) -> None:
        if self._plan is not None and not self._plan_ends_at(task):
            self._clear_plan()
        self.task = task
        self._task_since = self._now
        self._visited = set()
        self._uav_next_waypoint = 0
        self._no_path = False
        self._no_path_since = None
        self._degraded = False
        self._message = ""
        self._progress = 0.0
        self._plan_length = 0.0
        if self._plan is not None:  # kept: re-segment what is left, with the new task's search stops
            self._set_plan(self._remaining_plan())

    def _finish_task(self, message: str, progress: float) -> None:
        self._report_task_id = self.task.id if self.task else ""
        self._message = message
        self._progress = progress
        self.task = None
        self._clear_plan()
        self._no_path = False

    def _set_plan(self, points: np.ndarray) -> None:
        self._plan = np.asarray(points, dtype=float).reshape(-1, 3)
        task = self.task
        stops, self._stop_waypoints = _EMPTY, []
        if task is not None and task.kind == TaskKind.SEARCH and self.config.look_around_at_search_waypoints:
            self._stop_waypoints = [i for i in range(len(task.waypoints)) if i not in self._visited]
            stops = task.waypoints[self._stop_waypoints]
        if self.kind == AgentKind.UAV:
            moving = B.FLYING
        else:
            urgent = task is not None and task.priority >= self.config.run_priority
            moving = B.RUNNING if urgent else B.WALKING
        self._segments = segment_plan(
            self._plan,
            moving=moving,
            start_yaw=self.pose.yaw,
            config=self.config.segmentation,
            stops=stops,
            look_around=B.UAV_LOOK_AROUND if self.kind == AgentKind.UAV else B.LOOK_AROUND,
        )
        self._index = 0
        lengths = [seg.length() for seg in self._segments]
        self._length_from = np.cumsum(lengths[::-1])[::-1]  # path length from segment k to the end
        self._no_path = False
        self._plan_length = max(self._plan_length, self._remaining_length())

    def _clear_plan(self) -> None:
        self._plan = None
        self._segments = []
        self._index = 0

    def _adopt_queued(self) -> None:
        task, plan = self._queued_task, self._queued_plan
        self._queued_task = self._queued_plan = None
        if task is not None:
            self._set_task(task)
        if plan is not None and self.task is not None:  # a plan for a task just finished is stale
            if len(plan):
                self._set_plan(plan)
            else:
                self._clear_plan()
                self._no_path = True

    # ------------------------------------------------------ derivations
    def _due_events(self) -> list[Event]:
        """Timer and watchdog events due now, most urgent first (at most one acts per tick)."""
        cfg, state, age = self.config, self.state, self._now - self._entered_at
        events = []
        if state not in EXCEPTIONS:
            if self._now - self._last_odom > cfg.measurement_timeout_s:
                self._loss = StreamLoss.MEASUREMENT
                events.append(Event.STREAM_LOST)
            elif self._needs_reference() and self._now - max(
                self._last_reference, self._entered_at, self._reference_restarted_at
            ) > (
                cfg.reference_timeout_s
                if self._last_reference > -math.inf
                else max(cfg.reference_timeout_s, cfg.first_reference_timeout_s)
            ):
                self._loss = StreamLoss.REFERENCE
                events.append(Event.STREAM_LOST)
        if state in TIMED:
            name, event = TIMED[state]
            if age >= getattr(cfg, name):
                events.append(event)
        if (
            state == B.STANDING
            and self.task is not None
            and self._plan is None
            and self._now - max(self._entered_at, self._task_since) >= cfg.plan_wait_s
        ):
            events.append(Event.PLAN_TIMEOUT)
        if state == B.NO_PATH:
            if self._no_path_since is not None and self._now - self._no_path_since >= cfg.no_path_escalate_s:
                events.append(Event.NO_PATH_TIMEOUT)
            elif self._now - self._last_replan_request >= cfg.replan_retry_s:
                events.append(Event.REPLAN_RETRY)
        if age >= self._segment_budget:
            events.append(Event.SEGMENT_TIMEOUT)
        if state == B.HOVERING and self.task is None and self._plan is None and age >= cfg.land_after_idle_s:
            events.append(Event.IDLE_TIMEOUT)
        return events[:1]

    def _needs_reference(self) -> bool:
        return (
            self.config.reference_timeout_s > 0.0
            and category_of(self.state) == Category.MOVING
            and is_supported(self.state)
        )

    def _budget_for(self, behavior: Behavior, segment: Segment | None) -> float:
        """Time allowed for a walking or turning segment before it counts as stuck."""
        cfg = self.config
        if segment is None or behavior not in (B.WALKING, B.TURNING):
            return math.inf
        if behavior == B.TURNING:
            return cfg.segment_margin_s + abs(float(wrap_angle(segment.target_yaw - self.pose.yaw))) / cfg.min_yaw_rate
        return cfg.segment_margin_s + segment.length() / cfg.min_walk_speed

    def _arrival_event(self) -> Event | None:
        cfg, state = self.config, self.state
        if state in (B.WALKING, B.FLYING) and len(self._segment_points):
            if self._within(self._segment_points[-1], cfg.arrival_tolerance):
                return Event.ARRIVED
        elif state == B.TURNING and abs(float(wrap_angle(self.pose.yaw - self._target_yaw))) < cfg.yaw_tolerance:
            return Event.HEADING_REACHED
        elif state == B.TAKE_OFF and self.pose.position[2] >= self._segment_points[-1][2] - cfg.altitude_tolerance:
            return Event.ALTITUDE_REACHED
        elif state == B.LANDING and self._height() <= cfg.landed_height:
            return Event.TOUCHDOWN
        return None

    def _within(self, point: np.ndarray, tolerance: float, horizontal: bool = False) -> bool:
        """Horizontal distance for a biped (and a UAV over a task destination), else 3D."""
        d = self.pose.position - np.asarray(point, dtype=float)
        if horizontal or self.kind == AgentKind.BIPED:
            d = d[:2]
        return float(np.linalg.norm(d)) <= tolerance

    def _height(self) -> float:
        return float(self.pose.position[2])  # flat ground at z = 0 (the sim bridge's world)

    def _plan_ends_at(self, task: TaskSpec) -> bool:
        end = task.destination
        return (
            end is not None
            and self._plan is not None
            and len(self._plan) > 0
            and float(np.linalg.norm((self._plan[-1] - end)[:2])) <= self.config.goal_tolerance
        )

    def _takeoff_altitude(self) -> float:
        """The first flight altitude of the plan (or the task route), else the configured one."""
        route = self._plan if self._plan is not None else (self.task.route() if self.task else _EMPTY)
        high = route[:, 2][route[:, 2] > self.config.landed_height]
        return float(high[0]) if len(high) else self.config.takeoff_altitude

    def _uav_route(self) -> np.ndarray:
        """The task's route with ground-level points (a victim's position) lifted to the take-off altitude."""
        route = self.task.route().copy()
        low = route[:, 2] <= self.config.landed_height
        route[low, 2] = self.config.takeoff_altitude
        return route

    def _uav_remaining_route(self) -> np.ndarray:
        """From here through the task's waypoints not yet passed (Assumption 2.4: UAVs need no planner)."""
        route = self._uav_route()[self._uav_next_waypoint :]
        return np.vstack([self.pose.position, route]) if len(route) else self.pose.position.reshape(1, 3)

    def _track_uav_waypoints(self) -> None:
        if self.kind != AgentKind.UAV or self.task is None or self.state != B.FLYING:
            return
        route = self._uav_route()
        if self._uav_next_waypoint < len(route) and self._within(
            route[self._uav_next_waypoint], self.config.arrival_tolerance
        ):
            self._uav_next_waypoint += 1

    def _remaining_plan(self) -> np.ndarray:
        """The plan from the vertex of the current segment nearest to the agent onward."""
        if self._index >= len(self._segments):
            return self._plan[-1:]
        seg = self._segments[self._index]
        window = self._plan[seg.start_index : seg.end_index + 1]
        nearest = int(np.argmin(np.linalg.norm((window - self.pose.position)[:, :2], axis=1)))
        return self._plan[seg.start_index + nearest :]

    def _remaining_length(self) -> float:
        """Path length from the agent's place on the current segment to the plan's end."""
        if self._index >= len(self._segments):
            return 0.0
        later = float(self._length_from[self._index + 1]) if self._index + 1 < len(self._segments) else 0.0
        return later + length_ahead(self._segments[self._index].points, self.pose.position)

    def _update_progress(self) -> None:
        """Task progress for the ground station: path covered, monotone, 1 only when the task is done."""
        if self.task is None or self._plan is None or self._plan_length <= 0.0:
            return  # no plan held: nothing measures progress, keep the last figure
        covered = 1.0 - self._remaining_length() / self._plan_length
        self._progress = max(self._progress, min(max(covered, 0.0), 0.95))


def _set(attribute: str, value):
    """An effect that sets one attribute of the machine to ``value`` (a function of the machine, or a constant)."""
    return lambda m, _payload: setattr(m, attribute, value(m) if callable(value) else value)


#: What each Effect of the transition tables (core.transitions) does to the machine.
EFFECT_HANDLERS: dict[Effect, Callable[[BehaviorMachine, object], None]] = {
    Effect.SET_TASK: lambda m, task: m._set_task(task),
    Effect.CLEAR_TASK: BehaviorMachine._clear_task,
    Effect.SET_PLAN: lambda m, points: m._set_plan(points),
    Effect.CLEAR_PLAN: lambda m, _payload: m._clear_plan(),
    Effect.MARK_NO_PATH: BehaviorMachine._mark_no_path,
    Effect.ADVANCE_SEGMENT: BehaviorMachine._advance_segment,
    Effect.QUEUE_TASK: lambda m, task: setattr(m, "_queued_task", task),
    Effect.QUEUE_PLAN: lambda m, points: setattr(m, "_queued_plan", points),
    Effect.ADOPT_QUEUED: lambda m, _payload: m._adopt_queued(),
    Effect.CLEAR_QUEUE: BehaviorMachine._clear_queue,
    Effect.MARK_WAYPOINT_VISITED: BehaviorMachine._mark_waypoint_visited,
    Effect.LOAD_SUPPLIES: _set("payload", lambda m: m.config.payload_capacity),
    Effect.UNLOAD_SUPPLIES: _set("payload", lambda m: max(m.payload - 1, 0)),
    Effect.TASK_DONE: lambda m, _payload: m._finish_task(f"task {m.task.id} done" if m.task else "", progress=1.0),
    Effect.ABANDON_TASK: lambda m, _payload: m._finish_task(m._message, progress=m._progress),
    Effect.USE_RECOVERY_ATTEMPT: _set("_recovery_attempts", lambda m: m._recovery_attempts + 1),
    Effect.MARK_AIRBORNE: _set("_airborne", True),
    Effect.MARK_LANDED: _set("_airborne", False),
    Effect.REQUEST_REPLAN: _set("_last_replan_request", lambda m: m._now),
    Effect.REPORT_NO_PATH: lambda m, _payload: m._report(
        "no path to the task destination; task given back", degraded=True
    ),
    Effect.REPORT_NO_SUPPLIES: lambda m, _payload: m._report("no supplies to deliver; task given back", degraded=True),
    Effect.REPORT_UNSUPPORTED: lambda m, _payload: m._report(
        f"{m.state.name}: motion not supported yet", degraded=True
    ),
    Effect.REPORT_FAILURE: BehaviorMachine._report_failure,
}
