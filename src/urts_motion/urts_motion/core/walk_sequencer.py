"""The biped's reference over time: which walk runs when, and the rolling window that is streamed of it.

The behaviour layer decides (walk this segment, turn to that heading) at its
own sim time; the walking pattern (core.walking) turns each decision into
joints over time. This module sequences the decisions and makes the stream
*final*: a window of reference, once handed out, is never changed by a later
plan. Together with a controller that answers period t_k only when its latest
window reaches t_k + T (the controller node's ``reference_lockstep``), the
simulation never runs past a reference that is still being planned, however
long planning takes in wall time, and the reference depends only on the
decisions, their stamps and the measured state at those stamps:

* A decision stamped t_d takes over at t_d + ``decision_lead``. Windows reach
  at most ``window`` past the latest odometry, and ``decision_lead`` exceeds
  ``window``, so a decision that arrives while the clock is less than
  ``decision_lead - window`` past its stamp is never late. A late one (the
  clock already past that) takes over at the end of the committed stream and
  is reported: it stays safe, though no longer reproducible.
* A walk from standing starts from the feet at the odometry of t_d (the latest
  odometry at or before t_d, once that is known: odometry of t_d or later has
  arrived, or on the odometry's grid, odometry less than a grid period before).
* A turn, or a walk after a turn, waits for the running pattern to end (a
  running walk is first cut short by core.walking.stop_walk) and then plans
  from standing at that end, taking over ``handover_lead`` later.
* The first reference is a stand-up from the first measured posture to the
  walking posture, so the robot starts every walk from the posture the
  pattern assumes (the sim spawns it in a lower crouch).
* Drift: the pattern is played open loop in the world. Every
  ``drift_check_every`` of a walk, the frame that puts the pattern's pelvis
  where the odometry measures it (over the last gait cycle) is compared with
  the frame the walk was planned in; past the tolerances, the walk's route is
  spliced again in the new frame (a decision stamped at that odometry), and
  so is every new path of the behaviour layer.

* Horizon: a walk is planned over at most ``plan_horizon`` of its route ahead of the robot (walking.route_ahead),
  and extended on the drift check's grid once less than ``extend_within`` of that part is left ahead of it: a
  splice along the route's next part, decided at that odometry like a drift correction (and dropped, like one,
  when it cannot be spliced: the next check tries again; a walk whose every extension failed stops at its
  part's end). A splice keeps ``splice_history`` of the reference before it. So planning time and memory are
  bounded by the horizon, not by the route: a 137 m search route was a 4.3 s plan of 90 000 samples, and one
  walk extended for half an hour would otherwise hold all of it.
* An exception of the behaviour layer (the robot fell) abandons the walk: pending decisions are dropped,
  drift is no longer corrected, and a running walk is stopped (``abandon``).

Windows stop ``commit_margin`` short of the next take-over: a splice
recomputes q', q'' of the two samples before it (central differences).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from urts_common.parameters import parameter

from .footsteps import FootstepPlanningError, wrap_angle
from .gait import smoothstep5
from .kinematics import rot_z
from .step_adjustment import StepAdjustmentParams, adjust_landing
from .walking import (
    WalkingModel,
    WalkingPattern,
    heading_near,
    plan_walk,
    replan_walk,
    route_ahead,
    route_progress,
    standing_feet,
    stop_walk,
)

WALK, TURN, POSTURE = "walk", "turn", "posture"
#: m of a route kept behind the robot in the part planned (a splice finds where the pelvis meets the path)
ROUTE_KEPT_BEHIND = 0.5


@dataclass(frozen=True)
class SequencerParams:
    """Timing of the sequenced reference (sim s)."""

    window: float = parameter(0.25, "Reference handed out past the latest odometry, final once handed out, sim s")
    publish_every: float = parameter(
        0.1, "A new window once the stream can grow this much (or reaches a take-over), sim s"
    )
    decision_lead: float = parameter(
        0.35, "From a behaviour's stamp to its plan taking over, sim s; more than window + commit_margin"
    )
    handover_lead: float = parameter(
        0.05, "From the end of a pattern to the plan that waited for it taking over, sim s"
    )
    commit_margin: float = 0.02  # windows end this far before a take-over (a splice recomputes q', q'' before it)
    splice_margin: float = parameter(
        0.3, "A walk spliced less than this before the running pattern's end waits for the end, sim s"
    )
    splice_turn: float = parameter(
        np.pi / 4,
        "A new path that leaves more than this off the "
        "running walk's heading stops the walk and is "
        "walked from standing, rad",
    )
    turn_path: float = parameter(0.05, "A turn in place steps onto a path this long in the target heading, m")
    stand_up: float = parameter(1.0, "From the first measured posture to the walking posture, sim s")
    drift_check_every: float = parameter(
        1.0, "While walking, how often the measured pelvis pose is compared with the pattern's, sim s; 0: never"
    )
    drift_tolerance: float = parameter(0.03, "Pelvis position off its pattern that starts a drift correction, m")
    drift_yaw_tolerance: float = parameter(0.03, "Pelvis yaw off its pattern that starts a drift correction, rad")
    plan_horizon: float = parameter(
        10.0,
        "A walk is planned over at most this much of its route past the robot, and extended as it "
        "goes, m; 0: the whole route at once",
    )
    extend_within: float = parameter(
        4.0,
        "A walk planned short of its route's end is extended once less than this of it is left "
        "ahead of the pelvis (checked with the drift), m",
    )
    splice_history: float = parameter(
        3.0, "Reference kept before a splice (the drift check reads the last gait cycle), sim s"
    )

    def __post_init__(self):
        if not self.decision_lead > self.window + self.commit_margin:
            raise ValueError(
                f"decision_lead ({self.decision_lead} s) must exceed window + commit_margin "
                f"({self.window + self.commit_margin} s): a decision would be late on arrival"
            )
        if self.plan_horizon > 0.0 and not 0.0 < self.extend_within < self.plan_horizon:
            raise ValueError(
                f"extend_within ({self.extend_within} m) must be between 0 and plan_horizon ({self.plan_horizon} m)"
            )


@dataclass(frozen=True)
class Decision:
    """A behaviour-layer decision: walk along ``points`` (N, 2), or turn in place to ``target_yaw``."""

    stamp: float
    kind: str
    points: np.ndarray
    target_yaw: float = 0.0
    name: str = ""
    #: a drift correction (the running walk's route again, in a new pattern frame): dropped rather than
    #: waited for, and a failed one leaves the walk as it is
    correction: bool = False
    #: rad, the body's yaw from the path's heading: pi walks it backward (walk_facing)
    facing: float = 0.0


@dataclass(frozen=True)
class FailedDecision:
    """A decision that could not be turned into motion, for the behaviour layer (topics.MOTION_FAILURE), which
    drops the plan and asks for another at once instead of waiting out the segment's time budget."""

    decided_at: float  #: sim s, the decision's stamp
    name: str  #: the decision's behaviour
    code: int  #: a footsteps.FootstepErrorCode, or OTHER_FAILURE (the legs do not reach the footholds, ...)
    reason: str


#: FailedDecision.code of a failure that is not the footstep planner's (urts_interfaces/MotionFailure.OTHER)
OTHER_FAILURE = 0


def failed_decision(decided_at: float, name: str, exc: Exception) -> FailedDecision:
    code = int(exc.code) if isinstance(exc, FootstepPlanningError) else OTHER_FAILURE
    return FailedDecision(float(decided_at), name, code, str(exc))


def walk_facing(points, target_yaw: float) -> float:
    """The facing of a walk along ``points`` (N, 2|3) that the behaviour layer wants to end at ``target_yaw``: its
    difference from the path's last edge heading, snapped to 0, +-pi/2 (side steps) or pi (back steps).
    urts_behavior's segmentation sends a forward walk's target yaw as that heading, a back walk's as it + pi."""
    points = np.atleast_2d(np.asarray(points, float))
    edges = np.diff(points[:, :2], axis=0)
    edges = edges[np.linalg.norm(edges, axis=1) > 1e-9]
    if not len(edges):
        return 0.0
    quarters = int(np.round(float(wrap_angle(target_yaw - np.arctan2(edges[-1, 1], edges[-1, 0]))) / (0.5 * np.pi)))
    return {0: 0.0, 1: 0.5 * np.pi, -1: -0.5 * np.pi}.get(quarters, float(np.pi))


@dataclass(frozen=True)
class Posture:
    """A joint reference that is not a walk (the stand-up): samples t, q, q', q''."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


@dataclass(frozen=True)
class Window:
    """Joint reference samples (t, q, q', q'') handed out; final."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


@dataclass
class _Pending:
    decision: Decision
    effect: float  # when its plan takes over
    decided_at: float  # the state it plans from: odometry at this time
    deferred: bool = False


def stand_up(q_from, q_to, t0: float, duration: float, dt: float) -> Posture:
    """A quintic blend (zero rate and acceleration at both ends) from ``q_from`` to ``q_to``."""
    t = t0 + dt * np.arange(int(round(duration / dt)) + 1)
    tau = (t - t0) / duration
    s, ds, dds = smoothstep5(tau), _smoothstep5_rate(tau) / duration, _smoothstep5_acc(tau) / duration**2
    delta = np.asarray(q_to, float) - np.asarray(q_from, float)
    return Posture(t, q_from + s[:, None] * delta, ds[:, None] * delta, dds[:, None] * delta)


def _smoothstep5_rate(tau):
    return 30 * tau**2 * (1 - tau) ** 2


def _smoothstep5_acc(tau):
    return 60 * tau * (1 - tau) * (1 - 2 * tau)


class WalkSequencer:
    """Decisions and odometry in, final reference windows out (see the module docstring).

    ``log(level, text)`` gets one line per plan, deferral, failure and late decision. ``odometry_period``: the
    grid the odometry comes on, sim s, every message of it (the motion planner's ``odom/planning``); 0 for
    odometry of every control period. On a grid, the latest odometry is the one at or before every time up to a
    grid period after it, so a decision is taken over as soon as that odometry is in: waiting for the next one
    could wait past where the windows stop (a handover decided at a pattern's end takes over 0.05 s later).
    Odometry off the grid (a period published again for a starting node) counts for its own time only.
    """

    def __init__(
        self,
        model: WalkingModel,
        params: SequencerParams = SequencerParams(),
        log: Callable[[str, str], None] = lambda level, text: None,
        odometry_period: float = 0.0,
    ):
        self.model = model
        self.params = params
        self.log = log
        self.odometry_period = float(odometry_period)
        #: References in time order (Posture or WalkingPattern, absolute times); each runs until the next starts.
        self.segments: list = []
        self.plan_kind = None  # of the last segment: WALK, TURN or POSTURE
        self.started_at = None  # sim time of the first measured posture (start)
        self.committed_end = -np.inf
        self.last_effect = -np.inf
        self.pending: deque[_Pending] = deque()
        self.odometry: deque[tuple[float, np.ndarray, float]] = deque(maxlen=400)
        self.new_plans: list[WalkingPattern] = []  # planned since the last take_new_plans()
        self.failures: list[FailedDecision] = []  # since the last take_failures()
        #: The running walk's route (world xy) and its pattern frame: world = frame(pattern), (x, y, yaw).
        self.route: np.ndarray | None = None
        self.frame = np.zeros(3)
        #: Arc lengths along the route where the running walk's planned part starts and ends, and the route's
        #: length (plan_horizon; set with the route).
        self.route_part = (0.0, 0.0, 0.0)

    # ------------------------------------------------------------------ inputs
    def start(self, t: float, q_measured) -> None:
        """Stand up from the first measured posture (call once, with the measurement of the first period)."""
        if not self.segments:
            self.started_at = t
            for item in self.pending:
                item.decision = self._restamped(item.decision)
                item.decided_at = max(item.decided_at, t)
                item.effect = max(item.effect, self._on_time_effect(t))
            self.segments.append(
                stand_up(
                    np.asarray(q_measured, float), self.model.standing_q, t, self.params.stand_up, self.model.params.dt
                )
            )
            self.plan_kind = POSTURE

    def add_odometry(self, t: float, position_xy, yaw: float) -> None:
        self.odometry.append((t, np.asarray(position_xy, float)[:2], float(yaw)))
        self._check_drift(t)
        self._process()

    def decide(self, decision: Decision) -> None:
        """Queue a decision; it takes over ``decision_lead`` after its stamp (or, late, at the committed end)."""
        decision = self._restamped(decision)
        effect, floor = self._on_time_effect(decision.stamp), self._first_free()
        # late, it takes over where the committed stream ends; unless it waits for the stand-up or a turn to end
        # anyway, that depends on when it came
        waits_anyway = self.plan_kind in (POSTURE, TURN) and floor < float(self.plan.t[-1])
        if effect < floor and not waits_anyway:
            self.log(
                "warn",
                f"{decision.name}: decided at {decision.stamp:.3f} s, received after the reference was "
                f"committed to {self.committed_end:.3f} s: it takes over at {floor:.3f} s instead of "
                f"{effect:.3f} s (this run is no longer reproducible)",
            )
        effect = max(effect, floor)
        # in stamp order: a drift correction decided at the odometry of t goes before a decision stamped after t
        # that reached the planner first, so that the queue does not depend on which came first
        after = next(
            (i for i, p in enumerate(self.pending) if not p.deferred and p.decided_at > decision.stamp + 1e-9),
            len(self.pending),
        )
        self.pending.insert(after, _Pending(decision, effect, decision.stamp))
        self._process()

    def _restamped(self, decision: Decision) -> Decision:
        """A decision stamped before this sequencer started (a motion planner started again mid-run gets the
        behaviour's latched decision of seconds ago) as if decided when it started: a walk from standing then
        starts from the feet where they are, not where the odometry of that old stamp had them (a respawned
        planner walked from 2 s old odometry and the biped fell)."""
        if self.started_at is None or decision.stamp >= self.started_at:
            return decision
        self.log(
            "info",
            f"{decision.name}: decided at {decision.stamp:.3f} s, before this planner started at "
            f"{self.started_at:.3f} s: taken as decided then",
        )
        return replace(decision, stamp=self.started_at)

    def abandon(self, stamp: float, why: str) -> None:
        """The robot fell or the behaviour gave up (decided at ``stamp``): drop the pending decisions, stop
        correcting drift (a fallen robot's "drift" is its fall: its corrections were walks re-planned every
        second with frames 170 deg off), and stop a running walk where a decision of ``stamp`` would take over."""
        self.pending.clear()
        self.route = None
        effect = max(self._on_time_effect(stamp), self._first_free())
        if self.plan_kind == WALK and self._running(effect) and self._stop(effect, only_if_sooner=True):
            self.log("info", f"{why}: walk stopped at {effect:.2f} s, standing at {self.plan.t[-1]:.2f} s")

    # ------------------------------------------------------------------ output
    def amend_landing(self, t_from: float, move, params: StepAdjustmentParams = StepAdjustmentParams()):
        """(window, applied move, "") with the landing of the step in swing at ``t_from`` moved by ``move`` (m, the
        pelvis' yaw-aligned frame; core.step_adjustment.adjust_landing), or (None, None, why not).

        The one change to a reference already handed out: the controller that asked holds its answers from
        ``t_from`` on until this one's window, which starts at ``t_from`` and reaches the committed end, comes. A
        take-over already applied after ``t_from`` (a splice planned from the old landing) refuses the move; a
        decision applied later is planned from the moved one.
        """
        plan = self.plan
        if self.plan_kind != WALK or plan is None or not float(plan.t[0]) <= t_from < float(plan.t[-1]):
            return None, None, f"no walk runs at {t_from:.3f} s"
        if self.last_effect > t_from + 1e-9:
            return None, None, f"a plan taking over at {self.last_effect:.3f} s is spliced in already"
        if t_from > self.committed_end + 1e-9:
            return None, None, f"{t_from:.3f} s is past the reference handed out ({self.committed_end:.3f} s)"
        moved, applied, why = adjust_landing(self.model, plan, t_from, move, params)
        if moved is None:
            return None, None, why
        self.segments[-1] = moved
        self.new_plans.append(moved)
        self.log("info", f"landing moved by {np.round(1000 * applied, 1).tolist()} mm from {t_from:.3f} s")
        return self._samples(t_from, max(self.committed_end, t_from)), applied, ""

    def window(self, t: float) -> Window | None:
        """The reference from ``t`` (the latest odometry) on, or None when the committed stream need not grow."""
        if self.plan is None:
            return None
        end = t + self.params.window
        if self.pending:
            end = min(end, self.pending[0].effect - self.params.commit_margin)
        if end <= self.committed_end + 1e-9:
            return None
        limited = bool(self.pending) and end < t + self.params.window
        if (
            end - self.committed_end < self.params.publish_every - 1e-9
            and not limited
            and np.isfinite(self.committed_end)
        ):
            return None
        window = self._samples(t, end)
        self.committed_end = max(self.committed_end, float(window.t[-1]))
        return window

    @property
    def plan(self):
        """The latest reference (None before start())."""
        return self.segments[-1] if self.segments else None

    def take_new_plans(self) -> list[WalkingPattern]:
        plans, self.new_plans = self.new_plans, []
        return plans

    def take_failures(self) -> list[FailedDecision]:
        failures, self.failures = self.failures, []
        return failures

    # ------------------------------------------------------------------ internals
    def _on_time_effect(self, stamp: float) -> float:
        """When a decision of ``stamp`` takes over if it came in time."""
        return self._on_grid(stamp + self.params.decision_lead)

    def _first_free(self) -> float:
        """The earliest take-over the committed stream still allows."""
        return self._on_grid(self.committed_end + self.params.commit_margin)

    def _on_grid(self, t: float) -> float:
        dt = self.model.params.dt
        return float(np.ceil(t / dt - 1e-6) * dt)

    def _samples(self, t: float, end: float) -> Window:
        """The reference on [t, end]: each segment until the next one starts."""
        while len(self.segments) > 1 and self.segments[1].t[0] <= t:
            self.segments.pop(0)
        pieces = []
        for i, ref in enumerate(self.segments):
            a = max(t, float(ref.t[0])) if i else t
            b = (
                end
                if i + 1 == len(self.segments)
                else min(end, float(self.segments[i + 1].t[0]) - 0.5 * self.model.params.dt)
            )
            if a <= b:
                pieces.append(_piece(ref, a, b, self.model.params.dt, b == end))
        return Window(*(np.concatenate([piece[j] for piece in pieces]) for j in range(4)))

    def _odometry_at(self, t: float):
        """(xy, yaw) of the latest odometry at or before ``t``, or None until that is known: odometry of ``t`` or
        later is in, or, on a grid (``odometry_period``), odometry less than a grid period before ``t``."""
        if not self.odometry:
            return None
        latest = self.odometry[-1][0]
        if latest < t - 1e-9 and not (self._on_odometry_grid(latest) and t < latest + self.odometry_period - 1e-9):
            return None
        before = [o for o in self.odometry if o[0] <= t + 1e-9]
        return (before[-1] if before else self.odometry[0])[1:]

    def _on_odometry_grid(self, t: float) -> bool:
        """Whether odometry of ``t`` is on the grid: one off it (the sim publishes a period again for a planner
        that starts between two grid points) says nothing of the times after it."""
        period = self.odometry_period
        return period > 0.0 and abs(t / period - round(t / period)) < 1e-6

    def _process(self) -> None:
        if self.started_at is None:
            return  # before the stand-up a walk would start at an old stamp (start() restamps the queue)
        while self.pending:
            item = self.pending[0]
            # take-overs keep the decisions' order: one never starts before the one decided before it
            item.effect = max(item.effect, self.last_effect)
            if self._odometry_at(item.decided_at) is None:
                return  # the sim reaches decided_at before this take-over (windows stop short of it)
            self.pending.popleft()
            self.last_effect = item.effect
            try:
                self._apply(item)
            except (RuntimeError, ValueError) as exc:
                self.failures.append(failed_decision(item.decision.stamp, item.decision.name, exc))
                self.log(
                    "error",
                    f"no motion for behaviour {item.decision.name!r}: {exc} (decided at "
                    f"{item.decided_at:.3f} s, robot at {self._pose_text(item.decided_at)}; segment "
                    f"{np.round(item.decision.points, 3).tolist()})",
                )

    def _pose_text(self, t: float) -> str:
        pose = self._odometry_at(t) or (self.odometry[-1][1:] if self.odometry else None)
        return "unknown" if pose is None else f"{np.round(pose[0], 3).tolist()}, yaw {pose[1]:.3f}"

    def _running(self, effect: float) -> bool:
        return self.plan is not None and effect < float(self.plan.t[-1])

    def _ends_soon(self, effect: float) -> bool:
        """Whether the running pattern ends within ``splice_margin`` of ``effect``, or has begun its last step (the
        closing one) by then. A splice in the final double support starts a new walk's timeline while the CoM is
        still on its way between the feet (two integrated falls followed stops spliced there, seeds 3 and 4); a
        drift correction spliced into the closing step's swing turned it into two more steps of 1-2 cm in place,
        and the biped fell 0.9 s later (2 of 5 runs of a mission; replayed in pybullet, decisions.md session 11)."""
        steps = getattr(getattr(self.plan, "timeline", None), "steps", None)
        last_step = float(steps[-1].t_start) if steps else -np.inf
        return effect + self.params.splice_margin >= float(self.plan.t[-1]) or effect >= last_step

    def _must_wait(self, item: _Pending) -> bool:
        """A turn, anything during a turn or the stand-up, and a walk whose splice would fall in the running
        pattern's last ``splice_margin``, start from standing once the running pattern has ended: spliced onto the
        last steps of a walk, the 5 cm turning path made the pattern step across itself (integrated run)."""
        if not self._running(item.effect):
            return False
        return item.decision.kind == TURN or self.plan_kind != WALK or self._ends_soon(item.effect)

    def _defer(self, item: _Pending) -> None:
        end = float(self.plan.t[-1])
        self.pending.appendleft(_Pending(item.decision, self._on_grid(end + self.params.handover_lead), end, True))

    def _stop(self, effect: float, only_if_sooner: bool = False) -> bool:
        """Cut the running walk short at ``effect`` (core.walking.stop_walk); with ``only_if_sooner``, only if the
        stop ends before the walk would. Whether it was cut."""
        stopped = stop_walk(self.model, self.plan, effect)
        if only_if_sooner and stopped.t[-1] >= self.plan.t[-1]:
            return False
        self.segments[-1] = stopped
        self.new_plans.append(stopped)
        return True

    def _apply(self, item: _Pending) -> None:
        d = item.decision
        if self._must_wait(item):
            if d.correction:
                return  # the walk ends soon, or something else runs: nothing to correct
            if d.kind == TURN and self.plan_kind == WALK and not self._ends_soon(item.effect):
                # a turn waits for the walk to end: end it in a few steps, unless the walk ends sooner by itself
                # (a stop splice in a walk's last steps only added steps: seen before a fall, seed 3)
                if self._stop(item.effect, only_if_sooner=True):
                    self.log(
                        "info",
                        f"{d.name}: walk stopped at {item.effect:.2f} s for a turn, standing at "
                        f"{self.plan.t[-1]:.2f} s",
                    )
            self._defer(item)
            return
        part, part_s = self._part_of(d, item.decided_at) if d.kind == WALK else (d.points, (0.0, 0.0, 0.0))
        if self._running(item.effect):  # a walk spliced onto the running walk, its route in the pattern's frame
            frame = self._frame_at(item.decided_at)
            in_frame = to_frame(frame, part)
            turn = self._turn_onto(in_frame, item.effect, d.facing)
            if not d.correction and d.facing != self.plan.facing:
                self.log(
                    "info",
                    f"{d.name}: the new path is walked facing {np.degrees(d.facing):.0f} deg from its "
                    f"heading, the running walk {np.degrees(self.plan.facing):.0f}; stopping the walk at "
                    f"{item.effect:.2f} s and walking it from standing",
                )
                self._stop(item.effect)
                self._defer(item)
                return
            if not d.correction and turn > self.params.splice_turn:
                self.log(
                    "info",
                    f"{d.name}: the new path leaves {np.degrees(turn):.0f} deg off the walk's heading; "
                    f"stopping the walk at {item.effect:.2f} s and walking it from standing",
                )
                self._stop(item.effect)
                self._defer(item)
                return
            pattern, why = self._splice(in_frame, item.effect)
            if pattern is not None:
                self.segments[-1], self.route, self.frame, self.route_part = pattern, d.points, frame, part_s
                drift = f"pattern frame {np.round(frame[:2], 3).tolist()}, {np.degrees(frame[2]):.1f} deg"
                self._planned(WALK, f"spliced at {item.effect:.2f} s for {d.name} along {_brief(d.points)} ({drift})")
            elif d.correction:
                self.log("warn", f"{d.name} at {item.effect:.2f} s left out: {why}")
            else:
                self.log(
                    "warn",
                    f"{d.name}: the running walk cannot be spliced onto the new path ({why}); stopping "
                    f"it and planning from standing",
                )
                self._stop(item.effect)
                self._defer(item)
            return
        position, yaw = self._odometry_at(item.decided_at)
        if d.kind == TURN:
            heading = np.array([np.cos(d.target_yaw), np.sin(d.target_yaw)])
            points = np.array([position, position + self.params.turn_path * heading])
        else:
            points = part  # plan_walk joins it from the feet (walking.joined_path)
        start = standing_feet(position, yaw, self.model.params.footsteps.foot_spacing)
        pattern = plan_walk(
            self.model, points, start_feet=start, t0=item.effect, facing=d.facing if d.kind == WALK else 0.0
        )
        if not pattern.ik.ok:  # played, the knee goes straight and the robot falls: stand instead (logged)
            raise ValueError(
                f"the legs do not reach the footholds ({(pattern.ik.problems() or ['a knee straight'])[0]})"
            )
        self.segments.append(pattern)
        self.route, self.frame, self.route_part = (d.points if d.kind == WALK else None), np.zeros(3), part_s
        self._planned(
            d.kind,
            f"from standing at {np.round(position, 3).tolist()}, yaw {yaw:.3f} "
            f"(odometry of {item.decided_at:.3f} s) along {_brief(points)}",
        )

    def _turn_onto(self, points: np.ndarray, effect: float, facing: float = 0.0) -> float:
        """|heading change| (rad) from the running walk's pelvis at ``effect`` to ``points`` (pattern frame), walked
        at ``facing``, where the pelvis meets them. Splices onto paths turned by 60 deg and more had no safe first
        foothold in the
        harness (the path runs off sideways faster than a step brings the feet over), turned by 30 deg they walk."""
        k = self.plan.index_at(effect)
        heading = heading_near(points, self.plan.pelvis[k, :2])
        return abs(float(wrap_angle(heading + facing - self.plan.pelvis_yaw[k])))

    def _splice(self, points: np.ndarray, effect: float):
        """(the running walk spliced onto ``points`` at ``effect``, None) or (None, why not): no footholds, or
        joints the legs do not reach (a pattern that would make the robot fall)."""
        try:
            pattern = replan_walk(self.model, self.plan, points, effect, history=self.params.splice_history)
        except FootstepPlanningError as exc:
            return None, str(exc)
        if not pattern.ik.ok:
            return (
                None,
                f"the legs do not reach the new footholds ({(pattern.ik.problems() or ['a knee straight'])[0]})",
            )
        return pattern, ""

    def _part_of(self, d: Decision, t: float):
        """(points, (start, end, length)) of ``d``'s route to plan at ``t``: the part of it ahead of the robot's
        odometry of ``t`` (walking.route_ahead, ``plan_horizon``), searched from the running part's start when
        ``d`` continues the running route (a drift correction or an extension)."""
        from_s = self.route_part[0] if d.points is self.route else 0.0
        points, start, end, length = route_ahead(
            d.points, self._odometry_at(t)[0], self.params.plan_horizon, ROUTE_KEPT_BEHIND, from_s
        )
        return points, (start, end, length)

    def _left_to_walk(self, t: float) -> float:
        """Metres of the running walk's planned part still ahead of the robot's odometry of ``t``; inf when the
        part reaches the route's end (nothing to extend)."""
        start, end, length = self.route_part
        if end >= length - 1e-6:
            return np.inf
        return end - route_progress(self.route, self._odometry_at(t)[0], start)

    def _frame_at(self, t: float) -> np.ndarray:
        """The pattern frame (x, y, yaw) that puts the running walk's pelvis where the odometry measures it, over
        the gait cycle up to ``t`` (the walk is played open loop in the world: its feet slip, its heading drifts).

        Averaged over a cycle (two steps), because the pelvis sways and yaws with every step, and not exactly as
        planned: from a single instant, the heading found swung by several degrees from one check to the next,
        and the corrections drove a mission's walk 16 deg off within 10 s.
        """
        if self.plan_kind != WALK:
            return np.zeros(3)
        cycle = 2.0 * self.model.params.gait.step_period
        recent = [o for o in self.odometry if t - cycle < o[0] <= t + 1e-9 and o[0] >= float(self.plan.t[0])]
        if not recent:
            return self.frame
        k = np.array([self.plan.index_at(o[0]) for o in recent])
        measured_xy = np.array([o[1] for o in recent])
        turn = wrap_angle(np.array([o[2] for o in recent]) - self.plan.pelvis_yaw[k])
        yaw = float(np.arctan2(np.sin(turn).mean(), np.cos(turn).mean()))
        return np.array([*(measured_xy.mean(axis=0) - _rotation(yaw) @ self.plan.pelvis[k, :2].mean(axis=0)), yaw])

    def _check_drift(self, t: float) -> None:
        """Every ``drift_check_every`` of a walk: a correction when the pelvis is off its pattern, in the frame of
        its last plan, by more than the tolerances (decided at ``t``, so it is reproducible)."""
        period = self.params.drift_check_every
        # a decision stamped after t does not count: whether it has arrived yet depends on wall timing
        waiting = any(p.deferred or p.decided_at <= t + 1e-9 for p in self.pending)
        if (
            period <= 0
            or self.plan_kind != WALK
            or self.route is None
            or waiting
            or abs(t / period - round(t / period)) > 1e-6
            or not self._running(t)
            or t < float(self.plan.t[0])
        ):
            return
        frame = self._frame_at(t)
        k = self.plan.index_at(t)
        off = np.linalg.norm(
            from_frame(frame, self.plan.pelvis[k : k + 1, :2]) - from_frame(self.frame, self.plan.pelvis[k : k + 1, :2])
        )
        turn = abs(float(wrap_angle(frame[2] - self.frame[2])))
        left = self._left_to_walk(t)
        if off > self.params.drift_tolerance or turn > self.params.drift_yaw_tolerance:
            name = f"drift correction ({100 * off:.1f} cm, {np.degrees(turn):.1f} deg)"
        elif left < self.params.extend_within:
            name = f"route extension ({left:.1f} m of the planned part left)"
        else:
            return
        self.decide(Decision(t, WALK, self.route, name=name, correction=True, facing=self.plan.facing))

    def _planned(self, kind: str, how: str) -> None:
        self.plan_kind, pattern = kind, self.plan
        self.new_plans.append(pattern)
        # one line per plan: the integrated runs' falls are diagnosed from these
        self.log(
            "info",
            f"walk of {len(pattern.timeline.steps)} steps over {pattern.path.length:.2f} m, {how}, ends "
            f"at {pattern.t[-1]:.2f} s",
        )


def _piece(ref, a: float, b: float, dt: float, window_end: bool):
    """(t, q, q', q'') of ``ref`` on [a, b]: from its sample at or before ``a``; past its end, its last posture at
    rest one sample after the end (and at ``b`` when the window ends there), so that a consumer that extrapolates
    by the rates holds still."""
    k0 = max(int(np.searchsorted(ref.t, a + 1e-9, side="right")) - 1, 0)
    k1 = int(np.searchsorted(ref.t, b + 1e-9, side="right"))
    t, q, qd, qdd = (np.asarray(x[k0:k1]) for x in (ref.t, ref.q, ref.qd, ref.qdd))
    t_rest = float(ref.t[-1]) + dt
    rest = [max(a, t_rest)] if t_rest <= b + 1e-9 else []
    if window_end and b > max(a, t_rest) + 1e-9:
        rest.append(b)
    if rest:
        zeros = np.zeros((len(rest), ref.q.shape[1]))
        t, q = np.concatenate([t, rest]), np.vstack([q, np.repeat(ref.q[-1][None], len(rest), axis=0)])
        qd, qdd = np.vstack([qd, zeros]), np.vstack([qdd, zeros])
    return t, q, qd, qdd


def _rotation(yaw: float) -> np.ndarray:
    return rot_z(yaw)[:2, :2]


def from_frame(frame, points: np.ndarray) -> np.ndarray:
    """Points (N, 2) given in ``frame`` (x, y, yaw) in the coordinates the frame is given in."""
    return np.asarray(points, float) @ _rotation(frame[2]).T + frame[:2]


def to_frame(frame, points: np.ndarray) -> np.ndarray:
    """The inverse of from_frame."""
    return (np.asarray(points, float)[:, :2] - frame[:2]) @ _rotation(frame[2])


def _brief(points: np.ndarray, most: int = 9) -> list:
    """Up to ``most`` of a path's points (first and last included), to the cm: enough to replay a walk from a log."""
    index = np.unique(np.linspace(0, len(points) - 1, min(most, len(points))).round().astype(int))
    return np.round(points[index], 2).tolist()
