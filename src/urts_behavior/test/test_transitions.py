"""One scenario per row of the transition table, driven through the machine's public inputs.

Each scenario brings a machine into the row's source behaviour the way a real
run would (task, plan, odom, time), triggers the row's event the same way,
and checks the row fired and where the agent ended. A final check makes sure
every row of both tables has its scenario.
"""

from collections.abc import Callable
from functools import partial

import numpy as np
import pytest

from urts_behavior.core.behaviors import Behavior, Category, behaviors_of
from urts_behavior.core.machine import EFFECT_HANDLERS, AgentPose, BehaviorMachine, MachineConfig, Step
from urts_behavior.core.task import TaskSpec
from urts_behavior.core.transitions import TABLES, Effect, Event, Target
from urts_common.msg_enums import AgentKind, Health, TaskKind

B = Behavior
BIPED_Z = 0.3  # base height of a standing biped


class Drive:
    """Feeds one machine as the node would, with a sim clock that only moves forward."""

    def __init__(self, kind=AgentKind.BIPED, **config):
        config.setdefault("measurement_timeout_s", 1e6)  # streams are tested on their own
        config.setdefault("reference_timeout_s", 0.0)
        config.setdefault("first_reference_timeout_s", 0.0)  # the start-up allowance has its own test
        self.kind = kind
        self.t = 0.0
        z = BIPED_Z if kind == AgentKind.BIPED else 0.0
        self.pose = AgentPose(np.array([0.0, 0.0, z]))
        self.m = BehaviorMachine(kind, 0.0, MachineConfig.for_kind(kind, **config), pose=self.pose)

    @property
    def state(self) -> Behavior:
        return self.m.state

    def _later(self, dt: float) -> float:
        self.t += dt
        return self.t

    def odom(self, xy=None, z=None, yaw=None, tilt=0.0, dt=0.05) -> Step:
        p = self.pose.position.copy()
        if xy is not None:
            p[:2] = xy
        if z is not None:
            p[2] = z
        self.pose = AgentPose(p, self.pose.yaw if yaw is None else yaw, tilt)
        return self.m.on_odom(self.pose, self._later(dt))

    def hold(self, duration, **pose) -> Step:
        """Odom at a fixed pose for ``duration`` s, ticking between samples."""
        steps = []
        for _ in range(int(round(duration / 0.05))):
            steps += [self.odom(**pose), self.m.tick(self.t)]
        return merge(steps)

    def wait(self, duration) -> Step:
        """Time passes with odom still arriving (the agent is fine, it just waits)."""
        return self.hold(duration)

    def silence(self, duration) -> Step:
        """Time passes and nothing arrives."""
        return self.m.tick(self._later(duration))

    def task(self, kind=TaskKind.RESCUE, goal=(2, 0, 0), waypoints=(), id="t1", priority=0.0) -> Step:
        spec = TaskSpec(
            id,
            kind,
            np.array(waypoints, dtype=float).reshape(-1, 3),
            None if goal is None else np.array(goal, dtype=float),
            priority,
        )
        return self.m.on_task(spec, self._later(0.01))

    def end_task(self, id="t1") -> Step:
        return self.m.on_task_ended(id, self._later(0.01))

    def plan(self, *points) -> Step:
        return self.m.on_plan(np.array(points, dtype=float).reshape(-1, 3), self._later(0.01))

    def reference(self) -> Step:
        return self.m.on_reference(self._later(0.01))

    def motion_failure(self, decided_at: float | None = None) -> Step:
        """The motion planner's report that the decision stamped ``decided_at`` (default: the running one, as its
        BehaviorState carried it, in integer nanoseconds) could not be moved."""
        stamp = self.m.snapshot().since if decided_at is None else decided_at
        return self.m.on_motion_failure(round(stamp * 1e9) * 1e-9, self._later(0.01))

    def into(self, behavior: Behavior, feed: Callable[..., Step], *args, **kwargs) -> "Drive":
        """Feeds one input, ``feed(self, *args, **kwargs)`` (``Drive.hold``, ``Drive.plan``, ...), checks that it
        brought the machine into ``behavior`` and returns this drive, for the next input."""
        feed(self, *args, **kwargs)
        assert self.state == behavior, f"{feed.__name__} should have led to {behavior.name}, not {self.state.name}"
        return self


def merge(steps) -> Step:
    out = Step()
    for s in steps:
        out.entered += s.entered
        out.effects += s.effects
        out.rows += s.rows
    return out


# ---------------------------------------------------------------- reach a behaviour
# Each helper reaches its behaviour from an earlier one the way a run would; `Drive.into` checks every
# behaviour on the way, so a scenario that fails to start says where the route broke.
def walking(**config) -> Drive:
    d = Drive(**config)
    d.task(goal=(2, 0, 0))
    return d.into(B.WALKING, Drive.plan, (0, 0, 0), (1, 0, 0), (2, 0, 0))


def turning() -> Drive:
    d = Drive()
    d.task(goal=(-2, 0, 0))
    # The path leaves at 180 deg while the biped faces 0 (beyond the 120 deg walked).
    return d.into(B.TURNING, Drive.plan, (0, 0, 0), (-2, 0, 0))


def looking_around() -> Drive:
    d = Drive()
    d.task(TaskKind.SEARCH, goal=None, waypoints=[(1, 0, 0), (2, 0, 0)])
    d.plan((0, 0, 0), (1, 0, 0), (2, 0, 0))
    return d.into(B.LOOK_AROUND, Drive.odom, xy=(1.0, 0.0))


def putting_supplies() -> Drive:
    return walking().into(B.PUT_SUPPLIES, Drive.odom, xy=(2.0, 0.0))


def getting_supplies() -> Drive:
    # The depot is where it stands.
    return Drive().into(B.GET_SUPPLIES, Drive.task, TaskKind.GET_SUPPLIES, goal=(0.1, 0, 0))


def no_path() -> Drive:
    d = Drive()
    d.task(goal=(5, 5, 0))
    return d.into(B.NO_PATH, Drive.plan)


def fallen(**config) -> Drive:
    return walking(**config).into(B.FALLEN, Drive.hold, 0.3, tilt=1.2)


def recovering(**config) -> Drive:
    return fallen(**config).into(B.RECOVERING, Drive.hold, 1.05, tilt=1.2)


def lost_control() -> Drive:
    d = Drive(measurement_timeout_s=1.0)
    d.task(goal=(2, 0, 0))
    return d.into(B.LOST_CONTROL, Drive.silence, 1.5)


def uav_taking_off(**config) -> Drive:
    d = Drive(AgentKind.UAV, **config)
    return d.into(B.TAKE_OFF, Drive.task, TaskKind.SEARCH, goal=None, waypoints=[(0, 0, 3), (4, 0, 3)])


def uav_flying(**config) -> Drive:
    return uav_taking_off(**config).into(B.FLYING, Drive.odom, z=3.0)


def uav_hovering(**config) -> Drive:
    return uav_flying(**config).into(B.HOVERING, Drive.odom, xy=(4.0, 0.0))


def uav_looking_around() -> Drive:
    d = Drive(AgentKind.UAV)
    d.task(TaskKind.CONFIRM, goal=(3, 0, 0))  # a victim on the ground: confirmed from above
    return d.into(B.FLYING, Drive.odom, z=2.0).into(B.UAV_LOOK_AROUND, Drive.odom, xy=(3.0, 0.0))


def uav_landing() -> Drive:
    return uav_hovering(land_after_idle_s=1.0).into(B.LANDING, Drive.wait, 1.1)


def uav_fallen(**config) -> Drive:
    return uav_flying(**config).into(B.FALLEN, Drive.hold, 0.3, tilt=1.5)


def uav_recovering() -> Drive:
    return uav_fallen(max_recovery_attempts=1).into(B.RECOVERING, Drive.hold, 1.05, tilt=1.5)


def uav_lost_control() -> Drive:
    return uav_flying(measurement_timeout_s=1.0).into(B.LOST_CONTROL, Drive.silence, 1.5)


# ------------------------------------------------------------------------ scenarios
SCENARIOS: dict[str, Callable[[], Drive]] = {}


def scenario(name):
    def register(fn):
        SCENARIOS[name] = fn
        return fn

    return register


def fired(step: Step, row: str):
    assert row in step.rows, f"{row} did not fire; fired: {step.rows}"


# --- biped: task and plan
@scenario("biped.task")
def _():
    d = Drive()
    fired(d.task(goal=(2, 0, 0)), "biped.task")
    assert d.state == B.STANDING  # waits for its plan
    d = walking()
    fired(d.task(goal=(2.1, 0, 0), id="t2"), "biped.task")
    assert d.state == B.WALKING, "the plan already ends at the new destination: keep walking"
    fired(d.task(goal=(-3, 0, 0), id="t3"), "biped.task")
    assert d.state == B.STANDING and d.m.segments == ()  # a plan to elsewhere is dropped


@scenario("biped.task_cleared")
def _():
    d = walking()
    step = d.end_task()
    fired(step, "biped.task_cleared")
    assert d.state == B.STANDING and d.m.task is None and len(step.entered[-1].segment) == 0


@scenario("biped.plan")
def _():
    d = Drive()
    d.task(goal=(2, 0, 0))
    step = d.plan((0, 0, 0), (2, 0, 0))
    fired(step, "biped.plan")
    assert d.state == B.WALKING
    np.testing.assert_allclose(step.entered[-1].segment[-1], [2, 0, 0])
    d = no_path()
    fired(d.plan((0, 0, 0), (5, 5, 0)), "biped.plan")
    assert d.state in (B.WALKING, B.TURNING)


def test_an_empty_plan_with_no_task_means_stand():
    """biped.plan_empty from walking is in ONE_INPUT; this is its other case."""
    d = Drive()
    d.plan((0, 0, 0), (2, 0, 0))  # a plan with no task is followed too ...
    fired(d.plan(), "biped.plan_empty")
    assert d.state == B.STANDING  # ... and with no task, no path just means stand


@scenario("biped.plan_timeout")
def _():
    d = Drive()
    d.task(goal=(2, 0, 0))
    step = d.wait(5.1)
    fired(step, "biped.plan_timeout")
    assert d.state == B.NO_PATH and step.replan_requested


@scenario("biped.arrived")
def _():
    d = walking()
    step = d.odom(xy=(1.9, 0.05))  # within the 0.15 m tolerance
    fired(step, "biped.arrived")
    assert d.state == B.PUT_SUPPLIES
    d = walking()
    assert d.odom(xy=(1.7, 0.0)).rows == []  # 0.3 m short: not there yet


@scenario("biped.turned")
def _():
    d = turning()
    assert d.odom(yaw=1.0).rows == []
    fired(d.odom(yaw=np.pi - 0.05), "biped.turned")
    assert d.state == B.WALKING


@scenario("biped.segment_timeout")
def _():
    d = walking(segment_margin_s=1.0, min_walk_speed=1.0)  # 2 m: a budget of 3 s
    d.wait(2.9)
    assert d.state == B.WALKING
    fired(d.wait(0.2), "biped.segment_timeout")
    assert d.state == B.NO_PATH


@scenario("biped.motion_failed")
def _():
    d = walking()
    decided_at = d.m.snapshot().since
    d.wait(1.0)
    assert not d.motion_failure(decided_at - 0.5).rows and d.state == B.WALKING  # an older decision's: stale
    step = d.motion_failure()
    fired(step, "biped.motion_failed")
    assert d.state == B.NO_PATH and step.replan_requested  # at once, not after the segment's budget


@scenario("biped.unsupported")
def _():
    d = Drive(run_priority=5.0)
    d.task(goal=(2, 0, 0), priority=9.0)  # urgent enough to ask for running
    step = d.plan((0, 0, 0), (2, 0, 0))
    fired(step, "biped.unsupported")
    assert [s.behavior for s in step.entered] == [B.RUNNING, B.NO_PATH]
    assert not step.entered[0].supported and B.WALKING not in [s.behavior for s in step.entered]
    status = d.m.status()
    assert status.health == Health.DEGRADED and "RUNNING" in status.message
    d = Drive()
    d.task(goal=(2, 0, 0))
    step = d.plan((0, 0, 0), (1, 0, 0), (1.5, 0, 0.3), (2, 0, 0.3))  # a step up
    assert [s.behavior for s in step.entered] == [B.WALKING]
    step = d.odom(xy=(1.0, 0.0))
    fired(step, "biped.unsupported")
    assert [s.behavior for s in step.entered] == [B.CLIMBING, B.NO_PATH]


@scenario("biped.action.task")
def _():
    d = putting_supplies()
    step = d.task(TaskKind.SEARCH, goal=None, waypoints=[(5, 0, 0)], id="t2")
    fired(step, "biped.action.task")
    assert d.state == B.PUT_SUPPLIES and d.m.task.id == "t1" and d.m.queued_task.id == "t2"
    d.wait(3.1)
    assert d.state == B.STANDING and d.m.task.id == "t2"  # adopted once the supplies were down


@scenario("biped.action.plan")
def _():
    d = looking_around()
    fired(d.plan((1, 0, 0), (0, 0, 0)), "biped.action.plan")
    assert d.state == B.LOOK_AROUND
    d.wait(8.1)
    # the replanned path leaves at 180 deg and is 1 m long: walked backward, facing the way the robot does
    assert d.state == B.WALKING and d.m.segments[-1].target_yaw == pytest.approx(0.0, abs=1e-9)
    assert d.m.segments[-1].points[-1][0] == pytest.approx(0.0)


@scenario("biped.action.cancel")
def _():
    d = putting_supplies()
    fired(d.end_task(), "biped.action.cancel")
    assert d.state == B.STANDING and d.m.payload == 1  # nothing was put down


@scenario("biped.look_around.done")
def _():
    d = looking_around()
    d.wait(7.9)
    assert d.state == B.LOOK_AROUND  # an action runs its whole time
    step = d.wait(0.2)
    fired(step, "biped.look_around.done")
    assert d.state == B.WALKING
    d.odom(xy=(2.0, 0.0))
    assert d.state == B.LOOK_AROUND  # the last waypoint
    step = d.wait(8.1)
    assert d.state == B.STANDING and Effect.TASK_DONE in step.effects
    assert d.m.status().task_progress == 1.0


@scenario("biped.get_supplies.done")
def _():
    d = getting_supplies()
    d.m.payload = 0
    step = d.wait(3.1)
    fired(step, "biped.get_supplies.done")
    assert d.state == B.STANDING and d.m.payload == d.m.config.payload_capacity and d.m.task is None


@scenario("biped.put_supplies.done")
def _():
    d = putting_supplies()
    step = d.wait(3.1)
    fired(step, "biped.put_supplies.done")
    status = d.m.status()
    assert d.state == B.STANDING and d.m.payload == 0
    assert (status.task_id, status.task_progress, status.health) == ("t1", 1.0, Health.OK)


@scenario("biped.no_path.escalate")
def _():
    d = no_path()
    for _ in range(4):  # the planner keeps answering "no path": the clock is not reset
        d.wait(2.0)
        d.plan()
    step = d.wait(2.1)
    fired(step, "biped.no_path.escalate")
    status = d.m.status()
    assert d.state == B.STANDING and d.m.task is None
    assert status.health == Health.DEGRADED and "no path" in status.message and status.task_id == "t1"


# --- biped: exceptions
@scenario("biped.fall")
def _():
    for reach in (Drive, walking, turning, looking_around, putting_supplies, getting_supplies, no_path, lost_control):
        d = reach()
        step = d.hold(0.3, tilt=1.2)
        fired(step, "biped.fall")
        assert d.state == B.FALLEN and d.m.status().health == Health.FALLEN
    d = walking()
    d.hold(0.3, z=0.1)  # collapsed without tilting
    assert d.state == B.FALLEN


@scenario("biped.fallen.upright")
def _():
    d = fallen()
    d.hold(0.1, tilt=1.2)
    step = d.hold(0.3, tilt=0.0)  # back up before the settle time: a stumble
    fired(step, "biped.fallen.upright")
    assert d.state == B.STANDING and step.replan_requested and d.m.task.id == "t1"


@scenario("biped.fallen.fail")
def _():
    d = fallen(max_recovery_attempts=0)
    step = d.hold(1.05, tilt=1.2)
    fired(step, "biped.fallen.fail")
    status = d.m.status()
    assert d.state == B.FAILED and status.health == Health.FAILED and "permanent" in status.message
    d.hold(0.5, tilt=0.0)
    d.plan((0, 0, 0), (1, 0, 0))
    assert d.state == B.FAILED  # failure is permanent


@scenario("biped.recovery_timeout")
def _():
    d = recovering()
    fired(d.hold(5.05, tilt=1.2), "biped.recovery_timeout")
    assert d.state == B.FALLEN
    d.hold(1.05, tilt=1.2)
    assert d.state == B.FAILED  # its one recovery attempt is spent


@scenario("biped.lost_control")
def _():
    d = lost_control()
    assert d.m.status().health == Health.LOST
    d = walking(reference_timeout_s=1.0)
    d.reference()
    d.wait(0.9)
    assert d.state == B.WALKING
    fired(d.wait(0.2), "biped.lost_control")  # odom keeps coming, references stopped
    assert d.state == B.LOST_CONTROL


def test_the_first_reference_gets_the_start_up_allowance():
    d = walking(reference_timeout_s=1.0, first_reference_timeout_s=5.0)
    d.wait(4.9)
    assert d.state == B.WALKING  # no reference yet: the motion planner may still be discovering us
    fired(d.wait(0.2), "biped.lost_control")
    d = walking(reference_timeout_s=1.0, first_reference_timeout_s=5.0)
    d.reference()
    fired(d.wait(1.1), "biped.lost_control")  # once references flowed, the normal timeout applies


def test_a_restarted_reference_node_gets_the_start_up_allowance_again():
    """The launcher starts the motion planner again (its /restarting notice): the new node's references may take
    seconds of wall time to be discovered, so the first-reference allowance applies from the notice."""
    d = walking(reference_timeout_s=1.0, first_reference_timeout_s=5.0)
    d.reference()
    d.wait(0.5)
    d.m.on_restart(d._later(0.01))
    d.wait(4.8)
    assert d.state == B.WALKING
    fired(d.wait(0.3), "biped.lost_control")


def test_control_lost_to_missing_references_is_restored_by_a_reference():
    """biped.control_restored from lost odometry is in ONE_INPUT; this is its other case."""
    d = walking(reference_timeout_s=1.0)
    d.wait(1.1)
    assert d.state == B.LOST_CONTROL
    assert d.odom().rows == []  # odom was never the problem
    fired(d.reference(), "biped.control_restored")


@scenario("biped.lost_control.fail")
def _():
    d = lost_control()
    fired(d.silence(5.1), "biped.lost_control.fail")
    assert d.state == B.FAILED and "odom" in d.m.status().message


@scenario("biped.exception.task")
def _():
    d = fallen()
    fired(d.task(goal=(0, 3, 0), id="t2"), "biped.exception.task")
    assert d.state == B.FALLEN
    d.hold(0.3, tilt=0.0)
    assert d.state == B.STANDING and d.m.task.id == "t2"


# --- UAV
@scenario("uav.task")
def _():
    d = Drive(AgentKind.UAV)
    step = d.task(TaskKind.SEARCH, goal=None, waypoints=[(0, 0, 4), (4, 0, 4)])
    fired(step, "uav.task")
    assert d.state == B.TAKE_OFF
    np.testing.assert_allclose(step.entered[-1].segment, [[0, 0, 0], [0, 0, 4]])  # up to the route's altitude
    d = uav_hovering()
    fired(d.task(TaskKind.SEARCH, goal=None, waypoints=[(0, 0, 3)], id="t2"), "uav.task")
    assert d.state == B.FLYING


@scenario("uav.grounded.task_cleared")
def _():
    d = uav_taking_off()
    fired(d.end_task(), "uav.grounded.task_cleared")
    assert d.state == B.TAKE_OFF  # finishes climbing rather than dropping
    d.odom(z=3.0)
    assert d.state == B.HOVERING


@scenario("uav.plan")
def _():
    d = uav_hovering()
    step = d.plan((4, 0, 3), (4, 4, 3))
    fired(step, "uav.plan")
    assert d.state == B.FLYING
    np.testing.assert_allclose(step.entered[-1].segment[-1], [4, 4, 3])


@scenario("uav.take_off.plan")
def _():
    d = uav_taking_off()
    fired(d.plan((0, 0, 3), (0, 5, 3)), "uav.take_off.plan")
    assert d.state == B.TAKE_OFF
    step = d.odom(z=3.0)
    np.testing.assert_allclose(step.entered[-1].segment[-1], [0, 5, 3])


@scenario("uav.plan_empty")
def _():
    d = uav_flying()
    step = d.plan()
    fired(step, "uav.plan_empty")
    assert d.state == B.HOVERING and d.m.task is None and d.m.status().health == Health.DEGRADED


@scenario("uav.motion_failed")
def _():
    d = uav_flying()
    step = d.motion_failure()
    fired(step, "uav.motion_failed")  # a flight that cannot be planned: hover and give the task back
    assert d.state == B.HOVERING and d.m.task is None and d.m.status().health == Health.DEGRADED


@scenario("uav.took_off")
def _():
    d = uav_taking_off()
    assert d.odom(z=2.5).rows == []
    step = d.odom(z=2.9)
    fired(step, "uav.took_off")
    assert d.state == B.FLYING
    np.testing.assert_allclose(step.entered[-1].segment[0], [0, 0, 2.9])  # the route starts where it is


@scenario("uav.arrived")
def _():
    d = uav_flying()
    step = d.odom(xy=(4.0, 0.1))
    fired(step, "uav.arrived")
    assert d.state == B.HOVERING and Effect.TASK_DONE in step.effects
    uav_looking_around()  # a confirm task ends in a look-around instead (asserted inside)


@scenario("uav.idle_land")
def _():
    d = uav_hovering(land_after_idle_s=2.0)
    d.wait(1.9)
    assert d.state == B.HOVERING
    step = d.wait(0.2)
    fired(step, "uav.idle_land")
    np.testing.assert_allclose(step.entered[-1].segment[-1], [4, 0, 0])


@scenario("uav.touchdown")
def _():
    d = uav_landing()
    fired(d.odom(z=0.05), "uav.touchdown")
    assert d.state == B.LANDED
    d.task(TaskKind.SEARCH, goal=None, waypoints=[(0, 0, 3)], id="t2")
    assert d.state == B.TAKE_OFF  # on the ground again, so it takes off first


@scenario("uav.fall")
def _():
    for reach in (uav_taking_off, uav_flying, uav_hovering, uav_looking_around, uav_landing):
        d = reach()
        fired(d.hold(0.3, tilt=1.5), "uav.fall")
        assert d.state == B.FALLEN


@scenario("uav.fallen.fail")
def _():
    d = uav_fallen()  # a UAV gets no recovery attempt by default: a crash is final
    fired(d.hold(1.05, tilt=1.5), "uav.fallen.fail")
    assert d.state == B.FAILED and d.m.status().health == Health.FAILED


# --- rows whose whole check is one input from a reached behaviour (and at most one more fact)
def confirm_t2(d: Drive) -> Step:
    return d.task(TaskKind.CONFIRM, goal=(1, 1, 0), id="t2")


def search_t2(d: Drive) -> Step:
    return d.task(TaskKind.SEARCH, goal=None, waypoints=[(0, 0, 3)], id="t2")


# What else the input must bring about; each named for what it checks, so that a failure reads "expected that it
# replans".
def replans(d: Drive, step: Step) -> bool:
    return step.replan_requested


def drops_its_task(d: Drive, step: Step) -> bool:
    return d.m.task is None


def takes_t2(d: Drive, step: Step) -> bool:
    return d.m.task.id == "t2"


def finishes_its_task(d: Drive, step: Step) -> bool:
    return Effect.TASK_DONE in step.effects


Reach = Callable[[], Drive]
Input = Callable[[Drive], Step]
Fact = Callable[[Drive, Step], bool]
Row = tuple[str, Reach, Input, Behavior] | tuple[str, Reach, Input, Behavior, Fact]
ONE_INPUT: list[Row] = [
    # (row, reach, the input, the behaviour it ends in[, what else must hold])
    ("biped.plan_empty", walking, Drive.plan, B.NO_PATH, replans),
    ("biped.no_path.retry", no_path, lambda d: d.wait(2.1), B.NO_PATH, replans),
    ("biped.fallen.recover", fallen, lambda d: d.hold(1.05, tilt=1.2), B.RECOVERING),
    ("biped.recovered", recovering, lambda d: d.hold(0.3, tilt=0.1), B.STANDING, replans),
    ("biped.control_restored", lost_control, Drive.odom, B.STANDING, replans),
    ("biped.exception.task_cleared", fallen, Drive.end_task, B.FALLEN, drops_its_task),
    ("uav.take_off.task", uav_taking_off, confirm_t2, B.TAKE_OFF, takes_t2),
    ("uav.task_cleared", uav_flying, Drive.end_task, B.HOVERING),
    ("uav.look_around.plan_empty", uav_looking_around, Drive.plan, B.UAV_LOOK_AROUND),
    ("uav.look_around.cancel", uav_looking_around, Drive.end_task, B.HOVERING),
    ("uav.look_around.done", uav_looking_around, lambda d: d.wait(8.1), B.HOVERING, finishes_its_task),
    # airborne with its task: back on the route
    ("uav.fallen.upright", uav_fallen, lambda d: d.hold(0.3, tilt=0.1), B.FLYING),
    ("uav.fallen.recover", lambda: uav_fallen(max_recovery_attempts=1), lambda d: d.hold(1.05, tilt=1.5), B.RECOVERING),
    ("uav.recovered", uav_recovering, lambda d: d.hold(0.3, tilt=0.1), B.FLYING),
    ("uav.recovery_timeout", uav_recovering, lambda d: d.hold(5.05, tilt=1.5), B.FALLEN),
    ("uav.lost_control", lambda: uav_flying(measurement_timeout_s=1.0), lambda d: d.silence(1.5), B.LOST_CONTROL),
    ("uav.control_restored", uav_lost_control, Drive.odom, B.FLYING),  # its route rebuilt from where it is
    ("uav.lost_control.fail", uav_lost_control, lambda d: d.silence(5.1), B.FAILED),
    ("uav.exception.task", lambda: uav_fallen(max_recovery_attempts=1), confirm_t2, B.FALLEN, takes_t2),
    ("uav.exception.task_cleared", uav_fallen, Drive.end_task, B.FALLEN, drops_its_task),
]


def ended(row: str, d: Drive, step: Step, ends_in: Behavior, fact: Fact | None):
    assert d.state == ends_in, f"{row} should have led to {ends_in.name}, not {d.state.name}"
    if fact is not None:
        assert fact(d, step), f"{row}: expected that it {fact.__name__.replace('_', ' ')}"


def one_input(row: str, reach: Reach, feed: Input, ends_in: Behavior, fact: Fact | None = None):
    d = reach()
    step = feed(d)
    fired(step, row)
    ended(row, d, step, ends_in, fact)


for _row, *_how in ONE_INPUT:
    scenario(_row)(partial(one_input, _row, *_how))


# --- rows whose input comes during a look-around: it runs its whole 8 s, then the input is answered
DURING_A_LOOK_AROUND: list[Row] = [
    # (row, reach, the input, the behaviour after the look-around[, what else must hold])
    ("biped.action.plan_empty", looking_around, Drive.plan, B.NO_PATH),
    ("uav.look_around.task", uav_looking_around, search_t2, B.FLYING, takes_t2),
    # the plan was for the confirmed task: stale
    ("uav.look_around.plan", uav_looking_around, lambda d: d.plan((3, 0, 2), (3, 3, 2)), B.HOVERING),
]


def during_a_look_around(row: str, reach: Reach, feed: Input, ends_in: Behavior, fact: Fact | None = None):
    d = reach()
    looking = d.state
    fired(feed(d), row)
    assert d.state == looking, f"{row}: the {looking.name} should run its whole time"
    ended(row, d, d.wait(8.1), ends_in, fact)


for _row, *_how in DURING_A_LOOK_AROUND:
    scenario(_row)(partial(during_a_look_around, _row, *_how))


# ---------------------------------------------------------------------------- tests
ALL_ROWS = sorted({row.name for table in TABLES.values() for row in table})


@pytest.mark.parametrize("name", ALL_ROWS)
def test_transition(name):
    assert name in SCENARIOS, f"row {name} has no scenario"
    SCENARIOS[name]()


def test_every_scenario_names_a_row():
    assert set(SCENARIOS) == set(ALL_ROWS)


@pytest.mark.parametrize("kind", list(AgentKind))
def test_table_is_well_formed(kind):
    table = TABLES[kind]
    own = behaviors_of(kind)
    assert len({r.name for r in table}) == len(table)
    for row in table:
        assert row.sources <= own, row.name
        assert isinstance(row.target, Target) or row.target in own, row.name
    # No row hidden behind an unguarded row for the same (behaviour, event).
    seen = set()
    for row in table:
        for b in row.sources:
            assert (b, row.event) not in seen, f"{row.name} can never fire from {b.name}"
            if row.guard is None:
                seen.add((b, row.event))
    # FAILED is absorbing; every other behaviour has both exception exits.
    assert not [r for r in table if B.FAILED in r.sources]
    for b in own - {B.FALLEN, B.RECOVERING, B.FAILED}:
        events = {r.event for r in table if b in r.sources}
        assert Event.FALL_DETECTED in events, b.name
        if b != B.LOST_CONTROL:
            assert Event.STREAM_LOST in events, b.name


def test_every_effect_has_exactly_one_handler():
    assert set(EFFECT_HANDLERS) == set(Effect)


def test_unsupported_behaviours_are_left_at_once_and_never_rest():
    unsupported_moving = [b for b in behaviors_of(AgentKind.BIPED) if b in (B.RUNNING, B.CLIMBING)]
    table = TABLES[AgentKind.BIPED]
    for b in unsupported_moving:
        assert [
            r.event for r in table if b in r.sources and r.event != Event.FALL_DETECTED and r.event != Event.STREAM_LOST
        ] == [Event.UNSUPPORTED]


def test_moving_behaviours_carry_their_segment_and_actions_carry_none():
    d = walking()
    snap = d.m.snapshot()
    assert snap.category == Category.MOVING and len(snap.segment) >= 2 and snap.supported
    d.odom(xy=(2.0, 0.0))
    snap = d.m.snapshot()
    assert snap.category == Category.ACTION and len(snap.segment) == 0 and snap.task_id == "t1"


def test_task_progress_grows_along_a_segment_not_only_at_its_end():
    """A survey lane is one long segment: progress must move while it is walked (the ground station's coverage)."""
    d = Drive()
    d.task(goal=(10, 0, 0))
    d.plan((0, 0, 0), (10, 0, 0))
    assert d.state == B.WALKING
    seen = []
    for x in (2.5, 5.0, 7.5):
        d.odom(xy=(x, 0.0))
        seen.append(d.m.status().task_progress)
    np.testing.assert_allclose(seen, [0.25, 0.5, 0.75], atol=0.02)
